"""Exact per-triangle boundary integrals: the solid's share of the density and its gradient.

For a particle at x and a triangle T with unit normal n, let z = (x - a).n be the particle's height
over the triangle's plane, p = x - z n its foot point, and use polar coordinates (rho, theta)
around p in the plane. With r^2 = rho^2 + z^2 and r dr = rho drho, both integrals are exact in r:

    Phi_T = int_T G(r) (r_hat . n) / r^2 dA = sign(z) int dtheta [pf(zeta) - zeta/qR * pf(qR)]
    A_T   = int_T W(r) dA                   = (1/h) int dtheta [eta(qR) - eta(zeta)]

with zeta = |z|/h and qR = R(theta)/h the (clipped) distance to the triangle's far edge along
theta (METHOD.md section 3; kernels.py for pf and eta). The theta integral is split into one signed
sub-triangle (p, u, v) per edge, each cut where the edge crosses the support circle of radius
sqrt(h^2 - z^2); outside the circle the integrand is constant, inside it a Gauss rule integrates
a smooth function, in the angle phi from the perpendicular to the edge, where the ray meets the edge
at rho = c / cos(phi) (c the foot point's distance to the edge's line: one cosine per node, and the
terms that depend on the height alone cancel against the constant part). This is correct for
triangles of any size.

Sides: a closed mesh's triangles face out of the solid and contributions are signed, so the sum
is the kernel's share inside the solid. A triangle of an open shell is solid on its far side
from the particle (two-sided): its contribution is taken with |z| and the normal that faces the
particle. The gradient of Phi is -N with N = sum over triangles of n_facing * A_T.

Adhesion needs the same two integrals for the surface-energy pair kernel Psi instead of W
(meniscus.surface_kernel): Phi_Psi = int over the solid of Psi dV, whose gradient is -N_Psi.
They come from the same rays, so one pass over the triangles gives all four.
"""

from __future__ import annotations

import warp as wp

from meniscus.kernels import eta_of_q, pf_of_q
from meniscus.surface_kernel import eta_psi_of_q, pf_psi_of_q

# 8-point Gauss-Legendre rule on [-1, 1], symmetric nodes +-x_k with weights w_k.
GAUSS_X = wp.constant(wp.vec4(0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363))
GAUSS_W = wp.constant(wp.vec4(0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763))


@wp.func
def signed_angle(u: wp.vec3, p: wp.vec3, n: wp.vec3) -> float:
    """Angle from u to p about the axis n, in (-pi, pi); 0 when the foot point is on their line.

    The 0 matters when the foot point lies on an edge: that edge's sub-triangle has no area, and
    the other two edges then sweep exactly half a turn, as the triangle covers half the circle.
    """
    c = wp.dot(wp.cross(u, p), n)
    d = wp.dot(u, p)
    if wp.abs(c) <= 1.0e-7 * wp.length(u) * wp.length(p):
        return 0.0
    return wp.atan2(c, d)


@wp.struct
class TriangleTerms:
    phi: float  # Phi_T
    n_w: wp.vec3  # N_T = n_facing int_T W dA
    phi_psi: float  # int over the solid side of Psi, for this triangle (units 1/h^2)
    n_psi: wp.vec3  # n_facing int_T Psi dA


@wp.func
def ray_part(rho: float, z: float, zeta: float, h: float) -> wp.vec4:
    """The part of the (Phi, A) integrands per radian, for W and for Psi, that depends on where the
    ray leaves the triangle (at rho in the plane); the rest depends on the height alone (far_integrands)."""
    q_r = wp.min(wp.sqrt(rho * rho + z * z) / h, 1.0)
    ratio = 1.0
    if q_r > 0.0:
        ratio = wp.min(zeta / q_r, 1.0)
    return wp.vec4(-ratio * pf_of_q(q_r), eta_of_q(q_r), -ratio * pf_psi_of_q(q_r), eta_psi_of_q(q_r))


@wp.func
def far_ray_part(zeta: float) -> wp.vec4:
    """ray_part for rays that leave the support before the triangle ends (q_r = 1)."""
    return wp.vec4(-zeta * pf_of_q(1.0), eta_of_q(1.0), -zeta * pf_psi_of_q(1.0), eta_psi_of_q(1.0))


@wp.func
def far_integrands(zeta: float) -> wp.vec4:
    """The whole integrands for rays that leave the support before the triangle ends."""
    return far_ray_part(zeta) + wp.vec4(pf_of_q(zeta), -eta_of_q(zeta), pf_psi_of_q(zeta), -eta_psi_of_q(zeta))


@wp.func
def edge_chord(u: wp.vec3, e: wp.vec3, r2: float) -> wp.vec2:
    """Parameters [t1, t2] of the segment u + t e, t in [0, 1], within distance sqrt(r2) of the origin."""
    a2 = wp.dot(e, e)
    b = wp.dot(u, e)
    disc = b * b - a2 * (wp.dot(u, u) - r2)
    if disc <= 0.0 or a2 <= 0.0:
        return wp.vec2(0.0, 0.0)
    sq = wp.sqrt(disc)
    return wp.vec2(wp.clamp((-b - sq) / a2, 0.0, 1.0), wp.clamp((-b + sq) / a2, 0.0, 1.0))


