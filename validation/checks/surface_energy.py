"""sigma from the model's own energy on lattice slabs against the half-space sum that `sigma = ...` uses.

A scene that asks for `surface_tension.sigma` gets its kappa_f from the exact half-space sum of the
pair kernel (meniscus.surface_units), after the bulk term's own share. Here the cohesion's sigma is
measured instead on the solver's own objective: four lattice slabs (two widths, two thicknesses),
their energy with cohesion against without, split into bulk, face, edge and constant parts by a
least-squares fit (validation.common.sigma), so that edges and corners do not leak into sigma.
Goal: the two agree within 1%. Also: the adhesion energy W_adh of a slab on a plane of 2 triangles
(solver's triangle integrals) against the same on meniscus.young_dupre's unrelaxed lattice slab
(half-space quadrature of Psi), within 1%: the two routes to the energies that `contact_angle` is computed from.

Run: python -m validation.checks.surface_energy   (about 10 s; the shipped droplet's sigma)
"""

from __future__ import annotations

import numpy as np

from meniscus.scene import Scene
from meniscus.young_dupre import LAYERS
from validation.checks.verdict import Verdict
from validation.common import D0, SIGMA, adhesion_energy, sigma

TOLERANCE = 0.01  # relative


def main() -> None:
    verdict = Verdict("surface_energy")
    scene = Scene.load("droplet", [f"surface_tension.sigma={SIGMA}"])
    cohesion = scene.cohesion
    # with cohesion on, the bulk window is the cohesion's (meniscus.objective.bulk.bulk_window), so the
    # slabs' difference holds the bulk term's surface energy at that window less at the floor's
    window = scene._bulk_sigma(scene._cohesive_sigma) - scene._bulk_sigma(0.0)
    half_space = cohesion * scene._sigma_per_kappa + window
    measured = sigma(cohesion)
    print(f"  surface_energy: sigma {measured:.4f} N/m on the slabs, {half_space:.4f} N/m by the half-space sums "
          f"(the cohesion's {cohesion * scene._sigma_per_kappa:.4f} and the bulk window's {window:.4f})", flush=True)
    verdict.expect("slab sigma against the half-space sum, relative difference", abs(measured / half_space - 1),
                   at_most=TOLERANCE, digits=2)
    model = scene.interfaces
    z = (np.arange(LAYERS) + 0.5) * D0
    k_s = cohesion * scene.surface_unit
    lattice = -float(model.spacing**3 * k_s * model._at("phi_psi", z).sum()) / D0**2
    solver = adhesion_energy(cohesion)
    print(f"  surface_energy: W_adh at kappa_s = kappa_f {solver:.4f} N/m (solver), {lattice:.4f} N/m (young_dupre "
          f"lattice slab); relaxed Young angles at kappa_s/kappa_f 0.5 / 1.0: {model.angle(0.5 * k_s):.1f} / "
          f"{model.angle(k_s):.1f} deg", flush=True)
    verdict.expect("W_adh, solver against young_dupre's lattice slab, relative difference", abs(lattice / solver - 1),
                   at_most=TOLERANCE, digits=2)
    verdict.details = {"cohesion": cohesion, "sigma_cohesion": measured, "sigma_half_space": half_space,
                       "W_adh_solver": solver, "W_adh_lattice": lattice,
                       "young_degrees": {r: round(model.angle(r * k_s), 2) for r in (0.0, 0.25, 0.5, 0.75, 1.0, 1.2)}}
    verdict.finish()


if __name__ == "__main__":
    main()
