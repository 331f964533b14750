"""CPU threads: scenes/droplet.toml stepped with 1 thread and with every core, in one process.

Run: .venv/bin/python -m benchmarks.bench_threads [blocks] [steps_per_block]
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import alternate
from meniscus.parallel import default_threads
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 4, steps: int = 17) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"'])
    cores = default_threads()
    result = alternate({"1 thread": Simulation(scene, threads=1), f"{cores} threads": Simulation(scene, threads=cores)},
                       blocks, steps)
    result["speedup"] = round(result["1 thread"]["ms_per_step"] / result[f"{cores} threads"]["ms_per_step"], 2)
    return result


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
