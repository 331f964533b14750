"""Recorded launches (arguments packed once per run) against packing them at every launch.

Run: .venv/bin/python -m benchmarks.bench_recorded_launches [blocks] [steps_per_block]
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import alternate
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 6, steps: int = 17) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"'])
    recorded, packed = Simulation(scene), Simulation(scene)
    packed.launch.reuse = False
    result = alternate({"recorded": recorded, "packed each time": packed}, blocks, steps)
    result["speedup"] = round(result["packed each time"]["ms_per_step"] / result["recorded"]["ms_per_step"], 3)
    return result


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
