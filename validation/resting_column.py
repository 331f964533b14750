"""A column of water at rest in a box of 12 triangles and in the same box of ~20,000 triangles.

Shows that the boundary integral does not depend on how finely the walls are meshed, and that
the fluid stays at rest density (including the particles touching the walls) without drifting.
Run: .venv/bin/python validation/resting_column.py [seconds] [segments ...] [KEY=VALUE ...]
(segments 1 = 12 triangles, 41 = 20,172; KEY=VALUE as `meniscus run --set`; prints a JSON line per mesh)
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation

SIZE = 0.04
DEPTH = 0.06


def column_scene(segments: int, settings: list[str] | None = None) -> Scene:
    return Scene.from_dict({
        "simulation": {"device": "cpu"},
        "fluid": [{"shape": "box", "center": [0.0, 0.0, DEPTH / 2], "size": [SIZE, SIZE, DEPTH]}],
        "solid": [{"shape": "box", "size": [SIZE, SIZE, 0.2], "translation": [0.0, 0.0, 0.1], "container": True,
                   "segments": segments}],
    }, overrides=settings)


def static_comparison() -> dict:
    """Densities of the same initial lattice in the 12- and the 20,172-triangle box, particle by particle."""
    rho = [Simulation(column_scene(s)).densities() / 1000.0 - 1.0 for s in (1, 41)]
    return {"max_abs_difference": float(np.abs(rho[0] - rho[1]).max()),
            "mean_density_error_12": float(rho[0].mean()), "mean_density_error_20172": float(rho[1].mean())}


def run(segments: int, seconds: float, settings: list[str] | None = None) -> dict:
    scene = column_scene(segments, settings)
    sim = Simulation(scene)
    frames = int(round(seconds * scene.model.simulation.frame_rate))
    t0 = time.perf_counter()
    sim.advance(frames // 2)
    x_half = sim.positions()
    sim.advance(frames - frames // 2)
    x = sim.positions()
    rho = sim.densities() / 1000.0 - 1.0
    d0 = scene.spacing
    below_surface = x[:, 2] < x[:, 2].max() - 2.5 * d0  # the top layers are a free surface (rho < rho0)
    wall = (np.abs(x[:, :2]).max(axis=1) > SIZE / 2 - d0) | (x[:, 2] < d0)
    return {
        "triangles": sim.solids.triangle_count,
        "particles": sim.count,
        "seconds": seconds,
        "mean_density_error": float(np.mean(rho[below_surface])),
        "mean_abs_density_error": float(np.mean(np.abs(rho[below_surface]))),
        "wall_mean_density_error": float(np.mean(rho[wall & below_surface])),
        "max_compression": float(rho.max()),
        "drift_second_half_mean_d0": float(np.linalg.norm(x - x_half, axis=1).mean() / d0),
        "max_speed": float(np.linalg.norm(sim.velocities(), axis=1).max()),
        "min_distance_to_walls": sim.min_distance_to_solids(),
        "wall_seconds": time.perf_counter() - t0,
        "iterations_per_step": sim.descent_report()["mean_iterations"],
        "settings": settings or [],
    }


if __name__ == "__main__":
    settings = [a for a in sys.argv[1:] if "=" in a]
    numbers = [a for a in sys.argv[1:] if "=" not in a]
    seconds = float(numbers[0]) if numbers else 2.0
    print(json.dumps(static_comparison()), flush=True)
    for segments in [int(a) for a in numbers[1:]] or [1, 41]:
        print(json.dumps(run(segments, seconds, settings)), flush=True)
