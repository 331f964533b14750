"""Cube to sphere in zero gravity: how round the drop is after FRAMES frames (goal: radial spread under 3%).

meniscus/scenes/cube_to_sphere.toml: a cube of 1728 particles, zero gravity, surface tension only. The radial
spread is std/mean of the surface radius, measured two ways: the outermost free-surface particle in
each of 48 equal solid-angle bins (sensitive to the particles' own disorder at the surface, about
d0/3, which alone is 4% of this drop's radius), and the vertices of the liquid surface reconstructed
from the particles (meniscus.render.surface, what a renderer shows; its colour field over 2.4 d0). Both
are held under 3% at the last frame; the spread every 10 frames and that of the ideal, a lattice
ball of the same particle count, are printed for reference. (The objective's monotonicity within a
step is a unit test: tests/test_descent.py.)

Run: python -m validation.checks.cube_to_sphere [FRAMES] [KEY=VALUE ...]   (default 60 frames, about 30 s;
KEY=VALUE as `meniscus run --set`, e.g. surface_tension.colour_support=0.5 surface_tension.cohesion=0.05)
"""

from __future__ import annotations

import sys

import numpy as np

from meniscus.analysis.contact_angle import free_surface
from meniscus.render.surface import reconstruct_surface
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict

TOLERANCE = 0.03  # std/mean of the surface radius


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


def main(frames: int = 60, settings: tuple[str, ...] = ()) -> None:
    verdict = Verdict("cube_to_sphere")
    scene = Scene.load("cube_to_sphere", ['simulation.device="cpu"', *settings])
    sim = Simulation(scene)
    d0 = scene.spacing
    measure = lambda x: (round(spread(x, scene.support), 4), round(surface_spread(x, d0), 4))  # noqa: E731
    history = [(0, *measure(sim.positions()))]
    for f in range(1, frames + 1):
        sim.advance(1)
        if f % 10 == 0 or f == frames:
            history.append((f, *measure(sim.positions())))
            print(f"  cube_to_sphere: frame {f}: radial spread {history[-1][1]:.4f} (particles), "
                  f"{history[-1][2]:.4f} (surface)", flush=True)
    _, particles, surface = history[-1]
    verdict.expect(f"radial spread at frame {frames}, outermost particles", particles, at_most=TOLERANCE, digits=3)
    verdict.expect(f"radial spread at frame {frames}, reconstructed surface", surface, at_most=TOLERANCE, digits=3)
    verdict.details = {"particles": sim.count, "spread_by_frame [frame, particles, surface]": history,
                       "lattice_ball": measure(lattice_ball(sim.count, d0)), "settings": list(settings)}
    verdict.finish()


if __name__ == "__main__":
    numbers = [a for a in sys.argv[1:] if "=" not in a]
    main(int(numbers[0]) if numbers else 60, tuple(a for a in sys.argv[1:] if "=" in a))
