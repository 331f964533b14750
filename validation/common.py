"""Set-ups that several checks and studies share: the lattice-slab energies and the Fig. 2 sweep's drop.

Slab energies. sigma: the cohesion energy of lattice slabs, split by a fit E = e_bulk N + sigma A +
lambda L + c over four slabs (two widths, two thicknesses; A the surface area, L the total edge
length), so that the edges' and corners' energy does not leak into sigma. W_adh: minus the adhesion
energy per contact area of a slab resting on a plane of 2 triangles. These are unrelaxed lattice
readings of the solver's own objective; meniscus.young_dupre relaxes the slabs.

The sweep's drop: meniscus/scenes/droplet.toml (2196 particles) at gravity 0.3 m/s^2 (Bond number 0.12),
started from the scene's centre or one of five shifts of up to half a particle spacing (which change
where the lattice meets the plane: a beading drop's contact line stops where its start leads it).
"""

from __future__ import annotations

import numpy as np

from meniscus.analysis.contact_angle import drop_angle, sessile_drop, summarise
from meniscus.analysis.sessile import SessileDrop
from meniscus.scene import Scene
from meniscus.simulation import Simulation

D0 = 0.005
SIDE = 24  # particles along x and y

GRAVITY = 0.3  # the sweep's gravity, m/s^2 (Bond number 0.12)
SIGMA = 4.27  # N/m, the shipped droplet's
STARTS = ("[0.0,0.0,0.045]", "[0.0013,0.0007,0.045]", "[-0.001,0.0021,0.046]",
          "[0.0021,-0.0012,0.045]", "[-0.0017,-0.0009,0.0455]", "[0.0005,0.0025,0.0445]")


def slab_scene(side: int, n_layers: int, cohesion: float, adhesion: float | None) -> dict:
    """A lattice slab of side x side x n_layers particles in zero gravity, resting on a plane of 2
    triangles with this adhesion (None: no plane)."""
    size = [side * D0, side * D0, n_layers * D0]
    return {
        "simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
        "surface_tension": {"cohesion": cohesion},
        "fluid": [{"shape": "box", "center": [0.0, 0.0, size[2] / 2], "size": size}],
        "solid": [] if adhesion is None else [{"shape": "plane", "size": [1.0, 1.0], "adhesion": adhesion}],
    }


def surface_energy(n_layers: int, cohesion: float, adhesion: float, with_plane: bool,
                   side: int = SIDE) -> tuple[float, int]:
    """The energy that cohesion and adhesion add to a lattice slab, against neither. Both simulations
    hold the same particles against the same (initial) inertia target, so the inertia term cancels,
    and the bulk term, the same in both, cancels too (its own surface energy: tests/test_bulk.py)."""
    data = slab_scene(side, n_layers, cohesion, adhesion if with_plane else None)
    on = Simulation(Scene.from_dict(data))
    data["surface_tension"]["cohesion"] = 0.0
    if with_plane:
        data["solid"][0]["adhesion"] = 0.0
    off = Simulation(Scene.from_dict(data))
    return on.objective() - off.objective(), on.count


def sigma(cohesion: float) -> float:
    """The cohesion's sigma (N/m) on the lattice slabs' free faces."""
    rows, rhs = [], []
    for side in (16, 28):
        for layers in (6, 10):
            e, n = surface_energy(layers, cohesion, 0.0, False, side)
            a, c = side * D0, layers * D0
            rows.append([n, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])
            rhs.append(e)
    return float(np.linalg.solve(np.array(rows), np.array(rhs))[1])


def adhesion_energy(adhesion: float) -> float:
    """W_adh: the energy per contact area that the slab loses by resting on the plane."""
    e, _ = surface_energy(6, 0.0, adhesion, True, SIDE)
    return -e / (SIDE * D0) ** 2


def sweep_settings() -> list[str]:
    """The sweep's scene settings: the shipped liquid at GRAVITY."""
    return [f"surface_tension.sigma={SIGMA}", f"simulation.gravity=[0.0,0.0,-{GRAVITY}]"]


def sweep_drop() -> SessileDrop:
    """The sweep's drop for the gravity correction, as `meniscus contact-angle` builds it for a run."""
    return sessile_drop(Scene.load("droplet", sweep_settings()), 2196)


def settled_angle(scene_path: str, settings: list[str], frames: int = 60, watch=None,
                  longest: int | None = None) -> dict:
    """Run a drop on the plane at z = 0 for `frames` frames on one CPU thread and read its angle as
    `meniscus contact-angle` does: the spherical-cap fit over the last third of the frames (2
    atan(h/r) where the drop is too flat for a cap), and that reading as the true angle of a drop
    sagging at the scene's gravity (the reading itself where there is nothing to correct, or the drop
    is too flat to). `watch(sim, frame)`, if given, is called after every frame. Also whether the drop
    had settled over the frames read (meniscus.analysis.contact_angle.settling: its angle and base
    radius over their second half against their first, and the angle's spread), which the reading
    alone does not say. With `longest`, a drop that has not settled runs on, a third of `frames` at a
    time, and is read again over the last third of all the frames run, until it has settled or
    `longest` frames have run (`frames_run` says how many): a window that grows with the run spans
    the slow swings that a short one can catch at one phase."""
    scene = Scene.load(scene_path, ['simulation.device="cpu"', "simulation.threads=1", *settings])
    sim = Simulation(scene)
    step = frames // 3
    advance_watched(sim, frames - step, watch, 0)
    estimates = []  # the drop's cap fit, height angle and base radius at each frame from frames - step on
    run = frames - step
    while True:
        for _ in range(step):
            advance_watched(sim, 1, watch, run)
            run += 1
            estimates.append(drop_angle(sim.positions().astype(np.float64), 0.0, scene.spacing, scene.support))
        result = reading(scene, sim.count, estimates[len(estimates) - run // 3:])
        if longest is None or result["settled"] is not False or run + step > longest:
            break
    return {**result, "frames_run": run, "mean_iterations": sim.descent_report()["mean_iterations"],
            "positions": sim.positions()}


def advance_watched(sim: Simulation, frames: int, watch, done: int) -> None:
    """`frames` more frames, `watch(sim, frame)` after each if given (frame counted from `done`)."""
    if watch is None:
        sim.advance(frames)
        return
    for k in range(frames):
        sim.advance(1)
        watch(sim, done + k + 1)


def reading(scene: Scene, count: int, estimates: list) -> dict:
    """`settled_angle`'s reading over these frames' estimates (meniscus.analysis.contact_angle.drop_angle,
    summarised as `meniscus contact-angle` does), and whether the drop had settled over them."""
    summary = summarise(estimates)
    cap = summary["spherical_cap"]["mean"] if summary["spherical_cap"] else None
    drop = sessile_drop(scene, count)
    value = summary["contact_angle"]
    true = drop.true_angle(cap) if drop is not None and cap is not None else None
    caps = [e.cap_degrees for e in estimates if e.cap_degrees is not None]
    spread = float(np.std(caps or [e.height_degrees for e in estimates]))
    return {"reading": value, "reading_std": spread,
            "true": value if true is None else true,  # a drop too flat for the correction keeps its reading
            "particles": count, **{k: summary[k] for k in ("settled", "angle_drift", "base_drift", "angle_spread")}}
