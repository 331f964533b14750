"""Cube to sphere in zero gravity: the radial spread of the surface particles, and the objective.

Run: .venv/bin/python validation/cube_to_sphere.py [frames]
Prints, every 10 frames, the radial spread (std/mean of the surface radius, taken as the outermost
particle in each of 48 equal solid-angle bins), and the largest increase of the objective within
any step's descent (0 means it never increased).
"""

from __future__ import annotations

import json
import sys

import numpy as np

from meniscus.analysis.contact_angle import free_surface
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def fibonacci_directions(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    return np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])


def spread(x: np.ndarray, h: float, bins: int = 48) -> float:
    """std/mean of the surface radius: the outermost free-surface particle in each of `bins` solid-angle bins."""
    d = x - x.mean(axis=0)
    d = d[free_surface(x, h)]
    r = np.linalg.norm(d, axis=1)
    which = np.argmax((d / r[:, None]) @ fibonacci_directions(bins).T, axis=1)
    outer = np.array([r[which == b].max() for b in range(bins) if np.any(which == b)])
    return float(outer.std() / outer.mean())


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
