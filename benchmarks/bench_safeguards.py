"""Cost of the per-step safeguards on scenes/droplet.toml: the health check and the momentum residual.

Two simulations of the same scene advance in alternating blocks of steps in one process, one with
the safeguards and one with both replaced by no-ops, so the ratio is measured under the same load.
Run: .venv/bin/python benchmarks/bench_safeguards.py [blocks] [steps_per_block]
"""

from __future__ import annotations

import json
import sys
import time

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 6, steps: int = 17) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"'])
    guarded, bare = Simulation(scene), Simulation(scene)
    bare.health_monitor.check = lambda *args: None
    bare._final_residual = lambda: None
    seconds = {"guarded": 0.0, "bare": 0.0}
    for sim in (guarded, bare):  # kernels loaded, the drop in motion
        for _ in range(steps):
            sim.step()
    for _ in range(blocks):
        for name, sim in (("guarded", guarded), ("bare", bare)):
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            seconds[name] += time.perf_counter() - t0
    n = blocks * steps
    return {"steps": n, "ms_per_step_guarded": round(seconds["guarded"] / n * 1e3, 1),
            "ms_per_step_bare": round(seconds["bare"] / n * 1e3, 1),
            "ratio_guarded_to_bare": round(seconds["guarded"] / seconds["bare"], 3),
            "mean_iterations_guarded": round(guarded.descent_report()["mean_iterations"], 2),
            "mean_iterations_bare": round(bare.descent_report()["mean_iterations"], 2)}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
