"""How strongly the liquid layers parallel to its free surface and to a wall: shells in a drop,
flat layers on a plate.

A liquid's density is uniform to within the particle scale a few particles below any surface. A
particle arrangement that stacks into shells parallel to the surface, and into flat layers on a
wall, is a solid-like structure: for a drop's shape or its contact line to move, particles must
hop between layers, which a zero-temperature model never does unless a force pushes them over.
This study runs one drop of the shipped liquid (or the starts check's water) and measures, at
the end:
  * shell contrast: the particles' depths below the drop's free surface (a sphere fitted through
    its outermost particles, `surface_sphere`), binned by 0.1 d0 over depths 0.5-4.5 d0, each
    bin's count divided by its share of a uniform sphere's, and the relative spread (std / mean)
    of those counts. Evenly stacked shells give about 2-3, a uniform liquid the counting noise
    of the same number of points (`floor`, from uniform random points in the same sphere);
  * wall contrast (a drop on the plate): the same spread of the heights of the particles within
    0.6 of the base radius, over 0-4 d0;
  * layer spacing: the first peak of the depth histogram's autocorrelation (d0);
  * the median fluid density deficit 1 - rho_fluid / rho0 by depth (bands 1 d0 wide from the
    surface), which shows how the deficit of the missing neighbours is shared out: over two or
    three layers, as a kernel sum over a uniform liquid has it, or by the outermost alone.
Starts: "free" (a sphere far from the plate in zero gravity), "touch" (a sphere resting on the
plate, asked for ANGLE), "pancake" (the starts check's four-layer square, asked for ANGLE). Every
start is cut from a lattice; --jitter A moves each particle by up to A d0 first (seed --seed), so
that a layering that forms is not the lattice's memory.

Run: python -m validation.studies.layering START [ANGLE] [--frames F] [--jitter A] [--seed S] [--liquid scene|water] [--particles N]
(defaults: ANGLE 60, 100 frames, no jitter, the shipped liquid at the starts check's 2,196
particles; --particles N: the shipped liquid at N particles with validation.studies.drop_size's
settings; one CPU thread, 1-3 min at 2,196 particles). Prints one JSON line. Against another tree: the same command with PYTHONPATH at it.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.spatial import cKDTree

import validation.checks.contact_angle_starts as starts
from meniscus.kernels import SIGMA, spline_w_numpy
from validation.studies import drop_size

BIN = 0.1  # histogram bin, d0
SHELL_DEPTHS = (0.5, 4.5)  # depths below the free surface that the shell contrast covers, d0
WALL_HEIGHTS = (0.0, 4.0)  # heights above the plate that the wall contrast covers, d0
CLEAR_OF_WALL = 2.0  # particles closer than this (d0) to the plate take no part in the surface fit


def fit_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere through `points` (centre, radius): |x|^2 = 2 c.x + (R^2 - |c|^2) is linear."""
    a = np.c_[2.0 * points, np.ones(len(points))]
    sol, *_ = np.linalg.lstsq(a, (points**2).sum(1), rcond=None)
    centre = sol[:3]
    return centre, float(np.sqrt(sol[3] + centre @ centre))


def clear_of_plate(x: np.ndarray, plate: float | None) -> np.ndarray:
    """The particles farther than CLEAR_OF_WALL above a plate at height `plate` (all: no plate)."""
    return x[:, 2] > plate + CLEAR_OF_WALL if plate is not None else np.ones(len(x), bool)


def surface_sphere(x: np.ndarray, above: float | None) -> tuple[np.ndarray, float]:
    """The drop's free surface as a sphere (positions in d0), leaving out the particles within
    CLEAR_OF_WALL of a plate at height `above` (None: no plate): fitted first through the sixth
    with the fewest neighbours within 1.6 d0, then again through the sixth farthest from that
    sphere's centre (the first choice can take some of the layer below)."""
    free = clear_of_plate(x, above)
    counts = np.array([len(n) for n in cKDTree(x).query_ball_point(x, 1.6)])
    centre, _ = fit_sphere(x[free & (counts <= np.percentile(counts[free], 15))])
    dist = np.linalg.norm(x - centre, axis=1)
    return fit_sphere(x[free & (dist >= np.percentile(dist[free], 85))])


def spread(values: np.ndarray, lo: float, hi: float, weight=None) -> tuple[float, np.ndarray]:
    """(std / mean of the bin counts over [lo, hi) in BIN bins, each divided by `weight` at the bin's
    centre when given; the counts)."""
    edges = np.arange(lo, hi + 1e-9, BIN)
    counts, _ = np.histogram(values, bins=edges)
    counts = counts.astype(float)
    if weight is not None:
        counts = counts / weight(0.5 * (edges[:-1] + edges[1:]))
    return float(counts.std() / counts.mean()), counts


def shell_contrast(x: np.ndarray, centre: np.ndarray, radius: float, keep: np.ndarray) -> tuple[float, np.ndarray]:
    """The shell contrast of the particles `keep` of x (d0) below the sphere (centre, radius)."""
    depth = radius - np.linalg.norm(x[keep] - centre, axis=1)
    return spread(depth, *SHELL_DEPTHS, weight=lambda d: (radius - d) ** 2)


def layer_spacing(counts: np.ndarray) -> float | None:
    """The first peak of the autocorrelation of the binned counts past a lag of 0.5 d0 (d0), or None."""
    c = counts - counts.mean()
    auto = np.correlate(c, c, mode="full")[len(c) - 1:]
    first = int(round(0.5 / BIN))
    peaks = [k for k in range(first, len(auto) - 1) if auto[k] > auto[k - 1] and auto[k] >= auto[k + 1] and auto[k] > 0]
    return peaks[0] * BIN if peaks else None


