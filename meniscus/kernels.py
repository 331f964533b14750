"""The smoothing kernel and the radial antiderivatives that the boundary integrals need.

The kernel is the C2 cubic spline with compact support h (q = r/h):
    W(r) = 8/(pi h^3) * w(q),  w = 6q^3 - 6q^2 + 1 (q <= 1/2),  2(1-q)^3 (1/2 < q <= 1).
Its integral over space is 1. The surface integrals of `meniscus.boundary` need, in units of q:
    g(q)   = G(r)  = -int_r^h W(s) s^2 ds             (so G' = W r^2, G(h) = 0, 4 pi g(0) = -1)
    pf(q)  = q * int g(q)/q^2 dq                       (the radial integral behind Phi, times q)
    eta(q) = int (8/pi) w(q) q dq                      (the radial integral behind int W dA)
    wt(q)  = W~(r) = -int_r^h s^3 dW/ds ds             (paper Eq. 6, W~' = r^3 dW/dr, W~(h) = 0;
             the denominator of the paper's CSPM adhesion, kept for comparisons: docs/method.md
             explains why our adhesion needs no normaliser)
Every closed form here is checked against numerical quadrature in tests/test_kernels.py.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

PI = math.pi
SIGMA = 8.0 / PI  # normalisation of w(q) in 3D with support h


# The spline's two pieces, w(q) and dw/dq on [0, 1] (q = r/h; beyond 1 is the caller's test), as
# C++ lambdas: the one source that both the Warp functions below (native snippets, CPU and CUDA)
# and the CPU's vectorised pair loops (meniscus.backend.cpu_pair_loops) compile, as an SPH code
# keeps its scalar and SIMD kernels side by side.
SPLINE_CPP = """
auto spline_w = [](float q) -> float {  // (6q - 6) q^2 + 1 = 6q^3 - 6q^2 + 1, then 2 (1 - q)^3
    const float u = 1.0f - q;
    return q <= 0.5f ? (6.0f * q - 6.0f) * q * q + 1.0f : 2.0f * u * u * u;
};
auto spline_dw = [](float q) -> float {  // (18q - 12) q, then -6 (1 - q)^2
    const float u = 1.0f - q;
    return q <= 0.5f ? (18.0f * q - 12.0f) * q : -6.0f * u * u;
};
"""


@wp.func_native(SPLINE_CPP + "return q >= 1.0f ? 0.0f : spline_w(q);")
def w_of_q(q: float) -> float:
    """Dimensionless cubic spline w(q); zero for q >= 1."""
    ...


@wp.func_native(SPLINE_CPP + "return q >= 1.0f ? 0.0f : spline_dw(q);")
def dw_of_q(q: float) -> float:
    """dw/dq of the cubic spline; zero for q >= 1."""
    ...


@wp.func
def kernel_w(r: float, h: float) -> float:
    """W(r) with support h; integrates to 1 over space. (1/h is the same for every pair of a loop:
    the compiler hoists it, so a pair costs a multiplication, not a division: 6-8% of a pair pass.)"""
    inv_h = 1.0 / h
    return (8.0 / wp.pi) * (inv_h * inv_h * inv_h) * w_of_q(r * inv_h)


@wp.func
def kernel_dw(r: float, h: float) -> float:
    """dW/dr."""
    inv_h = 1.0 / h
    inv_h2 = inv_h * inv_h
    return (8.0 / wp.pi) * (inv_h2 * inv_h2) * dw_of_q(r * inv_h)


@wp.func
def kernel_grad(d: wp.vec3, r: float, h: float) -> wp.vec3:
    """grad W(|d|) with respect to the first point, d = x_i - x_j, r = |d|."""
    if r < 1.0e-12 * h or r >= h:
        return wp.vec3(0.0, 0.0, 0.0)
    return d * (kernel_dw(r, h) / r)


@wp.func
def g_of_q(q: float) -> float:
    """G(r) = -int_r^h W s^2 ds, as a function of q (dimensionless)."""
    if q >= 1.0:
        return 0.0
    q3 = q * q * q
    if q <= 0.5:
        return (8.0 * q3 * q3 - 9.6 * q3 * q * q + (8.0 / 3.0) * q3 - 0.25) / wp.pi
    return (-(8.0 / 3.0) * q3 * q3 + 9.6 * q3 * q * q - 12.0 * q3 * q + (16.0 / 3.0) * q3 - 4.0 / 15.0) / wp.pi


@wp.func
def pf_of_q(q: float) -> float:
    """q * F(q) with F = int g(q)/q^2 dq (continuous); q is clamped to [0, 1]."""
    qc = wp.min(q, 1.0)
    q2 = qc * qc
    if qc <= 0.5:
        return (0.25 + qc * (1.6 * q2 * q2 * qc - 2.4 * q2 * q2 + (4.0 / 3.0) * q2)) / wp.pi
    return (4.0 / 15.0 + qc * (-(8.0 / 15.0) * q2 * q2 * qc + 2.4 * q2 * q2 - 4.0 * q2 * qc + (8.0 / 3.0) * q2 - 0.1)) / wp.pi


@wp.func
def eta_of_q(q: float) -> float:
    """int (8/pi) w(q) q dq, continuous, constant for q >= 1."""
    qc = wp.min(q, 1.0)
    q2 = qc * qc
    if qc <= 0.5:
        return (9.6 * q2 * q2 * qc - 12.0 * q2 * q2 + 4.0 * q2) / wp.pi
    return (-3.2 * q2 * q2 * qc + 12.0 * q2 * q2 - 16.0 * q2 * qc + 8.0 * q2 - 0.1) / wp.pi


@wp.func
def wt_of_q(q: float) -> float:
    """W~ (paper Eq. 6): -int_q^1 t^3 (8/pi) w'(t) dt, zero for q >= 1."""
    if q >= 1.0:
        return 0.0
    q5 = q * q * q * q * q
    if q <= 0.5:
        return (24.0 * q5 * q - 19.2 * q5 + 0.75) / wp.pi
    return (-8.0 * q5 * q + 19.2 * q5 - 12.0 * q5 / q + 0.8) / wp.pi


def spline_w_numpy(q: np.ndarray) -> np.ndarray:
    """w(q) of `w_of_q` in numpy, for the host's lattice sums and quadratures."""
    return np.where(q <= 0.5, 6 * q**3 - 6 * q**2 + 1, np.where(q < 1.0, 2 * (1 - q) ** 3, 0.0))


def spline_dw_numpy(q: np.ndarray) -> np.ndarray:
    """dw/dq of `spline_w_numpy`."""
    return np.where(q <= 0.5, 18 * q**2 - 12 * q, np.where(q < 1.0, -6 * (1 - q) ** 2, 0.0))


def lattice_correction(spacing: float, h: float) -> float:
    """Factor that makes a perfect cubic lattice at `spacing` sum to exactly 1/spacing^3.

    The sum is over lattice offsets (a few hundred points), evaluated once per run on the host.
    """
    total = SIGMA / h**3 * lattice_weights(spacing, h)[1].sum()
    return float(1.0 / (total * spacing**3))


def lattice_weights(spacing: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The offsets (in units of spacing, shape (n, 3)) of a cubic lattice within h of a point,
    and w(q) at each (the dimensionless spline, the point itself included)."""
    n = int(math.ceil(h / spacing))
    k = np.arange(-n, n + 1, dtype=np.float64)
    offsets = np.array(np.meshgrid(k, k, k, indexing="ij")).reshape(3, -1).T
    return offsets, spline_w_numpy(np.linalg.norm(offsets, axis=1) * spacing / h)
