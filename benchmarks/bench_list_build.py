"""One build of the droplet's neighbour lists (the sort included), at the positions of frame 20:
the CPU's build (meniscus.neighbors `build_lists_cpu`, its candidate scan in vectorised C++)
against Warp's (`build_lists`, which CUDA runs), alternated in one process.

Run: .venv/bin/python -m benchmarks.bench_list_build [threads] [builds]
Reports the median ms per build of each over `builds` builds, their ratio, and the mean listed
pairs per particle.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from meniscus import neighbors
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(threads: int = 1, builds: int = 40) -> dict:
    sim = Simulation(Scene.load("scenes/droplet.toml", ['simulation.device="cpu"', f"simulation.threads={threads}"]))
    sim.advance(20)
    lists = sim.neighbors
    kernels = {"warp": neighbors.build_lists, "cpu": neighbors.build_lists_cpu}
    seconds: dict[str, list[float]] = {name: [] for name in kernels}
    for name, kernel in kernels.items():  # the kernels' first launches: packed, not timed
        lists.build_kernel = kernel
        lists.build(sim.x_pred, sim.count)
    for _ in range(builds):
        for name, kernel in kernels.items():
            lists.build_kernel = kernel
            t0 = time.perf_counter()
            lists.build(sim.x_pred, sim.count)
            seconds[name].append(time.perf_counter() - t0)
    ms = {name: float(np.median(s)) * 1e3 for name, s in seconds.items()}
    return {"threads": threads, "particles": sim.count, "ms_per_build": {k: round(v, 3) for k, v in ms.items()},
            "speed_up": round(ms["warp"] / ms["cpu"], 3),
            "listed_per_particle": round(float(lists.counts.numpy()[: sim.count].mean()), 2)}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]))))
