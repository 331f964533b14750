"""sigma at the allowed colour supports: from the solver's own energy of lattice slabs (the fit of
validation/surface_energy.py) against the half-space sum of meniscus.surface_units, which the
scene key `sigma = ...` uses. kappa_f is the one that keeps sigma = 4.268 N/m (d0 = 0.005 m).

Run: .venv/bin/python -m validation.sigma_colour_support
"""

from __future__ import annotations

import json

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from meniscus.surface_units import sigma_per_kappa

D0 = 0.005
SETTINGS = [(0.5, 0.05), (0.625, 0.07102)]  # (colour support in h, kappa_f)


def slab_energy(side: int, layers: int, cohesion: float, colour_support: float) -> tuple[float, int]:
    """The cohesion energy of a side x side x layers lattice slab, and its particle count."""
    size = [side * D0, side * D0, layers * D0]
    data = {"simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu", "threads": 1},
            "surface_tension": {"cohesion": cohesion, "colour_support": colour_support},
            "fluid": [{"shape": "box", "center": [0.0, 0.0, size[2] / 2], "size": size}]}

    def energy(sim: Simulation) -> float:
        sim.x_pred.assign(sim.x)
        return sim.objective()

    on = Simulation(Scene.from_dict(data))
    data["surface_tension"]["cohesion"] = 0.0
    return energy(on) - energy(Simulation(Scene.from_dict(data))), on.count


def main() -> dict:
    out = {}
    for colour_support, kappa in SETTINGS:
        rows, energies = [], []
        for side in (16, 28):
            for layers in (6, 10):
                e, n = slab_energy(side, layers, kappa, colour_support)
                a, c = side * D0, layers * D0
                rows.append([n, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])  # E = e N + sigma A + lambda L + c
                energies.append(e)
        sigma = float(np.linalg.solve(np.array(rows), np.array(energies))[1])
        out[colour_support] = {"kappa_f": kappa, "sigma_slabs": sigma,
                               "sigma_half_space": kappa * sigma_per_kappa(D0, 2 * colour_support * 2.4, 1000.0)}
        print(colour_support, out[colour_support], flush=True)
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
