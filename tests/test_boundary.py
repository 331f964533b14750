"""Phi_i, the solid's share of the kernel (METHOD.md section 3), against brute-force references.

References are independent of the surface-integral method: an exact radial quadrature for a
half-space (planes), and for other solids a ray-cast volume integral of W over the solid (every
ray from the particle is followed through the mesh, its inside intervals integrated with a
trapezoid table of W s^2). Tolerance 1e-3 absolute, at distances from 0 to h.
"""

import numpy as np
import pytest
import warp as wp

from meniscus.boundary import BOTH, arc_correction, boundary_integrals, far_ray_part, triangle_integrals
from meniscus.scene import Scene
from meniscus.solids import SolidSet, build_solid
from meniscus.surface_kernel import PsiKernel, psi_kernel
from meniscus.surface_tables import PSI
from tests.helpers import H, polynomial, quad_w, radial_mass_table, spline_w

DISTANCES = np.array([1e-3, 0.1, 0.25, 0.5, 0.75, 0.95]) * H
HALF, GAP = 0.004, 0.3 * H  # the closed pair of boxes of the winding test: half the slab's thickness, the cube's gap
MAX_HITS = 8


@wp.kernel
def _integrals(x: wp.array(dtype=wp.vec3), mesh: wp.uint64, pts: wp.array(dtype=wp.vec3), idx: wp.array(dtype=wp.int32),
               two: wp.array(dtype=wp.int32), skip: wp.array(dtype=wp.int32), adh: wp.array(dtype=float), h: float,
               K: PsiKernel, out: wp.array(dtype=wp.vec4), psi_out: wp.array(dtype=wp.vec4)):
    i = wp.tid()
    b = boundary_integrals(x[i], mesh, pts, idx, two, skip, adh, h, K)
    out[i] = wp.vec4(b.n_w[0], b.n_w[1], b.n_w[2], b.phi)
    psi_out[i] = wp.vec4(b.adhesion_n[0], b.adhesion_n[1], b.adhesion_n[2], b.adhesion)


@wp.kernel
def _ray_hits(x: wp.vec3, dirs: wp.array(dtype=wp.vec3), mesh: wp.uint64, h: float, out: wp.array2d(dtype=float)):
    k = wp.tid()
    d = dirs[k]
    t = float(0.0)
    for m in range(MAX_HITS):
        out[k, m] = -1.0
    for m in range(MAX_HITS):
        hit = wp.mesh_query_ray(mesh, x + d * t, d, h - t)
        if not hit.result:
            break
        t = t + hit.t
        out[k, m] = t
        t = t + 1.0e-7


def solid_set(solids: list[dict], simplify: bool = False) -> SolidSet:
    """The solids as given (nothing merged or simplified), unless simplify."""
    scene = Scene.from_dict({"fluid": [{"shape": "sphere", "radius": 0.01}], "solid": solids})
    return SolidSet([build_solid(scene, i) for i in range(len(solids))], "cpu", simplify)


def integrals(ss: SolidSet, points: np.ndarray, h_psi: float = H) -> tuple[np.ndarray, np.ndarray]:
    """(N, Phi) for W and (N_Psi, Phi_Psi) for Psi (support h_psi), each (P, 4), adhesion weight 1
    on every triangle."""
    out = wp.zeros(len(points), dtype=wp.vec4)
    jac = wp.zeros(len(points), dtype=wp.vec4)
    xs = wp.array(points.astype(np.float32), dtype=wp.vec3)
    ones = wp.array(np.ones(ss.triangle_count, np.float32), dtype=float)
    wp.launch(_integrals, len(points), [xs, ss.mesh.id, ss.points, ss.indices, ss.two_sided, ss.skip_edges, ones, H,
                                        psi_kernel(h_psi, "cpu"), out, jac])
    return out.numpy().astype(np.float64), jac.numpy().astype(np.float64)


def phi_and_n(ss: SolidSet, points: np.ndarray) -> np.ndarray:
    return integrals(ss, points)[0]


