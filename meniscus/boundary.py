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
a smooth function (the terms that depend on the height alone cancel against the constant part).
The rule's variable is w = asinh(s / c), s the position along the edge from the foot of the
perpendicular and c that perpendicular's length: the ray's angle is atan(sinh w), it meets the
edge at rho = c cosh w, and d(angle) = dw / cosh w (the sinh transformation of Johnston & Elliott,
Int. J. Numer. Meth. Eng. 62, 564, 2005). In the angle itself, an edge passing close to the foot
point (c small against the height) crowds all of rho's range into the ends of the interval, where
8 Gauss points missed up to 3% of the arc. The arc is split where it passes the perpendicular
(w = 0, where the weight 1/cosh w peaks) and into pieces at most 2.5 wide in w (an edge passing
very close to the foot point spans many units of w); pieces narrower than 1.4 (0.8, 0.2) take the
6- (4-, 2-) point rule, within 1.5e-5 of the largest piece there (measured against composite rules:
7.3e-6 at most; tests/test_boundary.py), so that the many small triangles of a fine mesh cost no
more than they must. tests/test_boundary.py checks single triangles against a direct area
quadrature (within 2.2e-6 of the largest value). This is correct for triangles of any size.

Sides: a closed mesh's triangles face out of the solid and contributions are signed, so the sum
is the kernel's share inside the solid. A triangle of an open shell is solid on its far side
from the particle (two-sided): its contribution is taken with |z| and the normal that faces the
particle. The gradient of Phi is -N with N = sum over triangles of n_facing * A_T.

