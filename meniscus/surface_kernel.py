"""The pair kernel psi of the squared-colour-gradient energy, and its radial antiderivatives.

For the colour field c(x) = sum_j V W_c(x - x_j), with W_c the cubic spline of support h/2, the
surface energy of paper Eq. 4 integrated exactly is a pair sum,
    int K/2 |grad c|^2 dV = K/2 V^2 sum_i sum_j Psi(|x_i - x_j|),
    Psi(d) = int grad W_c(y) . grad W_c(y - d) dy = psi(d/h) / h^5,
with support h. A wider colour kernel (`surface_tension.colour_support`, 0.625 h by default)
scales it: Psi(d) = psi(d/h_psi)/h_psi^5 with h_psi = 2 colour_support h. Psi is positive at short range and negative further out (its integral is 0), so
a particle that loses neighbours, at a free surface or alone, raises the energy: cohesion. The
same energy with the solid's colour c_s = W_c * (solid) gives adhesion as a boundary integral
of Psi over the solid, evaluated like Phi (meniscus.boundary). Tables: meniscus/surface_tables.py.

The pair loops evaluate psi from `psi_table`: the fitted polynomial resampled as cubic Hermite
pieces on PSI_INTERVALS equal intervals (value and slope matched at every node; within 1e-7 of
the polynomial's largest value, a hundredth of the fit's own error), read from an array. A degree-9
piece selected by a runtime index costs three times as much on the CPU (the compiler copies the
constant coefficient matrix to the stack at every call: BENCHMARKS.md).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.surface_tables import DPSI, ETA_PSI, PF_PSI, PSI

PSI_INTERVALS = wp.constant(128)  # Hermite pieces of psi on [0, 1]

def _piecewise(rows: tuple) -> wp.Function:
    """A Warp function evaluating the piecewise polynomial `rows` (one row of coefficients per
    quarter of [0, 1], trailing zeros dropped) at q, as E(t^2) + t O(t^2): two independent Horner
    chains of half the length, which the CPU overlaps (about twice as fast as one long chain)."""
    width = 1 + max(k for row in rows for k, c in enumerate(row) if c != 0)
    half = (width + 1) // 2
    flat = []
    for row in rows:
        padded = list(row[:width]) + [0.0] * (2 * half - width)
        flat += padded[0::2] + padded[1::2]
    table = wp.constant(wp.types.matrix(shape=(4, 2 * half), dtype=wp.float32)(*flat))

    @wp.func
    def piecewise(q: float) -> float:
        x = wp.clamp(q, 0.0, 1.0) * 4.0
        k = wp.min(int(x), 3)
        t = x - float(k)
        t2 = t * t
        even = float(0.0)
        odd = float(0.0)
        for m in range(half):
            even = even * t2 + table[k, half - 1 - m]
            odd = odd * t2 + table[k, 2 * half - 1 - m]
        return even + t * odd

    return piecewise


_pf_psi = _piecewise(PF_PSI)
_eta_psi = _piecewise(ETA_PSI)


def _polynomial(rows: tuple, q: np.ndarray) -> np.ndarray:
    """The piecewise polynomial `rows` (as in _piecewise) at q in [0, 1], in float64."""
    k = np.minimum((4.0 * q).astype(int), 3)
    t = 4.0 * q - k
    coeffs = np.asarray(rows, dtype=np.float64)[k]
    return sum(coeffs[:, m] * t**m for m in range(coeffs.shape[1]))


def psi_table(device: str) -> wp.array:
    """Per interval of q, the coefficients (c0, c1, c2, c3) of psi = c0 + c1 t + c2 t^2 + c3 t^3
    in t = q PSI_INTERVALS - interval: the cubic with psi's value and slope at both ends (zero at
    q = 1, where Psi's support ends), so psi and dpsi_of_q are C1 and exactly consistent."""
    n = int(PSI_INTERVALS)
    q = np.linspace(0.0, 1.0, n + 1)
    p, m = _polynomial(PSI, q), _polynomial(DPSI, q) / n
    p[-1] = m[-1] = 0.0
    c2 = 3.0 * (p[1:] - p[:-1]) - 2.0 * m[:-1] - m[1:]
    c3 = 2.0 * (p[:-1] - p[1:]) + m[:-1] + m[1:]
    return wp.array(np.stack([p[:-1], m[:-1], c2, c3], axis=1).astype(np.float32), dtype=wp.vec4, device=device)


@wp.func
def psi_of_q(q: float, table: wp.array(dtype=wp.vec4)) -> float:
    if q >= 1.0:
        return 0.0
    x = q * float(PSI_INTERVALS)
    k = wp.max(int(x), 0)  # a non-finite q (a particle gone bad, caught by the health check) stays in the table
    t = x - float(k)
    c = table[k]
    return ((c[3] * t + c[2]) * t + c[1]) * t + c[0]


@wp.func
def dpsi_of_q(q: float, table: wp.array(dtype=wp.vec4)) -> float:
    """d psi / dq of the same cubics."""
    if q >= 1.0:
        return 0.0
    x = q * float(PSI_INTERVALS)
    k = wp.max(int(x), 0)  # a non-finite q (a particle gone bad, caught by the health check) stays in the table
    t = x - float(k)
    c = table[k]
    return ((3.0 * c[3] * t + 2.0 * c[2]) * t + c[1]) * float(PSI_INTERVALS)


@wp.func
def pf_psi_of_q(q: float) -> float:
    """q int_0^q g_psi / t^2 dt (clamped at q = 1, like pf_of_q for W)."""
    return _pf_psi(q)


@wp.func
def eta_psi_of_q(q: float) -> float:
    """int_0^q psi t dt (clamped at q = 1)."""
    return _eta_psi(q)


@wp.func
def pair_energy(r: float, inv_h: float, table: wp.array(dtype=wp.vec4)) -> float:
    """Psi(r) = psi(r/h) / h^5 (inv_h = 1/h: no division per pair)."""
    inv_h2 = inv_h * inv_h
    return psi_of_q(r * inv_h, table) * (inv_h2 * inv_h2 * inv_h)


@wp.func
def pair_force_along(d: wp.vec3, r: float, inv_h: float, table: wp.array(dtype=wp.vec4)) -> wp.vec3:
    """grad_x_i Psi(|x_i - x_j|) for d = x_i - x_j, r = |d|."""
    q = r * inv_h
    if q < 1.0e-9 or q >= 1.0:
        return wp.vec3(0.0, 0.0, 0.0)
    inv_h3 = inv_h * inv_h * inv_h
    return d * (dpsi_of_q(q, table) * (inv_h3 * inv_h3) / r)