def poisson_floor(count: int, centre: np.ndarray, radius: float, above: float | None, seed: int = 0) -> float:
    """The shell contrast of `count` uniform random points in the same sphere (cut by the plate),
    measured against the same sphere: what counting noise alone gives."""
    rng = np.random.default_rng(seed)
    pts = []
    while sum(len(p) for p in pts) < count:
        p = rng.uniform(-radius, radius, (4 * count, 3))
        p = p[(p**2).sum(1) < radius**2] + centre
        if above is not None:
            p = p[p[:, 2] > above]
        pts.append(p)
    p = np.concatenate(pts)[:count]
    return shell_contrast(p, centre, radius, clear_of_plate(p, above))[0]


def measure(x: np.ndarray, plate: float | None, deficit: np.ndarray | None = None) -> dict:
    """The layering figures of positions x (d0); `plate`: the plate's height (d0), None for a free
    drop; `deficit`: each particle's fluid density deficit, for its medians by depth."""
    centre, radius = surface_sphere(x, plate)
    keep = clear_of_plate(x, plate)
    contrast, counts = shell_contrast(x, centre, radius, keep)
    out = {"surface_radius_d0": radius, "shell_contrast": contrast, "layer_spacing_d0": layer_spacing(counts),
           "floor": poisson_floor(int(keep.sum()), centre, radius, plate)}
    if deficit is not None:
        depth = radius - np.linalg.norm(x - centre, axis=1)
        out["deficit_by_depth"] = {}
        for a, b in [(-1.0, 0.5)] + [(a, a + 1.0) for a in (0.5, 1.5, 2.5, 3.5)]:
            band = keep & (depth >= a) & (depth < b)
            if band.any():
                out["deficit_by_depth"][f"{a:g}-{b:g}"] = float(np.median(deficit[band]))
    if plate is not None:
        r = np.hypot(x[:, 0], x[:, 1])
        on_plate = x[:, 2] < plate + 1.0
        out["wall_contrast"] = None  # a drop off the plate (bounced, or broken up) has no wall layers
        if on_plate.any():
            base = np.percentile(r[on_plate], 95)
            out["wall_contrast"] = spread(x[r < 0.6 * base, 2] - plate, *WALL_HEIGHTS)[0]
    return out


def kernel_pairs(x: np.ndarray, support: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pair (i, j), i < j, within the support: their indices, x_j - x_i and the spline w(q) at
    q = |x_j - x_i| / h, in float64 (the model's kernel is W = (8 / pi h^3) w(q))."""
    pairs = cKDTree(x).query_pairs(support, output_type="ndarray")
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    return pairs, d, spline_w_numpy(np.linalg.norm(d, axis=1) / support)


def fluid_deficits(x: np.ndarray, support: float, mass: float, rest_density: float) -> np.ndarray:
    """1 - rho_fluid / rho0 of every particle (positions in m): the model's kernel sum over the fluid
    (self term included, the lattice-corrected mass), here in float64."""
    pairs, _, w = kernel_pairs(x, support)
    sums = np.ones(len(x))  # the self term, w(0) = 1
    np.add.at(sums, pairs[:, 0], w)
    np.add.at(sums, pairs[:, 1], w)
    return 1.0 - mass * (SIGMA / support**3) * sums / rest_density


def scene_settings(start: str, angle: float, liquid: str, particles: int | None) -> list[str]:
    """The starts check's settings for `liquid`, or with `particles` particles of the shipped
    liquid those of validation.studies.drop_size; "free" is the touching sphere moved away from
    the plate, in zero gravity."""
    if particles is not None:
        base = drop_size.settings(angle, "touch" if start == "free" else start, particles)
    else:
        base = starts.settings(liquid, "touch" if start == "free" else start, angle)
    if start == "free":
        return [*base, "simulation.gravity=[0.0,0.0,0.0]", "fluid[0].center=[0.0,0.0,0.3]"]
    return base


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m validation.studies.layering")
    parser.add_argument("start", choices=("free", "touch", "pancake"))
    parser.add_argument("angle", type=float, nargs="?", default=60.0)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--jitter", type=float, default=0.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--liquid", choices=tuple(starts.LIQUIDS), default="scene")
    parser.add_argument("--particles", type=int, default=None, help="the shipped liquid at this many particles")
    args = parser.parse_args(argv)

    from meniscus.scene import Scene
    from meniscus.simulation import Simulation

    scene = Scene.load(str(starts.SCENE), ['simulation.device="cpu"', "simulation.threads=1",
                                           *scene_settings(args.start, args.angle, args.liquid, args.particles)])
    sim = Simulation(scene)
    d0 = scene.spacing
    if args.jitter:
        n = sim.count
        x = sim.run_state.x.numpy()
        rng = np.random.default_rng(args.seed)
        x[:n] += (rng.uniform(-args.jitter, args.jitter, (n, 3)) * d0).astype(np.float32)
        if args.start != "free":
            x[:n, 2] = np.maximum(x[:n, 2], 0.5 * d0)  # still above the plate
        sim.run_state.x.assign(x)
    plate = None if args.start == "free" else 0.0
    fluid = sim.solver.model.params

    def figures() -> dict:
        x = sim.positions().astype(np.float64)
        return measure(x / d0, plate, fluid_deficits(x, fluid.h, fluid.mass, fluid.rho0))

    first = figures()
    sim.advance(args.frames)
    last = figures()
    out = {"start": args.start, "angle": args.angle, "liquid": args.liquid, "jitter": args.jitter, "seed": args.seed,
           "frames": args.frames, "particles": sim.count, "at_start": first, "at_end": last}
    print(json.dumps(out), flush=True)
    return out


if __name__ == "__main__":
    main()
