"""Bulk energy per unit volume, s = rho/rho0; the particle's energy is V0 f.

Compression, on rho_i that counts fluid neighbours and the solid (Phi_i): (lambda/4)(s^2 - 1)^2 for s > 1.
Expansion, on the liquid's own density (fluid neighbours only), with stiffness mu
(`solver.expansion_stiffness`, 0 by default), in the deficit d = 1 - s_fluid:
    mu d^2 / 2                                   for d <= EXPANSION_FULL,
    a Hermite fade of the force to zero          for EXPANSION_FULL < d < EXPANSION_FREE,
    constant (no force)                          for d >= EXPANSION_FREE.
So a liquid's interior resists expanding below rho0, while a free surface (the outermost layer of
a flat lattice has s = 0.79, a looser one less) and spray feel nothing: there is no tensile
instability where the kernel sum falls short by itself. Why it is needed: a wide colour kernel's
Psi pushes close neighbours apart, and with compression alone nothing holds the interior at rho0
(VALIDATION.md, "A wider colour kernel"). Why the liquid's own density: with the solid's share
counted, the layer on a wall would be an interior and pull itself together, an adhesion that no
kappa_s controls (a drop with no adhesion ended at 110 instead of about 155 degrees).
"""

import warp as wp

EXPANSION_FULL = wp.constant(0.02)  # deficit up to which the expansion energy is quadratic
EXPANSION_FREE = wp.constant(0.05)  # deficit from which it costs nothing more (and pulls nothing)


@wp.func
def expansion_energy(d: float, mu: float) -> float:
    """The expansion part at deficit d >= 0: its force mu d, faded by 1 - 3t^2 + 2t^3 past EXPANSION_FULL."""
    if d <= EXPANSION_FULL:
        return 0.5 * mu * d * d
    t = wp.min((d - EXPANSION_FULL) / (EXPANSION_FREE - EXPANSION_FULL), 1.0)
    t2 = t * t
    fade = t - t * t2 + 0.5 * t2 * t2  # integral of 1 - 3t^2 + 2t^3
    return mu * EXPANSION_FULL * (0.5 * EXPANSION_FULL + (EXPANSION_FREE - EXPANSION_FULL) * fade)


@wp.func
def expansion_force(d: float, mu: float) -> float:
    """d(expansion_energy)/dd."""
    if d <= EXPANSION_FULL:
        return mu * d
    if d >= EXPANSION_FREE:
        return 0.0
    t = (d - EXPANSION_FULL) / (EXPANSION_FREE - EXPANSION_FULL)
    return mu * EXPANSION_FULL * (1.0 - t * t * (3.0 - 2.0 * t))


@wp.func
def bulk_energy(rho: float, rho_fluid: float, rho0: float, stiffness: float, expansion: float) -> float:
    s = wp.max(rho / rho0, 1.0)
    t = s * s - 1.0
    return 0.25 * stiffness * t * t + expansion_energy(wp.max(1.0 - rho_fluid / rho0, 0.0), expansion)


@wp.func
def compression_derivative(rho: float, rho0: float, stiffness: float) -> float:
    """df/drho of the compression part."""
    s = rho / rho0
    if s <= 1.0:
        return 0.0
    return stiffness * s * (s * s - 1.0) / rho0


@wp.func
def expansion_derivative(rho_fluid: float, rho0: float, expansion: float) -> float:
    """df/drho_fluid of the expansion part."""
    return -expansion_force(wp.max(1.0 - rho_fluid / rho0, 0.0), expansion) / rho0


@wp.func
def bulk_curvature(rho: float, rho_fluid: float, rho0: float, stiffness: float, expansion: float) -> float:
    """d2f/drho2 for the descent's diagonal preconditioner (its only use). Compression: taken at
    rest for a particle within 5% below it (the exact value jumps from 0 to 2 lambda / rho0^2 at
    rest, and a step sized as if the particle were free compresses it: droplet 8.8 -> 7.1
    iterations per step). Expansion: mu / rho0^2 wherever it pulls (never less than the truth)."""
    s = rho / rho0
    c = float(0.0)
    if s > 0.95:
        c = stiffness * (3.0 * wp.max(s, 1.0) ** 2.0 - 1.0)
    d = 1.0 - rho_fluid / rho0
    if d > 0.0 and d < EXPANSION_FREE:
        c += expansion
    return c / (rho0 * rho0)


@wp.func
def bulk_pair_force(grad_w: wp.vec3, fp_i: float, fp_j: float, volume_mass: float) -> wp.vec3:
    """The pair (i, j)'s part of d/dx_i sum_k V0 f(rho_k) through the fluid's density sums,
    V0 m (f'_i + f'_j) gradW_ij (volume_mass = V0 m): antisymmetric in (i, j)."""
    return (volume_mass * (fp_i + fp_j)) * grad_w


@wp.func
def bulk_solid_force(fp_solid: float, rho0: float, volume: float, normal_integral: wp.vec3) -> wp.vec3:
    """The part of d/dx_i V0 f(rho_i) through the solid's share rho0 Phi_i of the density, whose
    gradient is -rho0 N_i (meniscus.boundary), with the sign left to the sum: V0 f'_solid rho0 N_i."""
    return (volume * fp_solid * rho0) * normal_integral