def directions(n_mu: int = 240, n_phi: int = 480) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre in mu on [-1, 0] and [0, 1] separately, uniform in phi; weights sum to 4 pi."""
    gx, gw = np.polynomial.legendre.leggauss(n_mu // 2)
    mu = np.concatenate([(gx - 1) / 2, (gx + 1) / 2])
    wmu = np.concatenate([gw / 2, gw / 2])
    phi = (np.arange(n_phi) + 0.5) * 2 * np.pi / n_phi
    m, p = np.meshgrid(mu, phi, indexing="ij")
    s = np.sqrt(1 - m**2)
    dirs = np.column_stack([(s * np.cos(p)).ravel(), (s * np.sin(p)).ravel(), m.ravel()])
    weights = np.repeat(wmu, n_phi) * (2 * np.pi / n_phi)
    return dirs, weights


def ray_reference(ss: SolidSet, x: np.ndarray, start_solid: bool = False, table=None) -> float:
    """Volume integral of W (or of the kernel whose radial mass `table` is) over the solid by ray
    casting; each crossing toggles solid/fluid."""
    dirs, weights = directions()
    hits = wp.zeros((len(dirs), MAX_HITS), dtype=float)
    wp.launch(_ray_hits, len(dirs), [wp.vec3(*x), wp.array(dirs.astype(np.float32), dtype=wp.vec3), ss.mesh.id, H, hits])
    t = hits.numpy().astype(np.float64)
    r_tab, m_tab = radial_mass_table() if table is None else table
    mass = lambda r: np.interp(r, r_tab, m_tab)  # noqa: E731
    total = np.zeros(len(dirs))
    solid = np.full(len(dirs), start_solid)
    last = np.zeros(len(dirs))
    for m in range(MAX_HITS):
        valid = t[:, m] >= 0
        total += np.where(valid & solid, mass(t[:, m]) - mass(last), 0.0)
        last = np.where(valid, t[:, m], last)
        solid = np.where(valid, ~solid, solid)
    total += np.where(solid, mass(H) - mass(last), 0.0)
    return float((total * weights).sum())


def half_space_phi(z: float) -> float:
    """Exact Phi of a half-space at distance z: int_z^h W(r) 2 pi r^2 (1 - z/r) dr."""
    return quad_w(lambda r: spline_w(r) * 2 * np.pi * r * r * (1 - z / r), z, H) if z < H else 0.0


@wp.kernel
def _triangle_terms(x: wp.array(dtype=wp.vec3), tri: wp.array2d(dtype=wp.vec3), K: PsiKernel, h: float,
                    out: wp.array2d(dtype=float)):
    i = wp.tid()
    t = triangle_integrals(x[i], tri[i, 0], tri[i, 1], tri[i, 2], 0, 0, h, K, True)
    out[i, 0] = t.phi
    out[i, 1] = t.n_w[2]
    out[i, 2] = t.n_psi[2]


def random_triangles(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Triangles in z = 0 (normal +z) of 0.05 h to 2 h and particles 0.125 h to 0.9 h above the
    plane (the collision gap keeps them at least 0.3 d0 = 0.125 h from a wall); every second foot
    point 0.005-0.05 h from the line of an edge, where the edge's rays sweep its whole range of
    distances within a narrow angle."""
    xs, tris = [], []
    for k in range(n):
        size = H * 10 ** rng.uniform(-1.3, 0.3)
        t, s = rng.uniform(0, 2 * np.pi), rng.uniform(0.4, 2.5)
        a = rng.uniform(-0.8, 0.8, 2) * H
        b = a + size * np.array([np.cos(t), np.sin(t)])
        c = a + size * rng.uniform(0.3, 1.0) * np.array([np.cos(t + s), np.sin(t + s)])
        if (b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0] < 0:
            b, c = c, b
        if k % 2 == 0:
            e = (b - a) / np.linalg.norm(b - a)
            off = H * rng.uniform(0.005, 0.05) * rng.choice([-1.0, 1.0])
            foot = a + e * rng.uniform(-0.5, 1.5) * np.linalg.norm(b - a) + off * np.array([-e[1], e[0]])
        else:
            foot = rng.uniform(-1.2, 1.2, 2) * H
        xs.append([*foot, H * rng.uniform(0.125, 0.9)])
        tris.append([[*a, 0.0], [*b, 0.0], [*c, 0.0]])
    return np.array(xs), np.array(tris)


