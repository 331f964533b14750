"""One build of the droplet's neighbour lists (the sort included), at the positions of frame 20.

Run: .venv/bin/python -m benchmarks.bench_list_build [threads] [builds]
Reports the median ms per build over `builds` builds and the mean listed pairs per particle.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(threads: int = 1, builds: int = 40) -> dict:
    sim = Simulation(Scene.load("scenes/droplet.toml", ['simulation.device="cpu"', f"simulation.threads={threads}"]))
    sim.advance(20)
    lists = sim.neighbors
    lists.build(sim.x_pred, sim.count)  # the kernels' first launches: packed, not timed
    seconds = []
    for _ in range(builds):
        t0 = time.perf_counter()
        lists.build(sim.x_pred, sim.count)
        seconds.append(time.perf_counter() - t0)
    return {"threads": threads, "particles": sim.count, "ms_per_build": round(float(np.median(seconds)) * 1e3, 3),
            "listed_per_particle": round(float(lists.counts.numpy()[: sim.count].mean()), 2)}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
