"""Cost of the per-step safeguards on scenes/droplet.toml: the health check and the momentum residual.

One simulation with the safeguards and one with both replaced by no-ops, in one process.
Run: .venv/bin/python -m benchmarks.bench_safeguards [blocks] [steps_per_block]
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import alternate
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 6, steps: int = 17) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"'])
    guarded, bare = Simulation(scene), Simulation(scene)
    bare.health_monitor.check = lambda *args: None
    bare._final_residual = lambda: None
    result = alternate({"guarded": guarded, "bare": bare}, blocks, steps)
    result["ratio_guarded_to_bare"] = round(result["guarded"]["ms_per_step"] / result["bare"]["ms_per_step"], 3)
    return result


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