@wp.func
def arc_correction(c: float, phi0: float, phi1: float, z: float, zeta: float, h: float, far: wp.vec4) -> wp.vec4:
    """Gauss rule over [phi0, phi1] of (integrands - their value for rays beyond the support), for an
    edge at in-plane distance c > 0 from the foot point, with phi the ray's angle from the
    perpendicular to the edge (so the ray meets the edge at rho = c / cos phi); `far` is
    far_ray_part(zeta), as the height's own terms cancel in the difference."""
    mid = 0.5 * (phi0 + phi1)
    half = 0.5 * (phi1 - phi0)
    acc = wp.vec4(0.0, 0.0, 0.0, 0.0)
    for k in range(4):
        for s in range(2):
            sgn = 1.0 - 2.0 * float(s)
            rho = c / wp.cos(mid + sgn * half * GAUSS_X[k])
            acc += GAUSS_W[k] * (ray_part(rho, z, zeta, h) - far)
    return acc * half


@wp.func
def edge_correction(u: wp.vec3, v: wp.vec3, n: wp.vec3, z: float, h: float, far: wp.vec4) -> wp.vec4:
    """Where the edge u -> v (relative to the foot point) passes inside the support circle, the
    integrals over the sub-triangle (foot, u, v) differ from far * (swept angle): this difference."""
    e = v - u
    length = wp.length(e)
    if length <= 0.0:
        return wp.vec4(0.0, 0.0, 0.0, 0.0)
    e_hat = e / length
    c = wp.dot(wp.cross(u, e_hat), n)  # signed distance from the foot point to the edge's line
    if wp.abs(c) * length <= 1.0e-7 * wp.length(u) * wp.length(v):
        return wp.vec4(0.0, 0.0, 0.0, 0.0)  # the foot point is on the edge's line: no area
    zeta = wp.abs(z) / h
    t = edge_chord(u, e, h * h - z * z)
    if t[1] <= t[0]:
        return wp.vec4(0.0, 0.0, 0.0, 0.0)  # the edge stays outside the circle: all its rays leave the support first
    along = wp.dot(u, e_hat)  # where u lies along the edge's line, from the perpendicular foot
    c_abs = wp.abs(c)
    arc = arc_correction(c_abs, wp.atan2(along + t[0] * length, c_abs), wp.atan2(along + t[1] * length, c_abs),
                         z, zeta, h, far)
    if c < 0.0:
        return -arc  # the edge turns clockwise about n as seen from the foot point
    return arc


@wp.func
def triangle_integrals(x: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3, two_sided: int, skip: int, h: float) -> TriangleTerms:
    """Phi_T and N_T of one triangle for a particle at x, for W and for Psi.

    The integrals are far * (angle the triangle subtends around the foot point, 2 pi inside, 0
    outside) plus a correction along each edge that enters the support circle. Bits of `skip` drop
    the edge terms of edges shared with a coplanar neighbour, where the two cancel exactly.
    """
    out = TriangleTerms()
    nn = wp.cross(b - a, c - a)
    area2 = wp.length(nn)
    if area2 <= 0.0:
        return out
    n = nn / area2
    z = wp.dot(x - a, n)
    if wp.abs(z) >= h:
        return out
    foot = x - z * n
    ua = a - foot
    ub = b - foot
    uc = c - foot
    if skip == 7:  # an interior triangle of a flat patch: only whether it holds the foot point matters
        lowest = wp.min(wp.min(wp.dot(wp.cross(ua, ub), n), wp.dot(wp.cross(ub, uc), n)), wp.dot(wp.cross(uc, ua), n))
        if lowest < -1.0e-7 * area2:
            return out
    zeta = wp.abs(z) / h
    sweep = signed_angle(ua, ub, n) + signed_angle(ub, uc, n) + signed_angle(uc, ua, n)
    s = sweep * far_integrands(zeta)
    far = far_ray_part(zeta)
    if (skip & 1) == 0:
        s += edge_correction(ua, ub, n, z, h, far)
    if (skip & 2) == 0:
        s += edge_correction(ub, uc, n, z, h, far)
    if (skip & 4) == 0:
        s += edge_correction(uc, ua, n, z, h, far)
    side = 1.0
    if z < 0.0:
        side = -1.0
    nf = n
    if two_sided == 0:
        s = wp.vec4(side * s[0], s[1], side * s[2], s[3])
    else:
        nf = side * n
    out.phi = s[0]
    out.n_w = nf * (s[1] / h)
    out.phi_psi = s[2] / (h * h)
    out.n_psi = nf * (s[3] / (h * h * h))
    return out


@wp.struct
class BoundaryTerms:
    phi: float  # the solid's share of the kernel
    n_w: wp.vec3  # N = -grad Phi
    adhesion: float  # sum of K_T Phi_Psi,T: the particle's adhesion energy is V times this
    adhesion_n: wp.vec3  # sum of K_T N_Psi,T = -grad adhesion


@wp.func
def boundary_integrals(
    x: wp.vec3,
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    indices: wp.array(dtype=wp.int32),
    two_sided: wp.array(dtype=wp.int32),
    skip_edges: wp.array(dtype=wp.int32),
    adhesion: wp.array(dtype=float),
    h: float,
) -> BoundaryTerms:
    """Phi, N and the adhesion-weighted Psi integrals over every triangle within the support of x."""
    acc = BoundaryTerms()
    ext = wp.vec3(h, h, h)
    query = wp.mesh_query_aabb(mesh, x - ext, x + ext)
    f = int(0)
    while wp.mesh_query_aabb_next(query, f):
        t = triangle_integrals(x, points[indices[3 * f + 0]], points[indices[3 * f + 1]], points[indices[3 * f + 2]],
                               two_sided[f], skip_edges[f], h)
        acc.phi += t.phi
        acc.n_w += t.n_w
        k = adhesion[f]
        acc.adhesion += k * t.phi_psi
        acc.adhesion_n += k * t.n_psi
    return acc
