"""Collisions with the solids: continuous collision along every move (the prediction and each of
the descent's trials), so a particle never ends inside a closed solid or behind a shell, and the
queries that tell where no triangle is near (which let most particles skip them)."""

from __future__ import annotations

import warp as wp

from meniscus.params import SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

FAR_AWAY = wp.constant(1.0e30)  # the distance to solids that no query reached (distance_within)


@wp.func
def distance_within(x: wp.vec3, radius: float, S: SolidParams) -> float:
    """The distance from x to the nearest triangle where one lies within `radius`; beyond it, FAR."""
    if S.triangles == 0:
        return FAR_AWAY
    q = wp.mesh_query_point_no_sign(S.mesh, x, radius)
    if not q.result:
        return FAR_AWAY
    return wp.length(wp.mesh_eval_position(S.mesh, q.face, q.u, q.v) - x)


@wp.func
def nothing_within(x: wp.vec3, radius: float, S: SolidParams) -> bool:
    """No triangle within `radius` of x."""
    if S.triangles == 0:
        return True
    return not wp.mesh_query_point_no_sign(S.mesh, x, radius).result


@wp.func
def face_normal(S: SolidParams, face: int) -> wp.vec3:
    """Unit normal of triangle `face` as the solids are now (its winding's orientation)."""
    a = S.points[S.indices[3 * face]]
    return wp.normalize(wp.cross(S.points[S.indices[3 * face + 1]] - a, S.points[S.indices[3 * face + 2]] - a))


@wp.func
def keep_gap(x0: wp.vec3, x1: wp.vec3, S: SolidParams, gap: float) -> wp.vec3:
    """A move that ends within `gap` of a triangle it approached is lifted back to `gap` from it.

    The ray test stops a move a gap short of a face only along the move; a grazing move (along the
    face, slightly towards it) passes the extended ray and may end closer. Repeated, such moves
    crept to within float precision of the face (1e-9 m on a 0.3 m plane, measured), and the next
    move went through it. The lift is along the face's normal, by at most `gap`; if that meets
    another face (a corner) the particle does not move at all."""
    q = wp.mesh_query_point_no_sign(S.mesh, x1, gap)
    if not q.result:
        return x1
    p = wp.mesh_eval_position(S.mesh, q.face, q.u, q.v)
    n = face_normal(S, q.face)
    if wp.dot(x0 - p, n) < 0.0:  # the start's side
        n = -n
    depth = gap - wp.dot(x1 - p, n)
    if depth <= 0.0 or wp.dot(x1 - x0, n) >= 0.0:  # far enough, or moving away from it
        return x1
    if wp.mesh_query_ray(S.mesh, x1, n, depth).result:
        return x0
    return x1 + depth * n


@wp.func
def constrained_move(x0: wp.vec3, x1: wp.vec3, S: SolidParams, gap: float) -> wp.vec3:
    """Continuous collision along x0 -> x1: stop a gap off any triangle crossed, slide along it.

    x0 is on the allowed side (by induction from the seeding: predictions and every descent
    move go through here), so a particle never ends inside a closed solid or behind a shell.
    The stop is taken back along the path (by gap / cos of the incidence, at most to where the
    segment started), never off the hit point along its normal: the part of the path before the
    hit crosses nothing, whereas a point pushed off one face can land on or behind another where
    two meet (a particle in a box's corner left it that way).
    """
    if S.triangles == 0:
        return x1
    a = x0
    b = x1
    for it in range(4):
        d = b - a
        length = wp.length(d)
        if length <= 0.0:
            break
        direction = d / length
        hit = wp.mesh_query_ray(S.mesh, a, direction, length + gap)
        if not hit.result:
            break
        nrm = wp.normalize(hit.normal)
        cos_in = wp.dot(direction, nrm)
        if cos_in > 0.0:
            nrm = -nrm
            cos_in = -cos_in
        back = wp.min(hit.t, gap / wp.max(-cos_in, 1.0e-6))  # a gap off the face, on the free path
        contact = a + direction * (hit.t - back)
        rest = b - contact
        a = contact
        b = contact + rest - wp.min(wp.dot(rest, nrm), 0.0) * nrm
        if it == 3:
            b = contact
    return keep_gap(x0, b, S, gap)