def area_quadrature(x: np.ndarray, tri: np.ndarray, h_psi: float, levels: int = 4, n: int = 8) -> np.ndarray:
    """(Phi_T, int_T W dA, int_T Psi dA) by a direct quadrature over the triangle: 4^levels
    sub-triangles, each an n x n Gauss rule on the square collapsed onto it."""
    g, w = np.polynomial.legendre.leggauss(n)
    u, wu = (g + 1) / 2, w / 2
    U, V = np.meshgrid(u, u, indexing="ij")
    weights = np.outer(wu, wu) * U  # the collapsed square's Jacobian, per unit of twice the area
    r_tab, m_tab = radial_mass_table(H, 200001)
    out = np.zeros((len(x), 3))
    for i in range(len(x)):
        t = tri[i][None]
        for _ in range(levels):
            a, b, c = t[:, 0], t[:, 1], t[:, 2]
            ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
            t = np.concatenate([np.stack(p, axis=1) for p in ([a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca])])
        a, b, c = (t[:, k, None, None] for k in range(3))
        y = a + U[..., None] * (b - a) + (U * V)[..., None] * (c - b)
        dA = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)[:, None, None] * weights
        r = np.linalg.norm(y - x[i], axis=-1)
        g_r = np.interp(np.minimum(r, H), r_tab, m_tab) - m_tab[-1]  # G(r) = -int_r^h W s^2 ds
        q = np.minimum(r / h_psi, 1.0)
        psi = np.where(r < h_psi, polynomial(PSI, q.ravel()).reshape(q.shape), 0.0) / h_psi**5
        out[i] = [(g_r * (y[..., 2] - x[i, 2]) / r**3 * dA).sum(), (spline_w(r) * dA).sum(), (psi * dA).sum()]
    return out


@wp.kernel
def _arc_piece(c: wp.array(dtype=float), w0: wp.array(dtype=float), w1: wp.array(dtype=float), z: wp.array(dtype=float),
               h: float, K: PsiKernel, pieces: int, out: wp.array(dtype=wp.vec4)):
    """One piece of arc by the rule its width picks (pieces = 1), or as `pieces` narrow pieces."""
    i = wp.tid()
    far = far_ray_part(wp.min(z[i] / h, 1.0), wp.min(z[i] * K.inv_support, 1.0), K)
    step = (w1[i] - w0[i]) / float(pieces)
    acc = wp.vec4(0.0, 0.0, 0.0, 0.0)
    for k in range(pieces):
        acc += arc_correction(c[i], w0[i] + float(k) * step, w0[i] + float(k + 1) * step, z[i], h, K, BOTH, far)
    out[i] = acc


def test_each_gauss_rule_holds_over_the_widths_it_is_picked_for():
    """Pieces of arc inside the support circles (heights to 0.95 h, edges from 1e-3 h to h from the
    foot point, widths to ARC_PIECE in w): the rule a piece's width picks against 128 pieces of
    the narrowest rule, within 1.5e-5 of the largest piece's value, for W's and Psi's Phi and
    normal integrals (measured: 2e-6, 7.3e-6, 7.3e-6 and 1.1e-5 for the 2-, 4-, 6- and 8-point
    widths; a 6-point rule up to 2.0 would be 5.3e-5 off)."""
    rng = np.random.default_rng(11)
    n = 30000
    z = rng.uniform(0.0, 0.95, n) * H
    c = np.exp(rng.uniform(np.log(1e-3), 0.0, n)) * H
    w_max = np.arcsinh(np.sqrt(np.maximum(H * H - z * z - c * c, 0.0)) / c)  # where the edge leaves W's circle
    w0 = rng.uniform(0.0, 1.0, n) * w_max
    w1 = np.minimum(w0 + rng.uniform(0.02, 2.5, n), w_max)
    keep = w1 - w0 > 0.01
    f = lambda a: wp.array(a[keep].astype(np.float32), dtype=float)  # noqa: E731
    K = psi_kernel(H, "cpu")  # one support for both: every piece lies inside both circles
    got, ref = wp.zeros(int(keep.sum()), dtype=wp.vec4), wp.zeros(int(keep.sum()), dtype=wp.vec4)
    wp.launch(_arc_piece, len(got), [f(c), f(w0), f(w1), f(z), H, K, 1, got])
    wp.launch(_arc_piece, len(ref), [f(c), f(w0), f(w1), f(z), H, K, 128, ref])
    got, ref = got.numpy().astype(np.float64), ref.numpy().astype(np.float64)
    width = (w1 - w0)[keep]
    for lo, hi in ((0.0, 0.2), (0.2, 0.8), (0.8, 1.4), (1.4, 2.5)):
        band = (width >= lo) & (width < hi)
        assert band.sum() > 500
        assert (np.abs(got - ref)[band].max(axis=0) / np.abs(ref).max(axis=0)).max() < 1.5e-5, (lo, hi)


