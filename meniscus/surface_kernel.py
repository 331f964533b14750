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
"""

from __future__ import annotations

import warp as wp

from meniscus.surface_tables import DPSI, ETA_PSI, PF_PSI, PSI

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


_psi = _piecewise(PSI)
_dpsi = _piecewise(DPSI)
_pf_psi = _piecewise(PF_PSI)
_eta_psi = _piecewise(ETA_PSI)


@wp.func
def psi_of_q(q: float) -> float:
    if q >= 1.0:
        return 0.0
    return _psi(q)


@wp.func
def dpsi_of_q(q: float) -> float:
    """d psi / dq."""
    if q >= 1.0:
        return 0.0
    return _dpsi(q)


@wp.func
def pf_psi_of_q(q: float) -> float:
    """q int_0^q g_psi / t^2 dt (clamped at q = 1, like pf_of_q for W)."""
    return _pf_psi(q)


@wp.func
def eta_psi_of_q(q: float) -> float:
    """int_0^q psi t dt (clamped at q = 1)."""
    return _eta_psi(q)


@wp.func
def pair_energy(r: float, h: float) -> float:
    """Psi(r) = psi(r/h) / h^5."""
    h2 = h * h
    return psi_of_q(r / h) / (h2 * h2 * h)


@wp.func
def pair_force_along(d: wp.vec3, r: float, h: float) -> wp.vec3:
    """grad_x_i Psi(|x_i - x_j|) for d = x_i - x_j, r = |d|."""
    if r < 1.0e-9 * h or r >= h:
        return wp.vec3(0.0, 0.0, 0.0)
    h3 = h * h * h
    return d * (dpsi_of_q(r / h) / (h3 * h3 * r))
