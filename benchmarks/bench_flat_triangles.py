"""The droplet over a flat plane of 1k and of 1M triangles, stepped in alternating blocks in one process.

`meniscus bench` times each case once, one after the other, and on a machine whose speed drifts that
ordering alone moved the 1M case by up to 1.5x; alternated, the ratio is the mesh's own.
Run: .venv/bin/python -m benchmarks.bench_flat_triangles [blocks] [steps]   (defaults 8 and 5)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from meniscus.bench import droplet_over_plane
from meniscus.simulation import Simulation

SIZES = (1000, 1_000_000)


def main(blocks: int = 8, steps: int = 5) -> None:
    folder = Path(tempfile.mkdtemp())
    sims = {t: Simulation(droplet_over_plane(t, False, "cpu", folder)) for t in SIZES}
    for sim in sims.values():
        for _ in range(steps):
            sim.step()
    seconds = dict.fromkeys(sims, 0.0)
    for _ in range(blocks):
        for t, sim in sims.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            seconds[t] += time.perf_counter() - t0
    for t, sim in sims.items():
        print(f"{sim.solids.triangle_count:>8} triangles ({sim.solids.device_triangles} simulated): "
              f"{seconds[t] / (blocks * steps) * 1e3:.2f} ms per step")
    print(f"1M against 1k: {seconds[SIZES[1]] / seconds[SIZES[0]]:.3f}x")


if __name__ == "__main__":
    main(*map(int, sys.argv[1:3]))