@pytest.mark.parametrize("psi_reach", [1.25, 0.8], ids=["Psi beyond W", "Psi within W"])
def test_single_triangles_match_a_direct_area_quadrature(psi_reach):
    """Each triangle's Phi_T, int_T W dA and int_T Psi dA against a quadrature over its area, for
    small and large triangles and edges passing close to the foot point (where a Gauss rule in the
    ray's angle was off by 0.5-0.9% of the largest value, and by up to 18% of one triangle's Psi
    integral), with Psi's support beyond h (the default colour support) and within it (the arcs
    inside the smaller circle are shared by both kernels, the rest the larger one's alone)."""
    x, tri = random_triangles(60, np.random.default_rng(7))
    h_psi = psi_reach * H
    out = wp.zeros((len(x), 3), dtype=float)
    wp.launch(_triangle_terms, len(x), [wp.array(x.astype(np.float32), dtype=wp.vec3),
                                        wp.array(tri.astype(np.float32), dtype=wp.vec3), psi_kernel(h_psi, "cpu"), H, out])
    got, ref = out.numpy().astype(np.float64), area_quadrature(x, tri, h_psi)
    scale = np.abs(ref).max(axis=0)
    err = np.abs(got - ref).max(axis=0) / scale
    assert err.max() < 2e-5, err


def test_triangles_whose_edges_stay_out_of_reach_sweep_the_whole_turn_or_nothing():
    """A foot point inside a triangle whose edges all stay outside the support circles takes the
    whole turn without the angles (triangle_integrals' shortcut): the integrals of the plane, by a
    radial quadrature; one outside such a triangle (also on the line of an edge, far along it),
    exactly nothing."""
    rng = np.random.default_rng(3)
    h_psi = 1.25 * H
    xs, tris, inside = [], [], []
    for k in range(24):
        height = H * rng.uniform(0.125, 0.9)
        turn = rng.uniform(0.0, 2.0 * np.pi)
        corners = 6.0 * H * np.array([[np.cos(turn + a), np.sin(turn + a)] for a in (0.0, 2.2, 4.3)])
        shift = np.zeros(2)
        if k % 3 == 1:
            shift = -corners[0] * 1.6  # the triangle moved off: the foot point outside, every edge beyond reach
        elif k % 3 == 2:
            e = corners[1] - corners[0]
            shift = -(corners[0] + 3.0 * e) + 1e-6 * H * np.array([-e[1], e[0]]) / np.linalg.norm(e)  # on an edge's line, far along it
        xs.append([0.0, 0.0, height])
        tris.append([[*(c + shift), 0.0] for c in corners])
        inside.append(k % 3 == 0)
    x, tri, inside = np.array(xs), np.array(tris), np.array(inside)
    out = wp.zeros((len(x), 3), dtype=float)
    wp.launch(_triangle_terms, len(x), [wp.array(x.astype(np.float32), dtype=wp.vec3),
                                        wp.array(tri.astype(np.float32), dtype=wp.vec3), psi_kernel(h_psi, "cpu"), H, out])
    got = out.numpy().astype(np.float64)

    def plane(z: float) -> list[float]:
        w = quad_w(lambda r: spline_w(r) * 2.0 * np.pi * r, z, H)  # int W dA over the plane, r dr = rho drho
        psi = quad_w(lambda r: polynomial(PSI, np.array([r / h_psi]))[0] / h_psi**5 * 2.0 * np.pi * r, z, h_psi)
        return [half_space_phi(z), w, psi]

    ref = np.array([plane(z) if i else [0.0, 0.0, 0.0] for z, i in zip(x[:, 2], inside)])
    scale = np.abs(ref).max(axis=0)
    assert (np.abs(got - ref).max(axis=0) / scale).max() < 2e-5
    assert np.all(got[~inside] == 0.0)


