"""Warm start of the descent on scenes/droplet.toml: from x* plus the last correction, against from x*.

Run: .venv/bin/python -m benchmarks.bench_warm_start [blocks] [steps_per_block]
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import alternate
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 20, steps: int = 17) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"'])
    warm, cold = Simulation(scene), Simulation(scene)
    cold.warm_start = 0.0
    result = alternate({"warm": warm, "cold": cold}, blocks, steps)
    result["speedup"] = round(result["cold"]["ms_per_step"] / result["warm"]["ms_per_step"], 2)
    return result


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