Adhesion needs the same two integrals for the surface-energy pair kernel Psi instead of W
(meniscus.surface_kernel): Phi_Psi = int over the solid of Psi dV, whose gradient is -N_Psi.
Psi has its own support (2 `surface_tension.colour_support` h: 1.25 h at the default, h at
colour support h/2), so its arcs are cut at its own circle: an edge's part within the
smaller circle is one set of Gauss nodes for both kernels, the parts between the circles the larger
one's alone (bench_boundary on the face 1.06-1.10x). One pass over the triangles near a particle
gives all four, and Psi is integrated only for triangles with adhesion.
"""

from __future__ import annotations

import warp as wp

from meniscus.kernels import eta_of_q, pf_of_q
from meniscus.surface_kernel import PsiKernel, eta_psi_of_q, pf_psi_of_q

# Gauss-Legendre rules on [-1, 1] of 2, 4, 6 and 8 points (rows 0-3), as symmetric pairs: nodes
# +-x_k with weights w_k for the first row + 1 columns.
GaussRules = wp.types.matrix(shape=(4, 4), dtype=float)
GAUSS_X = wp.constant(GaussRules(0.5773502691896258, 0.0, 0.0, 0.0,
                                 0.3399810435848563, 0.8611363115940526, 0.0, 0.0,
                                 0.2386191860831969, 0.6612093864662645, 0.9324695142031521, 0.0,
                                 0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363))
GAUSS_W = wp.constant(GaussRules(1.0, 0.0, 0.0, 0.0,
                                 0.6521451548625461, 0.3478548451374538, 0.0, 0.0,
                                 0.4679139345726910, 0.3607615730481386, 0.1713244923791704, 0.0,
                                 0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763))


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


# An edge that stays this much (relative, in the squared radius) outside the larger support circle
# has no edge term (edge_chord finds no chord: the margin covers its rounding); a foot point this
# far inside or outside (in barycentric terms) sweeps the whole turn or nothing, without the angles.
CIRCLE_MARGIN = wp.constant(1.0e-4)
CLEAR_OF_EDGES = wp.constant(1.0e-5)
ARC_2_POINTS = wp.constant(0.2)  # pieces narrower than this in w take the 2-point rule,
ARC_4_POINTS = wp.constant(0.8)  # than this the 4-point rule,
ARC_6_POINTS = wp.constant(1.4)  # and than this the 6-point rule (all within 1.5e-5 of a piece there)
ARC_PIECE = wp.constant(2.5)  # and wider pieces are cut into pieces at most this wide
W_ONLY = wp.constant(1)  # which kernels an arc integrates: the density kernel W (support h),
PSI_ONLY = wp.constant(2)  # the surface pair kernel Psi (its own support, 2 colour_support h),
BOTH = wp.constant(3)  # or both, when their supports are the same and so are the arcs


@wp.func
def ray_part(r: float, inv_r: float, z_abs: float, zeta: float, inv_support: float, psi: bool, K: PsiKernel) -> wp.vec2:
    """The part of the (Phi, A) integrands per radian, of W or of Psi, that depends on where the ray
    leaves the triangle, at distance r from the particle (inv_r = 1 / r, shared by both kernels);
    the rest depends on the height alone (far_integrands). zeta = min(|z| / support, 1)."""
    q_r = wp.min(r * inv_support, 1.0)
    ratio = zeta  # zeta / q_r, with q_r = 1 beyond the support
    if q_r < 1.0:
        ratio = wp.min(z_abs * inv_r, 1.0)
    if psi:
        return wp.vec2(-ratio * pf_psi_of_q(q_r, K), eta_psi_of_q(q_r, K))
    return wp.vec2(-ratio * pf_of_q(q_r), eta_of_q(q_r))


@wp.func
def far_ray_part(zeta: float, zeta_psi: float, K: PsiKernel) -> wp.vec4:
    """ray_part of W and of Psi for rays that leave the support before the triangle ends (q_r = 1)."""
    return wp.vec4(-zeta * pf_of_q(1.0), eta_of_q(1.0), -zeta_psi * pf_psi_of_q(1.0, K), eta_psi_of_q(1.0, K))


@wp.func
def far_integrands(zeta: float, zeta_psi: float, K: PsiKernel) -> wp.vec4:
    """The whole integrands of W and of Psi for rays that leave the support before the triangle ends
    (zero once the height reaches the support: zeta = 1)."""
    return far_ray_part(zeta, zeta_psi, K) + wp.vec4(pf_of_q(zeta), -eta_of_q(zeta), pf_psi_of_q(zeta_psi, K),
                                                     -eta_psi_of_q(zeta_psi, K))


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
def gauss_rule(width: float) -> int:
    """The Gauss rule (row of GAUSS_X) for a piece of arc `width` wide in w: 8 points for wide
    pieces, 6, 4 or 2 for narrower ones, whose integrand varies less."""
    return wp.where(width < ARC_2_POINTS, 0, wp.where(width < ARC_4_POINTS, 1, wp.where(width < ARC_6_POINTS, 2, 3)))


@wp.func
def asinh(x: float) -> float:
    """asinh (not a Warp builtin), odd: asinh(0) = 0 exactly, where arcs are split."""
    a = wp.abs(x)
    return wp.sign(x) * wp.log(a + wp.sqrt(a * a + 1.0))


@wp.func
def arc_correction(c: float, w0: float, w1: float, z: float, h: float, K: PsiKernel, kernels: int,
                   far: wp.vec4) -> wp.vec4:
    """Gauss rule over [w0, w1] in w = asinh(s / c) (s the position along the edge from the foot of
    the perpendicular, one side of it) of (integrands - their value for rays beyond the support), of
    the `kernels` chosen, for an edge at in-plane distance c > 0 from the foot point; `far` is
    far_ray_part, as the height's own terms cancel in the difference."""
    mid = 0.5 * (w0 + w1)
    half = 0.5 * (w1 - w0)
    rule = gauss_rule(w1 - w0)
    z_abs = wp.abs(z)
    inv_h = 1.0 / h
    zeta = wp.min(z_abs * inv_h, 1.0)
    zeta_psi = wp.min(z_abs * K.inv_support, 1.0)
    acc_w = wp.vec2(0.0, 0.0)
    acc_psi = wp.vec2(0.0, 0.0)
    for k in range(rule + 1):
        for side in range(2):
            sgn = 1.0 - 2.0 * float(side)
            stretch = wp.cosh(mid + sgn * half * GAUSS_X[rule, k])
            rho = c * stretch
            weight = GAUSS_W[rule, k] / stretch
            r = wp.sqrt(rho * rho + z * z)
            inv_r = 1.0 / r
            if (kernels & W_ONLY) != 0:
                acc_w += weight * (ray_part(r, inv_r, z_abs, zeta, inv_h, False, K) - wp.vec2(far[0], far[1]))
            if (kernels & PSI_ONLY) != 0:
                acc_psi += weight * (ray_part(r, inv_r, z_abs, zeta_psi, K.inv_support, True, K) - wp.vec2(far[2], far[3]))
    return wp.vec4(acc_w[0], acc_w[1], acc_psi[0], acc_psi[1]) * half


@wp.func
def chord_arcs(t0: float, t1: float, length: float, along: float, c: float, z: float, h: float, K: PsiKernel,
               kernels: int, far: wp.vec4) -> wp.vec4:
    """The Gauss sums over the edge's parameters [t0, t1] (inside the circles of the `kernels`
    chosen), split where the edge passes the perpendicular."""
    if t1 <= t0:
        return wp.vec4(0.0, 0.0, 0.0, 0.0)
    w0 = asinh((along + t0 * length) / c)
    w1 = asinh((along + t1 * length) / c)
    if w0 < 0.0 and w1 > 0.0:
        return arc_pieces(c, w0, 0.0, z, h, K, kernels, far) + arc_pieces(c, 0.0, w1, z, h, K, kernels, far)
    return arc_pieces(c, w0, w1, z, h, K, kernels, far)