@pytest.mark.parametrize("segments", [1, 100], ids=["2 triangles", "20000 triangles"])
def test_plane_matches_half_space(segments):
    ss = solid_set([{"shape": "plane", "size": [0.2, 0.2], "segments": segments}])
    assert ss.triangle_count == 2 * segments**2
    # generic points, points over the 2-triangle diagonal and over a vertex of the fine grid
    pts = np.concatenate([np.column_stack([np.full_like(DISTANCES, cx), np.full_like(DISTANCES, cy), DISTANCES])
                          for cx, cy in ((0.0031, -0.0017), (0.001, 0.001), (0.0, 0.0))])
    res = phi_and_n(ss, pts)
    ref = np.array([half_space_phi(z) for z in DISTANCES] * 3)
    assert np.abs(res[:, 3] - ref).max() < 1e-3
    at_plane = phi_and_n(ss, np.array([[0.0031, -0.0017, 0.0]]))[0, 3]
    assert at_plane == pytest.approx(0.5, abs=1e-4)


@pytest.mark.parametrize("solid", [
    {"shape": "plane", "size": [0.2, 0.2], "segments": 60},
    {"shape": "box", "size": [0.1, 0.1, 0.1], "container": True, "segments": 12},
], ids=["plane", "box"])
def test_merged_flat_regions_integrate_the_same(solid):
    """Flat regions re-triangulated (meniscus.flat_patches) give the same Phi, N and adhesion.

    Not to the last bit: where an edge crosses the support, its arc is integrated by a Gauss rule
    per edge piece, and the fine mesh cuts the box's edges into 12 pieces. The largest differences
    (near the box's vertical edges) are 5e-8 in Phi, 2.1e-6 of the largest N and 2.6e-6 of the
    largest adhesion gradient (with the rule in the ray's angle of before 2026-12-18: 5e-5, 7e-4
    and 2e-3)."""
    given, merged = solid_set([solid]), solid_set([solid], simplify=True)
    assert merged.device_triangles == {"plane": 2, "box": 12}[solid["shape"]] < given.device_triangles
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-0.049, 0.049, 300), rng.uniform(-0.049, 0.049, 300), rng.uniform(0.0, 0.012, 300)])
    (n_given, psi_given), (n_merged, psi_merged) = integrals(given, pts), integrals(merged, pts)
    assert np.abs(n_given[:, 3] - n_merged[:, 3]).max() < 1e-6  # Phi
    for a, b in ((n_given[:, :3], n_merged[:, :3]), (psi_given, psi_merged)):
        assert np.abs(a - b).max() < 1e-4 * np.abs(a).max()


def corner_reference(gaps: np.ndarray, panels: int = 48) -> float:
    """Phi inside the corner of a box (solid outside), gaps = distances to the three walls.

    1 - int of W over {X < a, Y < b, Z < c} (the fluid side, relative to the particle), by a
    tensor composite Gauss rule whose panels end exactly on the walls.
    """
    gx, gw = np.polynomial.legendre.leggauss(4)
    axes = []
    for a in gaps:
        edges = np.linspace(-H, min(a, H), panels + 1)
        mid, half = (edges[1:] + edges[:-1]) / 2, (edges[1:] - edges[:-1]) / 2
        axes.append(((mid[:, None] + half[:, None] * gx).ravel(), (half[:, None] * gw).ravel()))
    (x, wx), (y, wy), (z, wz) = axes
    r = np.sqrt(x[:, None, None] ** 2 + y[None, :, None] ** 2 + z[None, None, :] ** 2)
    inside = (spline_w(r) * wx[:, None, None] * wy[None, :, None] * wz[None, None, :]).sum()
    return 1.0 - inside


def test_box_inside_corner_up_to_seven_eighths():
    ss = solid_set([{"shape": "box", "size": [0.1, 0.1, 0.1], "container": True}])
    corner = np.array([0.05, 0.05, 0.05])
    gaps = [np.full(3, d / np.sqrt(3)) for d in DISTANCES] + [np.array([0.2, 0.5, 0.7]) * H]
    res = phi_and_n(ss, np.array([corner - g for g in gaps]))
    ref = np.array([corner_reference(g) for g in gaps])
    assert np.abs(res[:, 3] - ref).max() < 1e-3
    assert res[0, 3] == pytest.approx(7 / 8, abs=1e-3)


def test_thin_open_shell_from_both_sides():
    # A 2-triangle sheet smaller than the support: its edges cut the kernel ball.
    ss = solid_set([{"shape": "plane", "size": [H, H]}])
    pts = [np.array([0.3 * H, 0.2 * H, s * d]) for d in DISTANCES for s in (1.0, -1.0)]
    res = phi_and_n(ss, np.array(pts))
    ref = np.array([ray_reference(ss, p) for p in pts])
    assert np.abs(res[:, 3] - ref).max() < 1e-3
    assert np.allclose(res[0::2, 3], res[1::2, 3], atol=1e-6)  # the same from either side


