"""Set-ups that several checks and studies share: the lattice-slab energies and the Fig. 2 sweep's drop.

Slab energies. sigma: the cohesion energy of lattice slabs, split by a fit E = e_bulk N + sigma A +
lambda L + c over four slabs (two widths, two thicknesses; A the surface area, L the total edge
length), so that the edges' and corners' energy does not leak into sigma. W_adh: minus the adhesion
energy per contact area of a slab resting on a plane of 2 triangles. Young-Dupre then predicts
cos(theta) = W_adh / sigma - 1 (with this energy the solid-air term is 0 and the liquid-solid
interface keeps its cohesive surface energy, so W_adh is the adhesion energy alone). Each colour
support takes the kappa_f that gives the same sigma as kappa_f = 0.05 at 0.5 h (4.268 N/m).

The sweep's drop: meniscus/scenes/droplet.toml (2196 particles) at gravity 0.3 m/s^2 (Bond number 0.12),
started from the scene's centre or one of five shifts of up to half a particle spacing (which change
where the lattice meets the plane: a beading drop's contact line stops where its start leads it).
"""

from __future__ import annotations

import math

import numpy as np

from meniscus.analysis.contact_angle import drop_angle, sessile_drop
from meniscus.analysis.sessile import SessileDrop
from meniscus.scene import COLOUR_SUPPORT, Scene
from meniscus.simulation import Simulation
from meniscus.surface_units import sigma_per_kappa

D0 = 0.005
SIDE = 24  # particles along x and y

GRAVITY = 0.3  # the sweep's gravity, m/s^2 (Bond number 0.12)
STARTS = ("[0.0,0.0,0.045]", "[0.0013,0.0007,0.045]", "[-0.001,0.0021,0.046]",
          "[0.0021,-0.0012,0.045]", "[-0.0017,-0.0009,0.0455]", "[0.0005,0.0025,0.0445]")
# solver.expansion_stiffness (Pa) of a colour support that needs it (the wider kernels held at rho0)
EXPANSION = {0.6625: 2.0e5, 0.675: 2.0e5, 0.6875: 2.0e5}


def slab_scene(side: int, n_layers: int, cohesion: float, adhesion: float | None,
               colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> dict:
    """A lattice slab of side x side x n_layers particles in zero gravity, resting on a plane of 2
    triangles with this adhesion (None: no plane)."""
    size = [side * D0, side * D0, n_layers * D0]
    return {
        "simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
        "solver": {"expansion_stiffness": expansion},
        "surface_tension": {"cohesion": cohesion, "colour_support": colour_support},
        "fluid": [{"shape": "box", "center": [0.0, 0.0, size[2] / 2], "size": size}],
        "solid": [] if adhesion is None else [{"shape": "plane", "size": [1.0, 1.0], "adhesion": adhesion}],
    }


def surface_energy(n_layers: int, cohesion: float, adhesion: float, with_plane: bool,
                   side: int = SIDE, colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> tuple[float, int]:
    """The energy that cohesion, adhesion and the bulk term's resistance to expansion (which costs
    at a free surface too) add to a lattice slab, against none of them. Both simulations hold the
    same particles against the same (initial) inertia target, so the inertia term cancels."""
    data = slab_scene(side, n_layers, cohesion, adhesion if with_plane else None, colour_support, expansion)
    on = Simulation(Scene.from_dict(data))
    data["surface_tension"]["cohesion"] = 0.0
    data["solver"]["expansion_stiffness"] = 0.0
    if with_plane:
        data["solid"][0]["adhesion"] = 0.0
    off = Simulation(Scene.from_dict(data))
    return on.objective() - off.objective(), on.count


def sigma(cohesion: float, colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> float:
    """sigma (N/m) of the lattice slabs' free faces."""
    rows, rhs = [], []
    for side in (16, 28):
        for layers in (6, 10):
            e, n = surface_energy(layers, cohesion, 0.0, False, side, colour_support, expansion)
            a, c = side * D0, layers * D0
            rows.append([n, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])
            rhs.append(e)
    return float(np.linalg.solve(np.array(rows), np.array(rhs))[1])


def adhesion_energy(adhesion: float, colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> float:
    """W_adh: the energy per contact area that the slab loses by resting on the plane. With a
    resistance to expansion (on the liquid's own density) the face on the plane keeps the expansion
    energy of a free face, so the free slab's energy is taken off: W_adh is the adhesion's alone."""
    e, _ = surface_energy(6, 0.0, adhesion, True, SIDE, colour_support, expansion)
    free = surface_energy(6, 0.0, 0.0, False, SIDE, colour_support, expansion)[0] if expansion else 0.0
    return -(e - free) / (SIDE * D0) ** 2


def same_sigma_cohesion(colour_support: float) -> float:
    """kappa_f that gives, at this colour support, the sigma of kappa_f = 0.05 at 0.5 (4.268 N/m)."""
    return 0.05 * sigma_per_kappa(D0, 2.4, 1000.0) / sigma_per_kappa(D0, 2.0 * colour_support * 2.4, 1000.0)


def young_dupre(ratio: float, w_per_ratio: float, st: float) -> float:
    """Young-Dupre's angle (deg) at kappa_s/kappa_f = ratio, from W_adh at ratio 1 and sigma."""
    return math.degrees(math.acos(max(-1.0, min(1.0, ratio * w_per_ratio / st - 1.0))))


def sweep_settings(colour_support: float) -> list[str]:
    """The scene settings of the sweep at this colour support (the kappa_f of a cohesive sigma of
    4.268 N/m, GRAVITY, and the expansion stiffness it needs)."""
    expansion = [f"solver.expansion_stiffness={EXPANSION[colour_support]}"] if colour_support in EXPANSION else []
    return [f"surface_tension.cohesion={round(same_sigma_cohesion(colour_support), 5)}",
            f"surface_tension.colour_support={colour_support}", f"simulation.gravity=[0.0,0.0,-{GRAVITY}]", *expansion]


def sweep_drop(colour_support: float) -> SessileDrop:
    """The sweep's drop for the gravity correction, as `meniscus contact-angle` builds it for a run."""
    return sessile_drop(Scene.load("droplet", sweep_settings(colour_support)), 2196)


def settled_angle(scene_path: str, settings: list[str], frames: int = 60) -> dict:
    """Run a drop on the plane at z = 0 for `frames` frames on one CPU thread and read its angle as
    `meniscus contact-angle` does: the spherical-cap fit over the last third of the frames (2
    atan(h/r) where the drop is too flat for a cap), and that reading as the true angle of a drop
    sagging at the scene's gravity (the reading itself where there is nothing to correct, or the drop
    is too flat to)."""
    scene = Scene.load(scene_path, ['simulation.device="cpu"', "simulation.threads=1", *settings])
    sim = Simulation(scene)
    sim.advance(frames - frames // 3)
    caps, heights = [], []
    for _ in range(frames // 3):
        sim.advance(1)
        est = drop_angle(sim.positions().astype(np.float64), 0.0, scene.spacing, scene.support)
        heights.append(est.height_degrees)
        if est.cap_degrees is not None:
            caps.append(est.cap_degrees)
    cap = float(np.mean(caps)) if len(caps) == len(heights) else None
    drop = sessile_drop(scene, sim.count)
    reading = cap if cap is not None else float(np.mean(heights))
    true = drop.true_angle(cap) if drop is not None and cap is not None else None
    return {"reading": reading, "reading_std": float(np.std(caps or heights)),
            "true": reading if true is None else true,  # a drop too flat for the correction keeps its reading
            "particles": sim.count, "mean_iterations": sim.descent_report()["mean_iterations"]}
