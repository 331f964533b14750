"""Kernel closed forms (METHOD.md section 2) against numerical quadrature of their definitions."""

import numpy as np
import pytest
import warp as wp

from meniscus.kernels import (dw_of_q, eta_of_q, g_of_q, kernel_dw, kernel_w, lattice_correction, pf_of_q, spline_dw_numpy,
                              spline_w_numpy, wt_of_q)
from tests.helpers import H, quad_w, spline_w

QS = np.linspace(0.0, 1.0, 41)


@wp.kernel
def _eval(q: wp.array(dtype=float), h: float, out: wp.array2d(dtype=float)):
    i = wp.tid()
    out[i, 0] = kernel_w(q[i] * h, h)
    out[i, 1] = kernel_dw(q[i] * h, h)
    out[i, 2] = g_of_q(q[i])
    out[i, 3] = pf_of_q(q[i])
    out[i, 4] = eta_of_q(q[i])
    out[i, 5] = wt_of_q(q[i])
    out[i, 6] = dw_of_q(q[i])


def evaluate(qs: np.ndarray) -> np.ndarray:
    out = wp.zeros((len(qs), 7), dtype=float)
    wp.launch(_eval, len(qs), [wp.array(qs.astype(np.float32), dtype=float), H, out])
    return out.numpy().astype(np.float64)


@pytest.fixture(scope="module")
def table() -> np.ndarray:
    return evaluate(QS)


def test_kernel_is_normalised():
    total = quad_w(lambda r: 4 * np.pi * r * r * spline_w(r), 0.0, H)
    assert total == pytest.approx(1.0, abs=1e-9)


def test_w_matches_reference_and_derivative(table):
    assert np.allclose(table[:, 0], spline_w(QS * H), rtol=1e-5, atol=1e-3)
    eps = 1e-6 * H
    fd = (spline_w(QS * H + eps) - spline_w(QS * H - eps)) / (2 * eps)
    inner = (QS > 0.01) & (QS < 0.99)
    assert np.allclose(table[inner, 1], fd[inner], rtol=2e-4, atol=1e-2 * np.abs(fd).max() * 1e-3)


def test_numpy_spline_and_its_derivative_match_the_device_kernel(table):
    """The host's w(q) and dw/dq (studies, lattice sums) against Warp's kernel_w and kernel_dw."""
    norm = 8.0 / (np.pi * H**3)
    assert np.allclose(norm * spline_w_numpy(QS), table[:, 0], rtol=1e-5, atol=1e-3)
    assert np.allclose(norm / H * spline_dw_numpy(QS), table[:, 1], rtol=1e-4, atol=1e-6 * np.abs(table[:, 1]).max())


def test_g_is_minus_tail_integral_and_four_pi_g0(table):
    ref = np.array([-quad_w(lambda r: spline_w(r) * r * r, q * H, H) for q in QS])
    assert np.allclose(table[:, 2], ref, atol=2e-7)
    assert 4 * np.pi * (-table[0, 2]) == pytest.approx(1.0, abs=1e-6)


def test_pf_is_antiderivative_of_g_over_q2(table):
    # pf(q)/q = F(q), F' = g/q^2: differences of F against quadrature of g/q^2 (q >= 0.05).
    ref_g = lambda q: -quad_w(lambda r: spline_w(r) * r * r, q * H, H)  # noqa: E731
    for a, b in [(0.05, 0.3), (0.2, 0.5), (0.4, 0.7), (0.6, 1.0), (0.05, 1.0)]:
        pa, pb = evaluate(np.array([a, b]))[:, 3]
        num = quad_w(lambda q: ref_g(q) / q**2, a, b)
        assert pb / b - pa / a == pytest.approx(num, abs=2e-5)
    assert table[0, 3] == pytest.approx(0.25 / np.pi, abs=1e-7)


def test_eta_is_antiderivative_of_w_q(table):
    for a, b in [(0.0, 0.3), (0.2, 0.5), (0.4, 0.9), (0.0, 1.0)]:
        ea, eb = evaluate(np.array([a, b]))[:, 4]
        num = quad_w(lambda q: (8 / np.pi) * (spline_w(q * H) * np.pi * H**3 / 8) * q, a, b)
        assert eb - ea == pytest.approx(num, abs=1e-6)


def test_wtilde_matches_definition(table):
    # W~(r) = -int_r^h s^3 W'(s) ds, in units where h = 1 (dimensionless q).
    def dw(q: float) -> float:
        e = 1e-7
        return (spline_w((q + e) * H) - spline_w((q - e) * H)) / (2 * e) * H**3

    ref = np.array([-quad_w(lambda t: t**3 * dw(t), q, 1.0) for q in QS])
    assert np.allclose(table[:, 5], ref, atol=5e-5)


def test_lattice_correction_makes_lattice_sum_exact():
    d0 = 0.005
    h = 2.4 * d0
    alpha = lattice_correction(d0, h)
    k = np.arange(-4, 5)
    g = np.array(np.meshgrid(k, k, k, indexing="ij")).reshape(3, -1).T * d0
    total = alpha * spline_w(np.linalg.norm(g, axis=1), h).sum()
    assert total * d0**3 == pytest.approx(1.0, abs=1e-9)
    assert 0.9 < alpha < 1.1