def test_sphere_outside():
    ss = solid_set([{"shape": "sphere", "radius": 0.02, "segments": 2}])
    direction = np.array([0.3, -0.5, 0.81])
    direction /= np.linalg.norm(direction)
    radius = np.linalg.norm(ss.points.numpy(), axis=1).min()  # inscribed: outside the faceted mesh
    pts = [direction * (radius + 0.002 * H + d) for d in DISTANCES]
    res = phi_and_n(ss, np.array(pts))
    ref = np.array([ray_reference(ss, p) for p in pts])
    assert np.abs(res[:, 3] - ref).max() < 1e-3


@pytest.mark.parametrize("solid", [
    {"shape": "box", "size": [0.1, 0.1, 0.1], "container": True},
    {"shape": "plane", "size": [0.2, 0.2]},
    {"shape": "sphere", "radius": 0.02, "segments": 1},
], ids=["box corner", "plane", "sphere"])
def test_gradient_of_phi_is_minus_n(solid):
    """N = int W n dA is minus the gradient of Phi (divergence theorem): check by central differences.

    This holds for closed meshes and, away from its free edges, for an open shell; within h of a
    shell's free edge the edge line term is missing (see docs/method.md).
    """
    ss = solid_set([solid])
    rng = np.random.default_rng(3)
    if solid["shape"] == "box":
        base = np.array([0.05, 0.05, 0.05]) - rng.uniform(0.1, 0.6, (4, 3)) * H
    elif solid["shape"] == "plane":
        base = rng.uniform(-0.6, 0.6, (4, 3)) * H + np.array([0.0, 0.0, 0.0])
        base[:, 2] = rng.uniform(0.1, 0.7, 4) * H
    else:
        base = rng.normal(size=(4, 3))
        base = base / np.linalg.norm(base, axis=1, keepdims=True) * (0.0205 + rng.uniform(0.05, 0.6, (4, 1)) * H)
    eps = 1e-3 * H
    n = phi_and_n(ss, base)[:, :3]
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        fd = (phi_and_n(ss, base + e)[:, 3] - phi_and_n(ss, base - e)[:, 3]) / (2 * eps)
        assert np.allclose(-n[:, k], fd, atol=0.02 / H, rtol=2e-2)


