"""The surface-energy pair kernel Psi (meniscus.surface_kernel) against its definition.

Psi(d) = int grad W_c(y) . grad W_c(y - d) dy for the cubic spline W_c of support h/2; the
reference is the 1D quadrature of tools/derive_surface_kernel.py (independent of the fitted tables).
"""

import numpy as np
import pytest
import warp as wp
from scipy.integrate import quad

from meniscus.surface_kernel import (PSI_INTERVALS, PsiKernel, dpsi_of_q, eta_psi_of_q, pair_energy_and_force, pf_psi_of_q,
                                     psi_kernel, psi_of_q)
from meniscus.surface_tables import ETA_PSI, PF_PSI, PSI
from tests.helpers import polynomial
from tests.test_boundary import H, integrals, solid_set
from tools.derive_surface_kernel import psi as psi_reference

QS = np.linspace(0.0, 1.0, 33)


@wp.kernel
def _eval(q: wp.array(dtype=float), K: PsiKernel, out: wp.array2d(dtype=float)):
    i = wp.tid()
    out[i, 0] = psi_of_q(q[i], K)
    out[i, 1] = dpsi_of_q(q[i], K)
    out[i, 2] = pf_psi_of_q(q[i], K)
    out[i, 3] = eta_psi_of_q(q[i], K)


def evaluate(qs: np.ndarray) -> np.ndarray:
    out = wp.zeros((len(qs), 4), dtype=float)
    wp.launch(_eval, len(qs), [wp.array(qs.astype(np.float32), dtype=float), psi_kernel(1.0, "cpu"), out])
    return out.numpy().astype(np.float64)


@wp.kernel
def _pair(d: wp.array(dtype=wp.vec3), K: PsiKernel, out: wp.array(dtype=wp.vec4)):
    i = wp.tid()
    out[i] = pair_energy_and_force(d[i], wp.dot(d[i], d[i]), K)