@wp.func
def edge_arcs(u: wp.vec3, e: wp.vec3, length: float, along: float, c: float, z: float, h: float, K: PsiKernel,
              with_psi: bool, far: wp.vec4) -> wp.vec4:
    """The Gauss sums over the parts of the edge u + t e within the support circles around the foot.

    With both kernels, the part within the smaller circle is one set of pieces for both (one
    cosh and one rho per node), and the parts between the circles are the larger one's alone; the
    smaller kernel's terms vanish beyond its circle, so cutting there also keeps the kink of its
    integrand at the ends of pieces."""
    if not with_psi:
        t = edge_chord(u, e, h * h - z * z)
        return chord_arcs(t[0], t[1], length, along, c, z, h, K, W_ONLY, far)
    inner = wp.min(h, K.support)
    outer = wp.max(h, K.support)
    t_out = edge_chord(u, e, outer * outer - z * z)
    if K.support == h:
        return chord_arcs(t_out[0], t_out[1], length, along, c, z, h, K, BOTH, far)
    alone = wp.where(K.support > h, PSI_ONLY, W_ONLY)  # the kernel of the larger circle
    t_in = edge_chord(u, e, inner * inner - z * z)
    if t_in[1] <= t_in[0]:
        return chord_arcs(t_out[0], t_out[1], length, along, c, z, h, K, alone, far)
    return (chord_arcs(t_out[0], t_in[0], length, along, c, z, h, K, alone, far)
            + chord_arcs(t_in[0], t_in[1], length, along, c, z, h, K, BOTH, far)
            + chord_arcs(t_in[1], t_out[1], length, along, c, z, h, K, alone, far))


@wp.func
def arc_pieces(c: float, w0: float, w1: float, z: float, h: float, K: PsiKernel, kernels: int, far: wp.vec4) -> wp.vec4:
    """arc_correction over [w0, w1] in equal pieces at most ARC_PIECE wide: an edge passing very
    close to the foot point spans many units of w, over which the kernels' knots (where rho nears
    the supports) are too narrow for one rule."""
    pieces = wp.max(int(wp.ceil((w1 - w0) / ARC_PIECE)), 1)
    step = (w1 - w0) / float(pieces)
    acc = wp.vec4(0.0, 0.0, 0.0, 0.0)
    for k in range(pieces):
        acc += arc_correction(c, w0 + float(k) * step, w0 + float(k + 1) * step, z, h, K, kernels, far)
    return acc


@wp.func
def segment_within(u: wp.vec3, e: wp.vec3, r2: float) -> bool:
    """Whether the segment u + t e, t in [0, 1], comes within distance sqrt(r2) of the origin."""
    a2 = wp.dot(e, e)
    t = float(0.0)
    if a2 > 0.0:
        t = wp.clamp(-wp.dot(u, e) / a2, 0.0, 1.0)
    d = u + t * e
    return wp.dot(d, d) < r2


@wp.func
def edge_correction(u: wp.vec3, v: wp.vec3, n: wp.vec3, z: float, h: float, K: PsiKernel, with_psi: bool,
                    far: wp.vec4) -> wp.vec4:
    """Where the edge u -> v (relative to the foot point) passes inside a support circle, the
    integrals over the sub-triangle (foot, u, v) differ from far * (swept angle): this difference,
    for W and (with_psi) for Psi."""
    e = v - u
    length = wp.length(e)
    if length <= 0.0:
        return wp.vec4(0.0, 0.0, 0.0, 0.0)
    e_hat = e / length
    c = wp.dot(wp.cross(u, e_hat), n)  # signed distance from the foot point to the edge's line
    if wp.abs(c) * length <= 1.0e-7 * wp.length(u) * wp.length(v):
        return wp.vec4(0.0, 0.0, 0.0, 0.0)  # the foot point is on the edge's line: no area
    along = wp.dot(u, e_hat)  # where u lies along the edge's line, from the perpendicular foot
    arc = edge_arcs(u, e, length, along, wp.abs(c), z, h, K, with_psi, far)
    if c < 0.0:
        return -arc  # the edge turns clockwise about n as seen from the foot point
    return arc


