"""CPU threads: scenes/droplet.toml stepped with 1 thread and with every core, in one process.

The two simulations advance in alternating blocks of steps, so the ratio is measured under the
same conditions. Run: .venv/bin/python benchmarks/bench_threads.py [blocks] [steps_per_block]
"""

from __future__ import annotations

import json
import sys
import time

from meniscus.parallel import default_threads
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 4, steps: int = 17) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"'])
    cores = default_threads()
    sims = {1: Simulation(scene, threads=1), cores: Simulation(scene, threads=cores)}
    seconds = dict.fromkeys(sims, 0.0)
    for sim in sims.values():  # kernels loaded, the drop in motion
        for _ in range(steps):
            sim.step()
    for _ in range(blocks):
        for threads, sim in sims.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            seconds[threads] += time.perf_counter() - t0
    n = blocks * steps
    return {"particles": sims[1].count, "steps": n, "cores": cores,
            **{f"ms_per_step_{t}_threads": round(s / n * 1e3, 1) for t, s in seconds.items()},
            "speedup": round(seconds[1] / seconds[cores], 2),
            "mean_iterations": {t: round(s.descent_report()["mean_iterations"], 2) for t, s in sims.items()}}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
