"""The solids' terms of a particle: the exact boundary integrals (meniscus.boundary) of W, for the
solid's share rho0 Phi of the density (the bulk term), and of Psi, for adhesion, or a first-order
model of them around where they were last integrated (solver.boundary_update).

Integrating the triangles is the costliest part of an evaluation near a solid, and over a step a
particle moves a fraction of h: so a descent may integrate them once, at its start (RECORD), and
model them to first order around that point for its trials (MODEL), with their gradients held
there (-N, -N_Psi), so that the energy and the gradient the descent uses stay consistent.
"when_moved" keeps a model over steps (REFRESH) until the particle has moved `model_reach` from
where it was recorded."""

from __future__ import annotations

import warp as wp

from meniscus.boundary import BoundaryTerms, boundary_integrals
from meniscus.params import SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)


@wp.func
def solid_integrals(x: wp.vec3, S: SolidParams, h: float) -> BoundaryTerms:
    if S.triangles == 0:
        return BoundaryTerms()
    return boundary_integrals(x, S.mesh, S.points, S.indices, S.two_sided, S.skip_edges, S.adhesion, h, S.psi)


EXACT = wp.constant(0)  # boundary_mode: integrate the triangles
RECORD = wp.constant(1)  # integrate, and keep the result as the step's model
MODEL = wp.constant(2)  # first-order model around the recorded point (solver.boundary_update "every_step" or K)
REFRESH = wp.constant(3)  # RECORD where the particle has moved model_reach from its recorded point, else MODEL


@wp.func
def resolved_mode(x: wp.vec3, i: int, S: SolidParams, mode: int, model_x: wp.array(dtype=wp.vec3)) -> int:
    """`mode` with REFRESH decided for particle i at x: RECORD where it has moved model_reach from
    where its model was recorded, else REFRESH (which then reads the model, as MODEL does)."""
    if mode == REFRESH:
        moved = x - model_x[i]
        if wp.dot(moved, moved) > S.model_reach * S.model_reach:
            return RECORD
    return mode


@wp.func
def far_terms(x: wp.vec3, i: int, S: SolidParams, mode: int, model_x: wp.array(dtype=wp.vec3),
              model: wp.array(dtype=BoundaryTerms)) -> BoundaryTerms:
    """The terms of a particle with no triangle within reach for the whole step (predict's
    solid_far): zero, without a query, and recorded as boundary_terms would record the integrals
    there (zero too), so that a model kept over steps is the same whether it was integrated or not."""
    b = BoundaryTerms()
    if resolved_mode(x, i, S, mode, model_x) == RECORD:
        model_x[i] = x
        model[i] = b
    return b


@wp.func
def boundary_terms(x: wp.vec3, i: int, S: SolidParams, h: float, mode: int, model_x: wp.array(dtype=wp.vec3),
                   model: wp.array(dtype=BoundaryTerms)) -> BoundaryTerms:
    """The solid's terms at x: exact, or Phi and the adhesion energy to first order around the
    point last recorded (the step's start, the latest anchor, or with REFRESH an earlier step's
    start), with their gradients (-N, -N_Psi) held there (so the energy and the gradient the descent
    uses stay consistent)."""
    mode = resolved_mode(x, i, S, mode, model_x)
    if mode == EXACT or mode == RECORD:
        b = solid_integrals(x, S, h)
        if mode == RECORD:
            model_x[i] = x
            model[i] = b
        return b
    b = model[i]
    dx = x - model_x[i]
    b.phi = b.phi - wp.dot(b.n_w, dx)
    b.adhesion = b.adhesion - wp.dot(b.adhesion_n, dx)
    return b
