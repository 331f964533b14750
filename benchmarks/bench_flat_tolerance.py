"""Regions flat to within solid.flat_tolerance (default 1e-3 d0) simulated as few triangles, against
exactly flat regions only (flat_tolerance = 0), in one process: the droplet over the bench's jittered or wavy
plane (meniscus.bench), the two simulations stepped in alternating blocks. Also reports each
one's set-up (mesh preparation, BVH) and the triangles it simulates.

Run: .venv/bin/python -m benchmarks.bench_flat_tolerance [SURFACE] [TRIANGLES] [TOLERANCE] [blocks] [steps_per_block]
(defaults: jittered, 100000 triangles, 0.001 d0, 3 blocks of 5 steps; every core)
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.alternating import alternate
from meniscus.bench import droplet_over_plane
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(surface: str = "jittered", triangles: int = 100_000, tolerance: float = 0.001, blocks: int = 3,
         steps: int = 5) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        data = droplet_over_plane(triangles, surface, ['simulation.device="cpu"'], Path(folder)).resolved_dict()
        scenes = {}
        for name, value in ((f"flat_tolerance {tolerance} d0", tolerance), ("exactly flat only", 0.0)):
            data["solid"][0]["flat_tolerance"] = value
            scenes[name] = Scene.from_dict(data, base_dir=folder)
        sims, setup = {}, {}
        for name, scene in scenes.items():
            t0 = time.perf_counter()
            sims[name] = Simulation(scene)
            setup[name] = round(time.perf_counter() - t0, 2)
    result = alternate(sims, blocks, steps)
    for name, sim in sims.items():
        result[name].update(setup_s=setup[name], simulated_triangles=sim.solids.device_triangles)
    result["speedup"] = round(result["exactly flat only"]["ms_per_step"] / result[f"flat_tolerance {tolerance} d0"]["ms_per_step"], 2)
    return result


if __name__ == "__main__":
    args = sys.argv[1:]
    numbers = [int(args[1])] if len(args) > 1 else []
    numbers += [float(a) for a in args[2:3]] + [int(a) for a in args[3:5]]
    print(json.dumps(main(*args[:1], *numbers)))
