"""The step's neighbour lists trimmed to each particle's own trust radius (meniscus.neighbors
`NeighborLists.trim`, radii from meniscus.solver `predict`) against the built lists read whole with
one trust radius for all: two simulations of a scene in alternating blocks in one process.
Run: .venv/bin/python -m benchmarks.bench_trimmed_lists [blocks] [steps_per_block] [scene] [warm_frames]
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import against
from meniscus.simulation import Simulation


def whole_lists(sim: Simulation) -> None:
    sim.trust_min = sim.params.trust
    sim.neighbors.keep_whole()


def main(blocks: int = 8, steps: int = 17, scene: str = "scenes/droplet.toml", warm: int = 5) -> dict:
    return against(scene, whole_lists, ("trimmed", "whole"), blocks, steps, warm)  # speedup: whole over trimmed


if __name__ == "__main__":
    args = sys.argv[1:]
    print(json.dumps(main(*(int(a) for a in args[:2]), *args[2:3], *(int(a) for a in args[3:4]))))
