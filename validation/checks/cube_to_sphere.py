"""Cube to sphere in zero gravity: the radial spread of the surface particles, and the objective.

Run: .venv/bin/python -m validation.cube_to_sphere [frames] [KEY=VALUE ...]
(KEY=VALUE as `meniscus run --set`, e.g. surface_tension.colour_support=0.625
surface_tension.cohesion=0.07102: the wider colour kernel at the same sigma, VALIDATION.md).
Prints, every 10 frames, the radial spread (std/mean of the surface radius) measured two ways:
the outermost particle in each of 48 equal solid-angle bins (sensitive to the particles' own
disorder at the surface, about d0/3, which alone is 4% of this drop's radius), and the vertices of
the liquid surface reconstructed from the particles (meniscus.render.surface, what a renderer
shows; its smoothing length is 2 d0); then the largest increase of the objective within any step's
descent (0 means it never increased). For reference both are also given for the ideal: a lattice
ball of the same particle count.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from meniscus.analysis.contact_angle import free_surface
from meniscus.render.surface import reconstruct_surface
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


def surface_spread(x: np.ndarray, spacing: float) -> float:
    """std/mean of the distance from the centre of the reconstructed surface's vertices."""
    verts, _ = reconstruct_surface(x, spacing)
    r = np.linalg.norm(verts - verts.mean(axis=0), axis=1)
    return float(r.std() / r.mean())


def lattice_ball(count: int, spacing: float) -> np.ndarray:
    """The `count` lattice points nearest a centre: the best sphere particles at this spacing make."""
    k = int(np.ceil((count * 3 / (4 * np.pi)) ** (1 / 3))) + 2
    g = np.arange(-k, k + 1) * spacing
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3) + 0.5 * spacing
    return pts[np.argsort(np.linalg.norm(pts, axis=1), kind="stable")[:count]]


def main(frames: int = 60, settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load("scenes/cube_to_sphere.toml", ['simulation.device="cpu"', *settings])
    sim = Simulation(scene)
    d0 = scene.spacing
    measure = lambda x: (round(spread(x, scene.support), 4), round(surface_spread(x, d0), 4))  # noqa: E731
    history = [(0, *measure(sim.positions()))]
    worst_increase = 0.0
    for f in range(1, frames + 1):
        for _ in range(sim.steps_per_frame):
            sim.energy_trace = []
            sim.step()
            trace = np.array(sim.energy_trace)
            if len(trace) > 1:
                worst_increase = max(worst_increase, float(np.max(np.diff(trace)) / np.abs(trace).max()))
        if f % 10 == 0:
            history.append((f, *measure(sim.positions())))
            print(f"frame {f}: radial spread {history[-1][1]:.4f} (particles), {history[-1][2]:.4f} (surface)", flush=True)
    return {"particles": sim.count, "spread_by_frame [frame, particles, surface]": history,
            "lattice_ball": measure(lattice_ball(sim.count, d0)), "largest_relative_increase_in_a_step": worst_increase}


if __name__ == "__main__":
    numbers = [a for a in sys.argv[1:] if "=" not in a]
    print(json.dumps(main(int(numbers[0]) if numbers else 60, tuple(a for a in sys.argv[1:] if "=" in a))))
