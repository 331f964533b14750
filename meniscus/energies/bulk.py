"""One-sided bulk energy per unit volume: f(rho) = (lambda/4)(s^2 - 1)^2 with s = max(rho/rho0, 1).

Only compression costs energy, so a free surface stays free (no tensile instability); the
particle's energy is V0 f(rho_i) and rho_i counts fluid neighbours and the solid (Phi_i).
"""

import warp as wp


@wp.func
def bulk_energy(rho: float, rho0: float, stiffness: float) -> float:
    s = wp.max(rho / rho0, 1.0)
    t = s * s - 1.0
    return 0.25 * stiffness * t * t


@wp.func
def bulk_derivative(rho: float, rho0: float, stiffness: float) -> float:
    """df/drho."""
    s = rho / rho0
    if s <= 1.0:
        return 0.0
    return stiffness * s * (s * s - 1.0) / rho0


@wp.func
def bulk_curvature(rho: float, rho0: float, stiffness: float) -> float:
    """d2f/drho2 for the descent's diagonal preconditioner (its only use), taken at rest for a particle
    within 5% below it: the exact value jumps from 0 to 2 lambda / rho0^2 at rest, and a step sized
    as if the particle were free compresses it (droplet: 8.8 -> 7.1 iterations per step)."""
    s = rho / rho0
    if s <= 0.95:
        return 0.0
    return stiffness * (3.0 * wp.max(s, 1.0) ** 2.0 - 1.0) / (rho0 * rho0)
