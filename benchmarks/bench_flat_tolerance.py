"""The solid simulated within solid.flat_tolerance (default 1e-3 d0: flat regions merged, curved ones
simplified), against flat merging alone at that tolerance (meniscus.simplification switched off) and
against exactly flat regions only (flat_tolerance = 0), in one process: the droplet over the bench's
jittered or wavy plane (meniscus.bench), the three simulations stepped in alternating blocks. Also
reports each one's set-up (mesh preparation, BVH) and the triangles it simulates.

Run: .venv/bin/python -m benchmarks.bench_flat_tolerance [SURFACE] [TRIANGLES] [TOLERANCE] [blocks] [steps_per_block]
(defaults: jittered, 100000 triangles, 0.001 d0, 3 blocks of 5 steps; every core). "speedup": each
variant's ms per step over the first's.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

from benchmarks.alternating import alternate
from meniscus import solids
from meniscus.bench import droplet_over_plane
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(surface: str = "jittered", triangles: int = 100_000, tolerance: float = 0.001, blocks: int = 3,
         steps: int = 5) -> dict:
    within = f"flat_tolerance {tolerance} d0"
    variants = ((within, tolerance, True), (f"{within}, merged only", tolerance, False), ("exactly flat only", 0.0, True))
    sims, setup = {}, {}
    with tempfile.TemporaryDirectory() as folder:
        data = droplet_over_plane(triangles, surface, ['simulation.device="cpu"'], Path(folder)).resolved_dict()
        for name, value, simplified in variants:
            data["solid"][0]["flat_tolerance"] = value
            t0 = time.perf_counter()
            with mock.patch.object(solids, "simplify_within", solids.simplify_within if simplified else lambda *a: None):
                sims[name] = Simulation(Scene.from_dict(data, base_dir=folder))
            setup[name] = round(time.perf_counter() - t0, 2)
    result = alternate(sims, blocks, steps)
    for name, sim in sims.items():
        result[name].update(setup_s=setup[name], simulated_triangles=sim.solids.device_triangles)
        result[name]["speedup"] = round(result[name]["ms_per_step"] / result[within]["ms_per_step"], 2)
    return result


if __name__ == "__main__":
    args = sys.argv[1:]
    numbers = [int(args[1])] if len(args) > 1 else []
    numbers += [float(a) for a in args[2:3]] + [int(a) for a in args[3:5]]
    print(json.dumps(main(*args[:1], *numbers)))
