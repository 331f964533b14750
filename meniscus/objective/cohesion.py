"""Surface energy: cohesion and adhesion from one squared-colour-gradient functional (paper Eq. 4).

The energy is the integral over space of K_f/2 |grad c_f|^2 + K_s grad c_f . grad c_s: the
squared gradient of the total composition c_f + c_s with its own coefficient per part, the
|grad c_s|^2 part left out (it depends on the solid alone). With c_f = sum_j V W_c(x - x_j) and
c_s = W_c * (indicator of the solid), both integrals are exact:

    E_coh = K_f/2 V^2 sum_i sum_j Psi(|x_i - x_j|)          (a pair sum; Psi of meniscus.surface_kernel)
    E_adh = sum_i V sum_T K_T Phi_Psi,T(x_i)                 (a boundary integral of Psi, as for Phi)

Psi is positive at short range and negative beyond, with zero integral: a particle with missing
neighbours (at a free surface, or alone) has higher energy, which is surface tension; near a
solid Phi_Psi < 0, so contact lowers the energy, which is adhesion. K_T = 0 means no adhesion,
and larger K_T means more wetting. Why not the literal |grad c(x_i)|^2 sampled at particles:
docs/method.md.
"""

import warp as wp

from meniscus.surface_kernel import PsiKernel, pair_energy_and_force


@wp.func
def cohesion_pair_terms(d: wp.vec3, r2: float, weight: float, K: PsiKernel) -> wp.vec4:
    """(particle i's half of the pair (i, j) energy, d/dx_i of the pair's whole energy) at d = x_i - x_j,
    r2 = |d|^2, weight = K_f V^2 / 2: (weight Psi, 2 weight grad Psi), from one evaluation of Psi (the
    density pass takes both, as the gradient depends on the positions alone)."""
    t = pair_energy_and_force(d, r2, K)
    return wp.vec4(weight * t[0], (2.0 * weight) * t[1], (2.0 * weight) * t[2], (2.0 * weight) * t[3])
