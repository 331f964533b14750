"""Effective surface tension sigma(kappa_f) and adhesion energy W_adh(kappa_s) from lattice slabs.

sigma: the cohesion energy of lattice slabs, split by a fit E = e_bulk N + sigma A + lambda L + c
over four slabs (two widths, two thicknesses; A the surface area, L the total edge length), so
that the edges' and corners' energy does not leak into sigma; compared with the exact half-space
value of meniscus.surface_units (what `sigma = ...` in a scene uses). W_adh: minus the adhesion
energy per contact area of a slab resting on a plane of 2 triangles. Young-Dupre then predicts
cos(theta) = W_adh / sigma - 1 (with this energy the solid-air term is 0 and the liquid-solid
interface keeps its cohesive surface energy, so W_adh is the adhesion energy alone).
Run: .venv/bin/python -m validation.surface_energy [COLOUR_SUPPORT [EXPANSION_STIFFNESS]]
(default: the scene default, 0.625; each colour support in h takes the kappa_f that gives the same
sigma as kappa_f = 0.05 at 0.5, 4.268 N/m, and the adhesion ratios are kappa_s / that kappa_f.)
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np


from meniscus.scene import COLOUR_SUPPORT, Scene
from meniscus.simulation import Simulation
from meniscus.surface_units import expansion_sigma, sigma_per_kappa

D0 = 0.005
SIDE = 24  # particles along x and y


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
    at a free surface too) add to a lattice slab, against none of them."""
    data = slab_scene(side, n_layers, cohesion, adhesion if with_plane else None, colour_support, expansion)

    def energy(sim: Simulation) -> float:
        sim.x_pred.assign(sim.x)
        return sim.objective()

    on = Simulation(Scene.from_dict(data))
    data["surface_tension"]["cohesion"] = 0.0
    data["solver"]["expansion_stiffness"] = 0.0
    if with_plane:
        data["solid"][0]["adhesion"] = 0.0
    off = Simulation(Scene.from_dict(data))
    return energy(on) - energy(off), on.count


def sigma(cohesion: float, colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> float:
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


def main(colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> dict:
    cohesion = same_sigma_cohesion(colour_support)
    per_kappa = sigma_per_kappa(D0, 2.0 * colour_support * 2.4, 1000.0)  # Psi's support over d0
    s = sigma(cohesion, colour_support, expansion)
    rows = []
    for ratio in (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0):
        w = adhesion_energy(ratio * cohesion, colour_support, expansion)
        c = w / s - 1.0
        rows.append({"ratio": ratio, "W_adh": w, "predicted_angle": math.degrees(math.acos(max(-1.0, min(1.0, c))))})
    return {"colour_support": colour_support, "expansion_stiffness": expansion, "cohesion": cohesion, "sigma": s,
            "sigma_half_space": cohesion * per_kappa + expansion_sigma(D0, 2.4 * D0, expansion),
            "sigma_per_kappa": (s - expansion_sigma(D0, 2.4 * D0, expansion)) / cohesion, "rows": rows}


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:]]
    print(json.dumps(main(*args), indent=2))
