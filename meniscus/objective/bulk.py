"""Bulk energy per unit volume, s = rho/rho0; the particle's energy is V0 f.

One equation of state, two-sided about rest: f = (lambda/4)(s^2 - 1)^2 for s > 1 on the density
rho_i that counts fluid neighbours and the solid (Phi_i), and, on the liquid's own density (fluid
neighbours only) in the deficit d = 1 - s_fluid, with mu = 2 lambda so that f'' is the same on
both sides of rest (meniscus.model):
    mu d^2 / 2                                   for d <= EXPANSION_FULL,
    a Hermite fade of the force to zero          for EXPANSION_FULL < d < EXPANSION_FREE,
    constant (no force)                          for d >= EXPANSION_FREE.
The fade is the free surface's cut-off: the interior is held at rho0 from both sides, while the
outermost layer (a flat lattice's has d = 0.21) and spray feel nothing, so there is no tensile
instability where the kernel sum falls short by itself. The window's edges come from what it must
separate (docs/method.md, "The bulk energy"): EXPANSION_FULL is twice the larger of the deficit of a
flat lattice's second layer (0.0022) and the spread of a settled drop's interior density (0.002),
so every interior particle is held; EXPANSION_FREE = 2 EXPANSION_FULL keeps the fade's surface
energy, mu EXPANSION_FULL EXPANSION_FREE / 2 per unit volume of the outer layer, small. On the
liquid's own density because, counted with the solid's share, the layer on a wall would be an
interior and pull itself together, an adhesion that no kappa_s controls.
"""

import warp as wp

HELD_FLOOR = 0.005  # twice the larger of a flat lattice's second-layer deficit and a settled drop's interior spread
HOLD_FACTOR = 12.0  # the tension held in full, in units of the capillary pressure sigma_c / d0
BULK_WINDOW_WIDEST = 0.05  # held beyond this (free at 0.1) would reach the outer layer's own deficit (0.21)


def bulk_window(cohesive_sigma: float, spacing: float, mu: float) -> float:
    """The deficit up to which the interior is held in full (it is free from twice it): the larger
    of HELD_FLOOR and the deficit at which mu bears HOLD_FACTOR sigma_c / d0. The surface zone of a
    drop carries a tension of order sigma_c / d0 (its interface is a few d0 wide); held for less,
    it swells. Measured on a free 2196-particle drop at sigma_c / (mu d0) = 2e-3: the window
    holding 2.3 sigma/d0 cavitated the interior, 4.7 and 7 swelled the skin (its mean density 0.69
    and 0.80 of rho0 against 0.83), 9.4 and 14 gave the same drop (docs/method.md)."""
    return max(HELD_FLOOR, HOLD_FACTOR * cohesive_sigma / (spacing * mu))

@wp.func
def expansion_energy(d: float, mu: float, held: float) -> float:
    """The expansion part at deficit d >= 0: mu d^2 / 2 up to `held`, its force mu d then faded by
    1 - 3t^2 + 2t^3 to zero at 2 held, and constant beyond."""
    if d <= held:
        return 0.5 * mu * d * d
    t = wp.min((d - held) / held, 1.0)
    t2 = t * t
    fade = t - t * t2 + 0.5 * t2 * t2  # integral of 1 - 3t^2 + 2t^3
    return mu * held * held * (0.5 + fade)


@wp.func
def expansion_force(d: float, mu: float, held: float) -> float:
    """d(expansion_energy)/dd."""
    if d <= held:
        return mu * d
    if d >= 2.0 * held:
        return 0.0
    t = (d - held) / held
    return mu * held * (1.0 - t * t * (3.0 - 2.0 * t))


@wp.func
def bulk_energy(rho: float, rho_fluid: float, rho0: float, stiffness: float, expansion: float, held: float) -> float:
    s = wp.max(rho / rho0, 1.0)
    t = s * s - 1.0
    return 0.25 * stiffness * t * t + expansion_energy(wp.max(1.0 - rho_fluid / rho0, 0.0), expansion, held)


@wp.func
def compression_derivative(rho: float, rho0: float, stiffness: float) -> float:
    """df/drho of the compression part."""
    s = rho / rho0
    if s <= 1.0:
        return 0.0
    return stiffness * s * (s * s - 1.0) / rho0


@wp.func
def expansion_derivative(rho_fluid: float, rho0: float, expansion: float, held: float) -> float:
    """df/drho_fluid of the expansion part."""
    return -expansion_force(wp.max(1.0 - rho_fluid / rho0, 0.0), expansion, held) / rho0


@wp.func
def bulk_curvature(rho: float, rho_fluid: float, rho0: float, stiffness: float, expansion: float, held: float) -> float:
    """d2f/drho2 for the descent's diagonal preconditioner (its only use). Compression: taken at
    rest for a particle within 5% below it (the exact value jumps from 0 to 2 lambda / rho0^2 at
    rest, and a step sized as if the particle were free compresses it). Expansion: mu / rho0^2
    wherever it pulls (never less than the truth)."""
    s = rho / rho0
    c = float(0.0)
    if s > 0.95:
        c = stiffness * (3.0 * wp.max(s, 1.0) ** 2.0 - 1.0)
    d = 1.0 - rho_fluid / rho0
    if d > 0.0 and d < 2.0 * held:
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
