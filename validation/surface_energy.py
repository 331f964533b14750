"""Effective surface tension sigma(kappa_f) and adhesion energy W_adh(kappa_s) from lattice slabs.

sigma: the cohesion energy of a lattice slab, minus its bulk share, per area of its surface
(two slabs of different thickness give the bulk energy per particle). W_adh: minus the adhesion
energy per contact area of a slab resting on a plane of 2 triangles. Young-Dupre then predicts
cos(theta) = W_adh / sigma - 1 (with this energy the solid-air term is 0 and the liquid-solid
interface keeps its cohesive surface energy, so W_adh is the adhesion energy alone).
Run: .venv/bin/python validation/surface_energy.py
"""

from __future__ import annotations

import json
import math


from meniscus.scene import Scene
from meniscus.simulation import Simulation

D0 = 0.005
SIDE = 24  # particles along x and y


def surface_energy(n_layers: int, cohesion: float, adhesion: float, with_plane: bool) -> tuple[float, int]:
    size = [SIDE * D0, SIDE * D0, n_layers * D0]
    data = {
        "simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
        "surface_tension": {"cohesion": cohesion},
        "fluid": [{"shape": "box", "center": [0.0, 0.0, size[2] / 2], "size": size}],
        "solid": [{"shape": "plane", "size": [1.0, 1.0], "adhesion": adhesion}] if with_plane else [],
    }

    def energy(sim: Simulation) -> float:
        sim.x_pred.assign(sim.x)
        sim.neighbors.build(sim.x, sim.count)
        sim.energy.zero_()
        sim.done.zero_()
        sim._density(sim.x, sim.fields, sim.energy, sim.x_pred)
        return float(sim.energy.numpy()[0])

    on = Simulation(Scene.from_dict(data))
    data["surface_tension"]["cohesion"] = 0.0
    if with_plane:
        data["solid"][0]["adhesion"] = 0.0
    off = Simulation(Scene.from_dict(data))
    return energy(on) - energy(off), on.count


def sigma(cohesion: float) -> float:
    e1, n1 = surface_energy(6, cohesion, 0.0, False)
    e2, n2 = surface_energy(10, cohesion, 0.0, False)
    per_particle = (e2 - e1) / (n2 - n1)
    a, c = SIDE * D0, 6 * D0
    area = 2 * a * a + 4 * a * c
    return (e1 - n1 * per_particle) / area


def adhesion_energy(adhesion: float) -> float:
    e, _ = surface_energy(6, 0.0, adhesion, True)
    return -e / (SIDE * D0) ** 2


if __name__ == "__main__":
    cohesion = 0.05
    s = sigma(cohesion)
    rows = []
    for ratio in (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0):
        w = adhesion_energy(ratio * cohesion)
        c = w / s - 1.0
        rows.append({"ratio": ratio, "W_adh": w, "predicted_angle": math.degrees(math.acos(max(-1.0, min(1.0, c))))})
    print(json.dumps({"cohesion": cohesion, "sigma": s, "sigma_per_kappa": s / cohesion, "rows": rows}, indent=2))
