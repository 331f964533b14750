"""sigma from the model's own energy on lattice slabs against the half-space sum that `sigma = ...` uses.

A scene that asks for `surface_tension.sigma` gets its kappa_f from the exact half-space sum of the
pair kernel (meniscus.surface_units). Here sigma is measured instead on the solver's own objective:
four lattice slabs (two widths, two thicknesses), their energy with cohesion against without, split
into bulk, face, edge and constant parts by a least-squares fit (validation.common.sigma), so that
edges and corners do not leak into sigma. Goal: the two agree within 1%. The adhesion energy W_adh of
a slab on a plane of 2 triangles is printed with Young-Dupre's angles, cos(theta) = W_adh / sigma - 1,
which the contact_angles check compares with settled drops.

Run: python -m validation.checks.surface_energy [COLOUR_SUPPORT [EXPANSION_STIFFNESS]]   (about 10 s;
default the scene's colour support, 0.625 h, at the kappa_f of sigma = 4.268 N/m)
"""

from __future__ import annotations

import sys

from meniscus.scene import COLOUR_SUPPORT
from meniscus.surface_units import expansion_sigma, sigma_per_kappa
from validation.checks.verdict import Verdict
from validation.common import D0, adhesion_energy, same_sigma_cohesion, sigma, young_dupre

TOLERANCE = 0.01  # relative


def main(colour_support: float = COLOUR_SUPPORT, expansion: float = 0.0) -> None:
    verdict = Verdict("surface_energy")
    cohesion = same_sigma_cohesion(colour_support)
    half_space = cohesion * sigma_per_kappa(D0, 2.0 * colour_support * 2.4, 1000.0) + expansion_sigma(D0, 2.4 * D0, expansion)
    measured = sigma(cohesion, colour_support, expansion)
    print(f"  surface_energy: sigma {measured:.4f} N/m on the slabs, {half_space:.4f} N/m by the half-space sum")
    verdict.expect("slab sigma against the half-space sum, relative difference", abs(measured / half_space - 1),
                   at_most=TOLERANCE, digits=2)
    per_ratio = adhesion_energy(cohesion, colour_support, expansion)
    verdict.details = {"colour_support": colour_support, "expansion_stiffness": expansion, "cohesion": cohesion,
                       "sigma": measured, "sigma_half_space": half_space, "W_adh_per_unit_ratio": per_ratio,
                       "young_dupre_degrees": {r: round(young_dupre(r, per_ratio, measured), 2)
                                               for r in (0.0, 0.25, 0.5, 0.75, 1.0, 1.5)}}
    verdict.finish()


if __name__ == "__main__":
    main(*(float(a) for a in sys.argv[1:]))