def test_psi_integrals_with_a_wider_support_follow_the_scaling_law():
    """With Psi's support widened to h_psi (surface_tension.colour_support), the adhesion integrals
    of a curved mesh equal those of the mesh shrunk by h/h_psi, at support h, scaled back:
    Phi_Psi(x; M, h_psi) = (h/h_psi)^2 Phi_Psi(x h/h_psi; M h/h_psi, h), N_Psi with (h/h_psi)^3.
    Psi's circles differ from W's here, so its arcs are cut where W's are not."""
    wide = 1.25 * H
    scale = H / wide
    big = solid_set([{"shape": "sphere", "radius": 0.02, "segments": 2}])
    small = solid_set([{"shape": "sphere", "radius": 0.02 * scale, "segments": 2}])
    rng = np.random.default_rng(5)
    dirs = rng.normal(size=(40, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pts = dirs * (0.02 + rng.uniform(0.0, wide, 40))[:, None]
    _, psi_wide = integrals(big, pts, wide)
    _, psi_small = integrals(small, pts * scale, H)
    assert np.abs(psi_wide[:, 3]).max() > 0.0
    np.testing.assert_allclose(psi_wide[:, 3], scale**2 * psi_small[:, 3], rtol=1e-4, atol=1e-4 * np.abs(psi_wide[:, 3]).max())
    np.testing.assert_allclose(psi_wide[:, :3], scale**3 * psi_small[:, :3], rtol=1e-4,
                               atol=1e-4 * np.abs(psi_wide[:, :3]).max())


def closed_pair(winding: str) -> SolidSet:
    """One closed mesh of two boxes, handed to the integrals exactly as wound (no loader in
    between, so nothing is re-oriented): a slab 0.1 x 0.1 x 0.008 m, thinner than h, and a
    0.02 m cube 0.3 h above it. "outward": normals out of the boxes (the boxes are the solid);
    "inward": the same triangles reversed (the solid is everything outside them, as for a
    container, here one with two cavities)."""
    import trimesh

    from meniscus.solids import SolidMesh

    slab = trimesh.creation.box(extents=(0.1, 0.1, 2 * HALF))
    cube = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    cube.apply_translation([0.02, 0.02, HALF + GAP + 0.01])
    both = trimesh.util.concatenate([slab, cube])
    assert both.is_watertight and both.volume > 0.0  # trimesh winds its boxes outward
    faces = np.asarray(both.faces) if winding == "outward" else np.asarray(both.faces)[:, ::-1]
    return SolidSet([SolidMesh("pair", np.asarray(both.vertices), faces, closed=True)], "cpu", simplify=False)


def psi_mass_table(n: int = 20001) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative int_0^r Psi(s) s^2 ds for Psi of support H (trapezoid rule), as radial_mass_table for W."""
    r = np.linspace(0.0, H, n)
    f = polynomial(PSI, r / H) / H**5 * r**2
    return r, np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(r))])


# Particles on the fluid side for each winding, all within h of a face they see from behind:
# outside, over the middle of the slab (its far face within reach: the slab is thinner than h),
# near an edge or a corner (a side face's plane passes beside the particle), in the gap under
# the cube; inside the slab, near its middle, an edge, a corner, and under the cube (whose bottom
# face, wound inward, faces away from the particle).
OUTSIDE_SLAB = np.array([[0.003, -0.002, HALF + 0.1 * H], [0.003, -0.002, HALF + 0.3 * H], [0.003, -0.002, -HALF - 0.6 * H],
                         [0.05 - 0.3 * H, 0.01, HALF + 0.2 * H], [0.05 + 0.25 * H, 0.01, 0.5 * HALF],
                         [0.05 + 0.2 * H, 0.05 + 0.3 * H, HALF + 0.1 * H], [0.02, 0.02, HALF + 0.15 * H],
                         [0.012, 0.027, HALF + 0.2 * H]])
INSIDE_SLAB = np.array([[0.003, -0.002, 0.0], [0.003, -0.002, 0.6 * HALF], [0.003, -0.002, -0.9 * HALF],
                        [0.05 - 0.2 * H, 0.01, 0.3 * HALF], [0.05 - 0.1 * H, 0.05 - 0.25 * H, -0.5 * HALF],
                        [0.02, 0.02, 0.6 * HALF], [0.015, 0.026, 0.8 * HALF]])


@pytest.mark.parametrize("winding", ["outward", "inward"])
def test_closed_mesh_integrals_follow_the_winding_they_are_given(winding):
    """The integrals themselves, on a closed mesh given with either winding (the loader, which
    re-orients closed meshes, left out): the solid is the side the normals point away from.
    Outward, particles outside the box read the share of the kernel inside it; inward, particles
    inside the box read the share outside it. Phi and the adhesion integral Phi_Psi against the
    ray-cast volume integrals of W and Psi over that solid (independent of the triangles'
    orientation: each crossing toggles solid and fluid), and N, N_Psi against central differences
    of Phi, Phi_Psi. A sign slip for triangles facing away from the particle (the slab's far face,
    a side face seen from above, the cube's bottom seen from inside the slab) reads the solid on
    the wrong side and fails here."""
    ss = closed_pair(winding)
    pts = OUTSIDE_SLAB if winding == "outward" else INSIDE_SLAB
    (w, psi) = integrals(ss, pts)
    phi_ref = np.array([ray_reference(ss, p) for p in pts])
    psi_ref = np.array([ray_reference(ss, p, table=psi_mass_table()) for p in pts])
    assert phi_ref.min() > 0.01 and np.abs(psi_ref).min() > 0.01 * np.abs(psi_ref).max()  # every particle in reach
    assert np.abs(w[:, 3] - phi_ref).max() < 1e-3, (w[:, 3], phi_ref)
    assert np.abs(psi[:, 3] - psi_ref).max() < 2e-3 * np.abs(psi_ref).max(), (psi[:, 3], psi_ref)
    eps = 1e-3 * H
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        (wp_, pp), (wm, pm) = integrals(ss, pts + e), integrals(ss, pts - e)
        assert np.allclose(-w[:, k], (wp_[:, 3] - wm[:, 3]) / (2 * eps), atol=0.02 / H, rtol=2e-2), k
        scale = np.abs(psi[:, :3]).max()
        assert np.allclose(-psi[:, k], (pp[:, 3] - pm[:, 3]) / (2 * eps), atol=0.02 * scale, rtol=2e-2), k
