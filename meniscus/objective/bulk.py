"""Bulk energy per unit volume, s = rho/rho0; the particle's energy is V0 f.

Two-sided about rest. Compression, on the density rho_i that counts fluid neighbours and the solid
(Phi_i): (lambda/4)(s^2 - 1)^2 for s > 1. Expansion, on the liquid's own density (fluid neighbours
only), in the deficit d = 1 - s_fluid, with stiffness mu (`expansion_stiffness` below):
    mu d^2 / 2                                   for d <= HELD,
    a Hermite fade of the force to zero          for HELD < d < 2 HELD,
    constant (no force)                          for d >= 2 HELD.
The fade is the free surface's cut-off: the interior is held at rho0 from both sides, while the
outermost layer (a flat lattice's has d = 0.21) and spray feel nothing, so a kernel sum that falls
short by itself at a free surface pulls nothing together. What the expansion side must hold is the
tension the liquid's own surface puts on it: a surface zone a few d0 wide carries a tension of order
sigma_c / d0 (sigma_c the cohesion's share of sigma), and held for less than about ten times that
it swells (docs/method.md, "The bulk energy"). So mu is capillary, not the compression's lambda: it
bears HOLD_FACTOR sigma_c / d0 at the deficit HELD. A tension side as stiff as the compression side
(mu = 2 lambda) roughens the particle-scale energy landscape wherever lambda d0 / sigma is large
(water at 2.5 mm particles: 7,000): under tension the particles pair up (the tensile instability of
SPH) and contact lines pin. With no cohesion nothing pulls the liquid apart and mu = 0. On the
liquid's own density because, counted with the solid's share, the layer on a wall would be an
interior and pull itself together, an adhesion that no kappa_s controls.

Binding. Past the deficit BOUND, which no particle of a flat face reaches (the outermost layer's is
0.21) but the particles of a sheet one or two layers thick do, the energy rises again,
B (d - BOUND)^2 / 2. Without it a sheet of particles has less energy per particle spread out
than at the spacing d0: the cohesion pair kernel Psi is repulsive at short range, and the window
has faded out, so nothing holds a sheet together and a drop in gravity, or one on a wetting solid,
runs out as a film one particle thick. B is the least stiffness at which a free square monolayer
never lowers its energy by spreading from d0, 22.3 sigma_c / d0 for any liquid (sigma_c and d0
set both Psi's pull and the window; meniscus.young_dupre.InterfaceModel.sheet_energy), rounded up
to BINDING_FACTOR sigma_c / d0. A flat face and the interior feel none of it (docs/method.md,
"The bulk energy").
"""

import warp as wp

HELD = 0.02  # deficit held in full: ten times a settled drop's interior spread, a tenth of the outer layer's deficit
HOLD_FACTOR = 12.0  # the tension held in full at HELD, in units of the capillary pressure sigma_c / d0
BOUND = wp.constant(0.3)  # deficit past which a particle is bound to its neighbours (a sheet's particles, not a face's)
BINDING_FACTOR = 24.0  # B in units of sigma_c / d0: above the least that keeps a monolayer at d0 (22.3)
# B as a multiple of mu * HELD, so that it follows each liquid's window with no parameter of its own
BINDING_PER_WINDOW = wp.constant(BINDING_FACTOR / HOLD_FACTOR)


def expansion_stiffness(cohesive_sigma: float, spacing: float) -> float:
    """mu (Pa): the stiffness at which the expansion side bears HOLD_FACTOR sigma_c / d0 at the
    deficit HELD. Measured on a free 2196-particle drop (sigma_c / d0 = 680 Pa): a window that
    bore 2.3 sigma_c / d0 let the interior cavitate (densities down to 0.82 rho0), 4.7 and 7 let the
    skin swell (the drop's mean density 0.69 and 0.80 of rho0), 9.4 and 14 gave the same drop (0.83)."""
    return HOLD_FACTOR * cohesive_sigma / (spacing * HELD)


@wp.func
def expansion_energy(d: float, mu: float, held: float) -> float:
    """The expansion part at deficit d >= 0: mu d^2 / 2 up to `held`, its force mu d then faded by
    1 - 3t^2 + 2t^3 to zero at 2 held, constant beyond, and the binding past BOUND."""
    e = 0.5 * mu * d * d
    if d > held:
        t = wp.min((d - held) / held, 1.0)
        t2 = t * t
        fade = t - t * t2 + 0.5 * t2 * t2  # integral of 1 - 3t^2 + 2t^3
        e = mu * held * held * (0.5 + fade)
    if d > BOUND:
        e += 0.5 * BINDING_PER_WINDOW * mu * held * (d - BOUND) * (d - BOUND)
    return e


@wp.func
def expansion_force(d: float, mu: float, held: float) -> float:
    """d(expansion_energy)/dd."""
    if d <= held:
        return mu * d
    if d > BOUND:
        return BINDING_PER_WINDOW * mu * held * (d - BOUND)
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
    wherever it pulls, and the binding's B past BOUND (never less than the truth)."""
    s = rho / rho0
    c = float(0.0)
    if s > 0.95:
        c = stiffness * (3.0 * wp.max(s, 1.0) ** 2.0 - 1.0)
    d = 1.0 - rho_fluid / rho0
    if d > 0.0 and d < 2.0 * held:
        c += expansion
    if d > BOUND:
        c += BINDING_PER_WINDOW * expansion * held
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