@wp.func
def triangle_integrals(x: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3, two_sided: int, skip: int, h: float,
                       K: PsiKernel, with_psi: bool) -> TriangleTerms:
    """Phi_T and N_T of one triangle for a particle at x, for W (support h) and, when `with_psi`,
    for Psi (support K.support).

    The integrals are far * (angle the triangle subtends around the foot point, 2 pi inside, 0
    outside) plus a correction along each edge that enters a support circle. Bits of `skip` drop
    the edge terms of edges shared with a coplanar neighbour, where the two cancel exactly. Where
    no other edge enters the larger circle and the foot point is clear of the edges' lines, the
    angle is 2 pi or 0 without its arctangents (a particle over a large flat face: the droplet's
    density pass 1.5x faster per particle near the plane, BENCHMARKS.md).
    """
    out = TriangleTerms()
    nn = wp.cross(b - a, c - a)
    area2 = wp.length(nn)
    if area2 <= 0.0:
        return out
    n = nn / area2
    z = wp.dot(x - a, n)
    reach = h
    if with_psi:
        reach = wp.max(h, K.support)
    if wp.abs(z) >= reach:
        return out
    centre = (a + b + c) / 3.0
    if wp.length(x - centre) - wp.max(wp.max(wp.length(a - centre), wp.length(b - centre)), wp.length(c - centre)) >= reach:
        return out  # the mesh query's box holds it, the support sphere does not (a fine mesh's many far triangles)
    foot = x - z * n
    ua = a - foot
    ub = b - foot
    uc = c - foot
    circle2 = (reach * reach - z * z) * (1.0 + CIRCLE_MARGIN)  # the larger support circle around the foot point
    # a triangle with no edge as long as the circle's radius is not worth the shortcut's tests (a fine mesh's)
    large = wp.max(wp.max(wp.dot(b - a, b - a), wp.dot(c - b, c - b)), wp.dot(a - c, a - c)) > circle2
    lowest = float(0.0)  # twice the sub-triangles' signed areas: over area2, the foot point's barycentric coordinates
    if skip == 7 or large:
        lowest = wp.min(wp.min(wp.dot(wp.cross(ua, ub), n), wp.dot(wp.cross(ub, uc), n)), wp.dot(wp.cross(uc, ua), n))
    if skip == 7 and lowest < -1.0e-7 * area2:
        return out  # an interior triangle of a flat patch: only whether it holds the foot point matters
    zeta = wp.min(wp.abs(z) / h, 1.0)
    zeta_psi = wp.min(wp.abs(z) * K.inv_support, 1.0)
    whole_turn = False
    if large:
        enters = ((skip & 1) == 0 and segment_within(ua, ub - ua, circle2)) or (
            (skip & 2) == 0 and segment_within(ub, uc - ub, circle2)) or (
            (skip & 4) == 0 and segment_within(uc, ua - uc, circle2))
        if not enters and lowest < -CLEAR_OF_EDGES * area2:
            return out  # outside, with no edge term: nothing
        whole_turn = not enters and lowest > CLEAR_OF_EDGES * area2
    s = wp.vec4(0.0, 0.0, 0.0, 0.0)
    if whole_turn:
        s = (2.0 * wp.pi) * far_integrands(zeta, zeta_psi, K)  # inside, with no edge term: the whole turn
    else:
        sweep = signed_angle(ua, ub, n) + signed_angle(ub, uc, n) + signed_angle(uc, ua, n)
        s = sweep * far_integrands(zeta, zeta_psi, K)
        far = far_ray_part(zeta, zeta_psi, K)
        if (skip & 1) == 0:
            s += edge_correction(ua, ub, n, z, h, K, with_psi, far)
        if (skip & 2) == 0:
            s += edge_correction(ub, uc, n, z, h, K, with_psi, far)
        if (skip & 4) == 0:
            s += edge_correction(uc, ua, n, z, h, K, with_psi, far)
    nf = n
    if z < 0.0:
        if two_sided == 0:
            s = wp.vec4(-s[0], s[1], -s[2], s[3])
        else:
            nf = -n
    out.phi = s[0]
    out.n_w = nf * (s[1] / h)
    if with_psi:
        out.phi_psi = s[2] * (K.inv_support * K.inv_support)
        out.n_psi = nf * (s[3] * (K.inv_support * K.inv_support * K.inv_support))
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
    K: PsiKernel,
) -> BoundaryTerms:
    """Phi and N over every triangle within h of x, and the adhesion-weighted Psi integrals over
    those within Psi's support (only for triangles with adhesion: the others add nothing)."""
    acc = BoundaryTerms()
    r = wp.max(h, K.support)
    ext = wp.vec3(r, r, r)
    query = wp.mesh_query_aabb(mesh, x - ext, x + ext)
    f = int(0)
    while wp.mesh_query_aabb_next(query, f):
        k = adhesion[f]
        t = triangle_integrals(x, points[indices[3 * f + 0]], points[indices[3 * f + 1]], points[indices[3 * f + 2]],
                               two_sided[f], skip_edges[f], h, K, k != 0.0)
        acc.phi += t.phi
        acc.n_w += t.n_w
        acc.adhesion += k * t.phi_psi
        acc.adhesion_n += k * t.n_psi
    return acc
