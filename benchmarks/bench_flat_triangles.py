"""The droplet over a flat plane of 1k and of 1M triangles, stepped in alternating blocks in one process.

`meniscus bench` times each case once, one after the other, and on a machine whose speed drifts that
ordering alone moved the 1M case by up to 1.5x; alternated, the ratio is the mesh's own.
Run: .venv/bin/python -m benchmarks.bench_flat_triangles [blocks] [steps]   (defaults 8 and 5)
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from benchmarks.alternating import alternate
from meniscus.bench import droplet_over_plane
from meniscus.simulation import Simulation


def main(blocks: int = 8, steps: int = 5) -> dict:
    folder = Path(tempfile.mkdtemp())
    sims = {f"{t} triangles": Simulation(droplet_over_plane(t, "flat", ['simulation.device="cpu"'], folder)) for t in (1000, 1_000_000)}
    result = alternate(sims, blocks, steps)
    for name, sim in sims.items():
        result[name]["simulated_triangles"] = sim.solids.device_triangles
    small, large = (r["ms_per_step"] for r in result.values())
    return {**result, "ratio_1M_to_1k": round(large / small, 3)}


if __name__ == "__main__":
    print(json.dumps(main(*map(int, sys.argv[1:3])), indent=1))
