"""Adhesion: the solid's part of the surface energy (meniscus.objective.cohesion derives both parts
from one squared-colour-gradient functional),

    E_adh = sum_i V0 sum_T K_T Phi_Psi,T(x_i),   dE_adh/dx_i = -V0 N_Psi,i,

a boundary integral of the pair kernel Psi over each solid, weighted by the solid's K_T
(`adhesion`, or the value `contact_angle` maps to: meniscus.calibration). Phi_Psi and
N_Psi = -grad Phi_Psi come from the exact triangle integrals (meniscus.boundary) or their model
(meniscus.objective.solid_terms), in the same pass as the solid's share of the density. Psi is
negative beyond its short range, so near a solid Phi_Psi < 0 and contact lowers the energy.
"""

import warp as wp

from meniscus.boundary import BoundaryTerms


@wp.func
def adhesion_energy(b: BoundaryTerms, volume: float) -> float:
    """V0 sum_T K_T Phi_Psi,T at the particle (b.adhesion holds the weighted sum)."""
    return volume * b.adhesion


@wp.func
def adhesion_gradient(adhesion_n: wp.vec3, volume: float) -> wp.vec3:
    """-d/dx_i of adhesion_energy, V0 N_Psi (the sum subtracts it: dE/dx_i = -V0 N_Psi)."""
    return volume * adhesion_n
