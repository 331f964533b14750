"""A column of water at rest in a closed box: rest density held, and the same in a box of 12 triangles and of 20,172.

A 0.04 x 0.04 x 0.06 m column (764 particles) in a box tank. First the initial lattice's densities,
particle by particle, in the box of 12 triangles and in the same box of 20,172 (41 x 41 quads a face):
the boundary integral must not depend on how finely the walls are meshed (goal: within 0.5% of rho0).
Then the column rests for SECONDS in the 12-triangle box: below the free surface's top 2.5 d0 the
mean density, and that of the particles touching the walls, must stay within 1% of rho0. Drift
(mean displacement over the second half, in d0) and the largest speed are printed, not held.

Run: python -m validation.checks.resting_column [seconds] [segments ...] [KEY=VALUE ...]
(default 2 s in the 12-triangle box, about 40 s; segments 41 is the 20,172-triangle box, about 5
times slower; KEY=VALUE as `meniscus run --set`)
"""

from __future__ import annotations

import sys
import time

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict

SIZE = 0.04
DEPTH = 0.06
DENSITY_TOLERANCE = 0.01
MESH_TOLERANCE = 0.005


def column_scene(segments: int, settings: list[str] | None = None) -> Scene:
    return Scene.from_dict({
        "simulation": {"device": "cpu"},
        "fluid": [{"shape": "box", "center": [0.0, 0.0, DEPTH / 2], "size": [SIZE, SIZE, DEPTH]}],
        "solid": [{"shape": "box", "size": [SIZE, SIZE, 0.2], "translation": [0.0, 0.0, 0.1], "container": True,
                   "segments": segments}],
    }, overrides=settings)


def static_comparison() -> float:
    """The largest difference in rho/rho0 of the same initial lattice in the 12- and the 20,172-triangle box."""
    rho = [Simulation(column_scene(s)).densities() / 1000.0 for s in (1, 41)]
    return float(np.abs(rho[0] - rho[1]).max())


def run(segments: int, seconds: float, settings: list[str] | None = None) -> dict:
    scene = column_scene(segments, settings)
    sim = Simulation(scene)
    frames = int(round(seconds * scene.model.simulation.frame_rate))
    t0 = time.perf_counter()
    sim.advance(frames // 2)
    x_half = sim.positions()
    sim.advance(frames - frames // 2)
    x = sim.positions()
    rho = sim.densities() / scene.model.simulation.rest_density - 1.0
    d0 = scene.spacing
    below_surface = x[:, 2] < x[:, 2].max() - 2.5 * d0  # the top layers are a free surface (rho < rho0)
    wall = (np.abs(x[:, :2]).max(axis=1) > SIZE / 2 - d0) | (x[:, 2] < d0)
    return {
        "triangles": sim.solids.triangle_count, "particles": sim.count, "seconds": seconds,
        "mean_density_error": float(np.mean(rho[below_surface])),
        "wall_mean_density_error": float(np.mean(rho[wall & below_surface])),
        "max_compression": float(rho.max()),
        "drift_second_half_mean_d0": float(np.linalg.norm(x - x_half, axis=1).mean() / d0),
        "max_speed": float(np.linalg.norm(sim.velocities(), axis=1).max()),
        "min_distance_to_walls": sim.min_distance_to_solids(),
        "wall_seconds": time.perf_counter() - t0,
        "iterations_per_step": sim.descent_report()["mean_iterations"],
    }


def main(seconds: float, segment_list: list[int], settings: list[str]) -> None:
    verdict = Verdict("resting_column")
    verdict.expect("initial densities, 12 against 20,172 triangles, largest |difference| in rho/rho0",
                   static_comparison(), at_most=MESH_TOLERANCE, digits=2)
    runs = {}
    for segments in segment_list:
        r = run(segments, seconds, settings)
        runs[segments] = r
        what = f"{r['triangles']:,} triangles, after {seconds:g} s"
        verdict.expect(f"{what}: |mean rho/rho0 - 1| below the surface", abs(r["mean_density_error"]),
                       at_most=DENSITY_TOLERANCE, digits=2)
        verdict.expect(f"{what}: |mean rho/rho0 - 1| of the particles at the walls", abs(r["wall_mean_density_error"]),
                       at_most=DENSITY_TOLERANCE, digits=2)
    verdict.details = {"runs": runs, "settings": settings}
    verdict.finish()


if __name__ == "__main__":
    settings = [a for a in sys.argv[1:] if "=" in a]
    numbers = [a for a in sys.argv[1:] if "=" not in a]
    main(float(numbers[0]) if numbers else 2.0, [int(a) for a in numbers[1:]] or [1], settings)
