"""Cube to sphere in zero gravity: the radial spread of the surface particles, and the objective.

Run: .venv/bin/python validation/cube_to_sphere.py [frames]
Prints, every 10 frames, std/mean of the free-surface particles' distances from the centre of
mass, and whether the objective decreased monotonically within every step's descent.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from meniscus.analysis.contact_angle import free_surface
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def spread(x: np.ndarray, h: float) -> float:
    r = np.linalg.norm(x - x.mean(axis=0), axis=1)[free_surface(x, h)]
    return float(r.std() / r.mean())


def main(frames: int = 60) -> dict:
    scene = Scene.load("scenes/cube_to_sphere.toml", ['simulation.device="cpu"'])
    sim = Simulation(scene)
    history = [(0, spread(sim.positions(), scene.support))]
    worst_increase = 0.0
    for f in range(1, frames + 1):
        for _ in range(sim.steps_per_frame):
            sim.energy_trace = []
            sim.step()
            trace = np.array(sim.energy_trace)
            if len(trace) > 1:
                worst_increase = max(worst_increase, float(np.max(np.diff(trace)) / np.abs(trace).max()))
        if f % 10 == 0:
            history.append((f, spread(sim.positions(), scene.support)))
            print(f"frame {f}: radial spread {history[-1][1]:.4f}", flush=True)
    return {"particles": sim.count, "spread_by_frame": history, "largest_relative_increase_in_a_step": worst_increase}


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]) if len(sys.argv) > 1 else 60)))
