"""Inertia: (m / 2 dt^2) |x - x*|^2, the term that makes the minimiser a backward-Euler step.

Divided by m d0^2 / dt^2 this is the paper's 1/2 |x - x*|^2 / d0^2 (Eq. 8); keeping physical
units lets every other term carry SI coefficients (Pa for the bulk stiffness).
"""

import warp as wp


@wp.func
def inertia_energy(x: wp.vec3, x_pred: wp.vec3, weight: float) -> float:
    """weight = m / dt^2."""
    d = x - x_pred
    return 0.5 * weight * wp.dot(d, d)


@wp.func
def inertia_gradient(x: wp.vec3, x_pred: wp.vec3, weight: float) -> wp.vec3:
    return weight * (x - x_pred)


@wp.func
def inertia_curvature(weight: float) -> float:
    """d2/dx2 of the inertia term (the same in every direction): its part of the preconditioner."""
    return weight
