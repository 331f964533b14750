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

Kernels evaluate psi, its slope and its antiderivatives from `PsiKernel`: the fitted polynomials
resampled as cubic Hermite pieces on PSI_INTERVALS equal intervals (value and slope matched at
every node; within 2e-7 of each one's largest value, float32 rounding included: a fiftieth of
the fits' own error), read from arrays. A degree-9 to 13 piece selected by a runtime index costs three to four times as much
on the CPU (the compiler copies the constant coefficient matrix to the stack at every call:
BENCHMARKS.md). The fluid's pairs read psi from pieces in s = q^2 as well (PSI_SQ_INTERVALS), so
that a pair beyond W's support needs neither a square root nor a division: the density pass
1.05-1.08x faster. psi has odd powers of q, so in s it is rough near 0, and pairs closer than a
quarter of the support read the pieces in q.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import warp as wp

from meniscus.surface_tables import ETA_PSI, PF_PSI, PSI

PSI_INTERVALS = wp.constant(128)  # Hermite pieces on [0, 1]
PSI_SQ_INTERVALS = wp.constant(256)  # Hermite pieces of psi in s = q^2, on [0, 1]
PSI_SQ_FROM = wp.constant(1.0 / 16.0)  # s where they take over: psi has odd powers of q, rough in s near 0


@wp.struct
class PsiKernel:
    """Psi(r) = psi(r/support)/support^5 and what the boundary integrals need of it."""
    support: float  # h_psi = 2 colour_support h
    inv_support: float
    psi: wp.array(dtype=wp.vec4)  # Hermite pieces of psi (zero at q = 1)
    psi_sq: wp.array(dtype=wp.vec4)  # of psi in s = q^2 (PSI_SQ_FROM <= s <= 1), for pairs: no square root
    pf: wp.array(dtype=wp.vec4)  # of pf_psi = q int_0^q g_psi / t^2 dt, g_psi = -int_q^1 psi t^2 dt
    eta: wp.array(dtype=wp.vec4)  # of eta_psi = int_0^q psi t dt


def _polynomial(rows: tuple, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The piecewise polynomial `rows` (one row of coefficients in t = 4q - piece per quarter of
    [0, 1]) and its q-derivative at q, in float64."""
    k = np.minimum((4.0 * q).astype(int), 3)
    t = 4.0 * q - k
    c = np.asarray(rows, dtype=np.float64)[k]
    value = sum(c[:, m] * t**m for m in range(c.shape[1]))
    slope = 4.0 * sum(m * c[:, m] * t ** (m - 1) for m in range(1, c.shape[1]))
    return value, slope


def _hermite_pieces(value: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """Per interval, (c0, c1, c2, c3) of the cubic in t in [0, 1] with the nodes' values and q-slopes."""
    m = slope / (len(value) - 1)
    c2 = 3.0 * (value[1:] - value[:-1]) - 2.0 * m[:-1] - m[1:]
    c3 = 2.0 * (value[:-1] - value[1:]) + m[:-1] + m[1:]
    return np.stack([value[:-1], m[:-1], c2, c3], axis=1)


@cache
def _pieces() -> dict[str, np.ndarray]:
    q = np.linspace(0.0, 1.0, int(PSI_INTERVALS) + 1)
    psi, dpsi = _polynomial(PSI, q)
    psi[-1] = dpsi[-1] = 0.0  # Psi's support ends at q = 1
    s = np.linspace(0.0, 1.0, int(PSI_SQ_INTERVALS) + 1)
    psi_s, dpsi_dq = _polynomial(PSI, np.sqrt(s))
    dpsi_ds = dpsi_dq / (2.0 * np.sqrt(np.maximum(s, s[1])))  # at s = 0 any finite slope: never read
    psi_s[-1] = dpsi_ds[-1] = 0.0
    return {"psi": _hermite_pieces(psi, dpsi), "pf": _hermite_pieces(*_polynomial(PF_PSI, q)),
            "eta": _hermite_pieces(*_polynomial(ETA_PSI, q)), "psi_sq": _hermite_pieces(psi_s, dpsi_ds)}


def psi_kernel(support: float, device: str) -> PsiKernel:
    """The Psi kernel of support h_psi, its tables on `device`."""
    k = PsiKernel()
    k.support = support
    k.inv_support = 1.0 / support
    for name, pieces in _pieces().items():
        setattr(k, name, wp.array(pieces.astype(np.float32), dtype=wp.vec4, device=device))
    return k


# (value, slope in the table's variable) of Hermite piece k = int(f) (within [0, n - 1]) of the n
# pieces `tab` on [0, 1], at f = n t: the one source of psi's pieces for the Warp functions below
# and the CPU's vectorised pair loop (meniscus.backend.cpu_pair_loops). One operation per
# statement: clang may fuse a product and a sum written in one expression, which Warp's own
# generated code never does, and the boundary integrals' bits rest on Warp's order.
HERMITE_PIECE_CPP = """
auto hermite_piece = [](const float* tab, int n, float f, float& value, float& slope) {
    const int k = wp::min(wp::max((int)f, 0), n - 1);
    const float t = f - (float)k;
    const float* c = tab + 4 * k;
    float a = c[3] * t;
    a = a + c[2];
    a = a * t;
    a = a + c[1];
    a = a * t;
    value = a + c[0];
    float b = 3.0f * c[3];
    b = b * t;
    const float c2 = 2.0f * c[2];
    b = b + c2;
    b = b * t;
    b = b + c[1];
    slope = b * (float)n;
};
"""


@wp.func_native(HERMITE_PIECE_CPP + """
float value, slope;
hermite_piece((const float*)(table.data), intervals, f, value, slope);
return wp::vec2(value, slope);
""")
def hermite_piece(table: wp.array(dtype=wp.vec4), intervals: int, f: float) -> wp.vec2:
    """(value, d/df) of piece int(f) at f."""
    ...


@wp.func
def hermite_with_slope_in(q: float, table: wp.array(dtype=wp.vec4), intervals: int) -> wp.vec2:
    """(value, d/dq) of the Hermite pieces `table` (`intervals` of them on [0, 1]) at q, clamped to
    [0, 1] (the slope holds for q < 1); a non-finite q reads piece 0 (a particle gone bad, which
    the health check stops the run for, stays inside the table)."""
    return hermite_piece(table, intervals, wp.clamp(q, 0.0, 1.0) * float(intervals))


@wp.func
def hermite_with_slope(q: float, table: wp.array(dtype=wp.vec4)) -> wp.vec2:
    """The same for the PSI_INTERVALS pieces in q."""
    return hermite_with_slope_in(q, table, PSI_INTERVALS)


@wp.func
def hermite(q: float, table: wp.array(dtype=wp.vec4)) -> float:
    """The value alone (the compiler drops the unused slope)."""
    return hermite_with_slope(q, table)[0]


@wp.func
def psi_of_q(q: float, K: PsiKernel) -> float:
    if q >= 1.0:
        return 0.0
    return hermite(q, K.psi)


@wp.func
def dpsi_of_q(q: float, K: PsiKernel) -> float:
    """d psi / dq."""
    if q >= 1.0:
        return 0.0
    return hermite_with_slope(q, K.psi)[1]


@wp.func
def pf_psi_of_q(q: float, K: PsiKernel) -> float:
    """q int_0^q g_psi / t^2 dt (clamped at q = 1, like pf_of_q for W)."""
    return hermite(q, K.pf)


@wp.func
def eta_psi_of_q(q: float, K: PsiKernel) -> float:
    """int_0^q psi t dt (clamped at q = 1)."""
    return hermite(q, K.eta)


@wp.func
def pair_energy_and_force(d: wp.vec3, r2: float, K: PsiKernel) -> wp.vec4:
    """(Psi(r), grad_x_i Psi(|x_i - x_j|)) for d = x_i - x_j, r2 = |d|^2: Psi(r) = psi(r/h) / h^5,
    zero from r = h on. From psi's pieces in s = (r/h)^2, without a square root or a division
    (grad Psi = 2 d psi'(s) / h^7), except close pairs, which read the pieces in q."""
    inv_h2 = K.inv_support * K.inv_support
    s = r2 * inv_h2
    scale = inv_h2 * inv_h2 * K.inv_support  # 1/h^5
    if s < PSI_SQ_FROM:
        r = wp.sqrt(r2)
        vq = hermite_with_slope(r * K.inv_support, K.psi)
        g = d * (vq[1] * (scale * K.inv_support) / wp.max(r, 1.0e-9 * K.support))  # d = 0 if r = 0
        return wp.vec4(vq[0] * scale, g[0], g[1], g[2])
    vs = hermite_with_slope_in(s, K.psi_sq, PSI_SQ_INTERVALS)  # clamped to s = 1 beyond the support
    within = wp.where(s < 1.0, scale, 0.0)
    g = d * (2.0 * vs[1] * within * inv_h2)
    return wp.vec4(vs[0] * within, g[0], g[1], g[2])