def test_pair_energy_and_force_is_psi_and_its_gradient_and_zero_beyond_the_support():
    """(Psi, grad Psi) of a pair against the reference psi and central differences of the value;
    exactly zero at and beyond the support, and a zero gradient at r = 0."""
    support = 0.03
    rng = np.random.default_rng(5)
    dirs = rng.normal(size=(6, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    q = np.array([0.05, 0.2, 0.45, 0.6, 0.85, 0.97, 1.0, 1.2, 0.0])
    d = np.array([qq * support * dirs[k % 6] for k, qq in enumerate(q)], dtype=np.float32)
    step = 1e-4 * support
    shifted = np.concatenate([d] + [d + sgn * step * np.eye(3)[a] for a in range(3) for sgn in (1, -1)])
    out = wp.zeros(len(shifted), dtype=wp.vec4)
    wp.launch(_pair, len(shifted), [wp.array(shifted, dtype=wp.vec3), psi_kernel(support, "cpu"), out])
    res = out.numpy().astype(np.float64).reshape(7, len(q), 4)
    value, grad = res[0, :, 0], res[0, :, 1:]
    ref = np.array([psi_reference(qq) for qq in q[:6]]) / support ** 5
    assert np.allclose(value[:6], ref, rtol=0, atol=1e-5 * np.abs(ref).max())
    fd = np.stack([(res[1 + 2 * a, :, 0] - res[2 + 2 * a, :, 0]) / (2 * step) for a in range(3)], axis=1)
    scale = np.abs(grad[:6]).max()
    assert np.abs(grad[:6] - fd[:6]).max() < 2e-3 * scale
    assert np.all(res[0, 6:8] == 0.0)  # at and beyond the support
    assert np.all(grad[8] == 0.0) and value[8] > 0.0  # r = 0


def test_psi_matches_its_definition_and_integrates_to_zero():
    tab = evaluate(QS)
    ref = np.array([psi_reference(q) for q in QS])
    assert np.abs(tab[:, 0] - ref).max() < 1e-5 * np.abs(ref).max()
    total = quad(lambda r: 4 * np.pi * r * r * psi_reference(r), 0, 1, points=[0.25, 0.5, 0.75], limit=200)[0]
    assert abs(total) < 1e-9 * ref[0]
    assert ref[0] > 0 and ref.min() < 0  # repulsive core, attractive tail


def test_hermite_pieces_follow_the_fitted_polynomials():
    """psi, pf_psi and eta_psi as evaluated in the kernels against the fitted polynomials they
    resample: within 2e-7 of each one's largest value (float32 rounding included)."""
    qs = np.linspace(0.0, 0.9999, 4001)
    tab = evaluate(qs)
    for column, rows in ((0, PSI), (2, PF_PSI), (3, ETA_PSI)):
        ref = polynomial(rows, qs)
        assert np.abs(tab[:, column] - ref).max() < 2e-7 * np.abs(ref).max()
    beyond = evaluate(np.array([1.0, 1.5]))
    assert np.all(beyond[0, 2:] == beyond[1, 2:])  # the antiderivatives stay at their q = 1 values
    assert np.allclose(beyond[0, 2:], [polynomial(PF_PSI, np.array([1.0]))[0], polynomial(ETA_PSI, np.array([1.0]))[0]],
                       atol=2e-7 * 10)


def test_pair_function_follows_the_fitted_polynomial_on_both_sides_of_its_switch():
    """pair_energy_and_force reads psi's pieces in s = q^2 from q = 1/4 on and the pieces in q
    below: on either side, and across the switch, its value is within 2e-7 of the fitted
    polynomial's largest value and |grad Psi| within 5e-6 of the largest slope (central differences
    of the polynomial in float64; the pieces in q are off by up to 3.3e-6 near q = 0.2, those in s
    by 1.2e-6)."""
    support = 1.0
    q = np.concatenate([np.linspace(1e-3, 0.9999, 3000), 0.25 + np.linspace(-1.05e-4, 1.05e-4, 22)])  # not at 1/4 itself:
    # there the fitted pieces of psi meet with a slope step of 0.4% (the tables take one side at every node)
    d = np.stack([q, np.zeros_like(q), np.zeros_like(q)], axis=1).astype(np.float32)
    out = wp.zeros(len(q), dtype=wp.vec4)
    wp.launch(_pair, len(q), [wp.array(d, dtype=wp.vec3), psi_kernel(support, "cpu"), out])
    res = out.numpy().astype(np.float64)
    q32 = d[:, 0].astype(np.float64)
    ref = polynomial(PSI, q32)
    step = 1e-6
    slope = (polynomial(PSI, q32 + step) - polynomial(PSI, q32 - step)) / (2.0 * step)
    assert np.abs(res[:, 0] - ref).max() < 2e-7 * np.abs(ref).max()
    assert np.abs(res[:, 1] - slope).max() < 5e-6 * np.abs(slope).max()
    assert np.all(res[:, 2:] == 0.0)


def test_psi_pieces_are_continuous_with_their_slopes_and_vanish_at_the_support():
    """The Hermite pieces of psi: value and slope agree across every node (from either side),
    the slope is the derivative of the values (central differences between nodes), and both are
    zero at q = 1 and beyond."""
    n = int(PSI_INTERVALS)
    nodes = np.arange(1, n) / n
    eps = 1e-4 / n
    left, right = evaluate(nodes - eps), evaluate(nodes + eps)
    scale = np.abs(evaluate(np.linspace(0.0, 1.0, 1001))[:, :2]).max(axis=0)
    assert np.abs(right[:, 0] - left[:, 0]).max() < 2e-3 * scale[0] / n
    assert np.abs(right[:, 1] - left[:, 1]).max() < 2e-3 * scale[1]
    mid = (np.arange(n) + 0.37) / n
    h = 1e-3 / n
    fd = (evaluate(mid + h)[:, 0] - evaluate(mid - h)[:, 0]) / (2 * h)
    assert np.allclose(evaluate(mid)[:, 1], fd, atol=2e-3 * scale[1])
    assert np.all(evaluate(np.array([1.0, 1.2]))[:, :2] == 0.0)
    assert np.abs(evaluate(np.array([1.0 - 1e-6]))[0, :2]).max() < 1e-3 * scale[1]


def test_derivative_and_antiderivatives():
    tab = evaluate(QS)
    inner = (QS > 0.02) & (QS < 0.98)
    e = 1e-5
    fd = np.array([(psi_reference(q + e) - psi_reference(q - e)) / (2 * e) for q in QS[inner]])
    assert np.allclose(tab[inner, 1], fd, atol=2e-4 * np.abs(fd).max())
    for a, b in [(0.0, 0.3), (0.2, 0.6), (0.5, 1.0)]:
        ea, eb = evaluate(np.array([a, b]))[:, 3]
        assert eb - ea == pytest.approx(quad(lambda t: psi_reference(t) * t, a, b, limit=200)[0], abs=1e-4)
    g = lambda q: -quad(lambda t: psi_reference(t) * t * t, q, 1.0, limit=200)[0]  # noqa: E731
    for a, b in [(0.1, 0.4), (0.4, 0.9)]:
        pa, pb = evaluate(np.array([a, b]))[:, 2]
        assert pb / b - pa / a == pytest.approx(quad(lambda q: g(q) / q**2, a, b, limit=200)[0], abs=1e-4)


def test_half_space_adhesion_integral():
    """Phi_Psi of a large plane against the exact half-space quadrature; negative near the wall."""
    ss = solid_set([{"shape": "plane", "size": [0.2, 0.2]}])
    zs = np.array([1e-3, 0.1, 0.3, 0.5, 0.8]) * H
    pts = np.column_stack([np.full_like(zs, 0.002), np.full_like(zs, 0.001), zs])
    _, psi_terms = integrals(ss, pts)
    ref = np.array([quad(lambda r: psi_reference(r / H) / H**5 * 2 * np.pi * r * r * (1 - z / r), z, H, limit=200)[0]
                    for z in zs])
    assert np.abs(psi_terms[:, 3] - ref).max() < 2e-3 * np.abs(ref).max()
    assert ref[0] < 0


def test_gradient_of_adhesion_integral_is_minus_n_psi():
    ss = solid_set([{"shape": "box", "size": [0.1, 0.1, 0.1], "container": True}])
    rng = np.random.default_rng(7)
    base = np.array([0.05, 0.05, 0.05]) - rng.uniform(0.05, 0.7, (5, 3)) * H
    _, psi_terms = integrals(ss, base)
    eps = 1e-3 * H
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        fd = (integrals(ss, base + e)[1][:, 3] - integrals(ss, base - e)[1][:, 3]) / (2 * eps)
        assert np.allclose(-psi_terms[:, k], fd, atol=2e-3 * np.abs(psi_terms[:, :3]).max(), rtol=2e-2)


@pytest.mark.parametrize("colour_support", [0.5, 0.75])
def test_sigma_key_gives_the_cohesion_whose_flat_surface_energy_is_sigma(colour_support):
    """The half-space sum of meniscus.surface_units against a brute-force lattice slab energy, with
    Psi of support h_psi = 2 colour_support h."""
    from scipy.spatial import cKDTree

    from meniscus.scene import Scene
    from meniscus.surface_units import psi_numpy, sigma_per_kappa

    d0, h_psi = 0.005, 2.0 * colour_support * 0.012
    per_kappa = sigma_per_kappa(d0, h_psi / d0, 1000.0)
    weight = 0.5 * 1000.0 * d0**4 / 1e-6 * d0**6

    def slab(n: int, layers: int) -> tuple[float, int]:
        g = np.array(np.meshgrid(np.arange(n), np.arange(n), np.arange(layers), indexing="ij")).reshape(3, -1).T * d0
        pairs = cKDTree(g).query_pairs(h_psi, output_type="ndarray")
        r = np.linalg.norm(g[pairs[:, 0]] - g[pairs[:, 1]], axis=1)
        return 2 * weight * (psi_numpy(r / h_psi) / h_psi**5).sum(), len(g)

    rows, rhs = [], []
    for n in (14, 24):
        for layers in (6, 10):
            e, count = slab(n, layers)
            a, c = n * d0, layers * d0
            rows.append([count, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])
            rhs.append(e)
    assert np.linalg.solve(np.array(rows), np.array(rhs))[1] == pytest.approx(per_kappa, rel=1e-3)
    scene = Scene.from_dict({"surface_tension": {"sigma": 0.5, "colour_support": colour_support},
                             "fluid": [{"shape": "sphere", "radius": 0.01}]})
    bulk = scene._bulk_sigma(scene._cohesive_sigma)  # the bulk term's own share (tests/test_bulk.py)
    assert scene.cohesion == pytest.approx((0.5 - bulk) / per_kappa)


def psi_hat_beyond_lattice(colour_support: float) -> float:
    """max over k >= 2 pi / d0 of |Psi-hat(k)|, over Psi-hat's maximum (h = 2.4 d0, d0 = 1):
    Psi-hat(k) = 4 pi int Psi(r) r^2 sin(kr)/(kr) dr, by the trapezoid rule on 20,001 points."""
    from meniscus.surface_units import psi_numpy

    h_psi = 2.0 * colour_support * 2.4
    q = np.linspace(0.0, 1.0, 20001)
    r, psi = q * h_psi, psi_numpy(q) / h_psi**5
    k = np.linspace(0.01, 6.0 * np.pi, 1500)
    hat = np.array([np.trapezoid(4 * np.pi * r**2 * psi * np.sinc(kk * r / np.pi), r) for kk in k])
    return float(np.abs(hat[k >= 2 * np.pi]).max() / hat.max())


def test_default_colour_support_is_the_criterions():
    """docs/method.md: the default is the narrowest support whose Psi keeps under 1e-4 of its Fourier
    maximum at the lattice's wavenumbers, with room to spare; 0.7 h would not meet it."""
    from meniscus.scene import COLOUR_SUPPORT

    assert psi_hat_beyond_lattice(COLOUR_SUPPORT) < 2e-5
    assert psi_hat_beyond_lattice(0.7) > 1e-4
    assert psi_hat_beyond_lattice(0.625) == pytest.approx(4.0e-3, rel=0.05)
