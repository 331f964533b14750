"""The deficit a uniform liquid has near its own surface, which the expansion side does not count.

The expansion side of the bulk energy (meniscus.objective.bulk) holds each particle at the density
of a full neighbourhood. Near a free surface or a wall a particle of a uniform liquid misses part of
its kernel sum all the same, and read as a deficit that costs energy: the liquid then stacks into
layers parallel to every surface (a layer one spacing below a flat face misses almost nothing), and
a contact line must break those layers to move, so it pins where the drop arrived (docs/method.md,
"The liquid model"). The expansion side therefore reads rho_fluid + rho0 D_i, where D_i is the share
of W's integral that a uniform liquid misses at particle i's depth: a uniform liquid costs nothing
under any surface or on any wall, and only a deficit beyond it pulls.

The depth is read from the first moment of the neighbours, b_i = V sum_j W_ij (x_j - x_i) with
V = m / rho0: under a flat surface over a uniform liquid both |b| and the missing share are
integrals of W over the half-space, so D is a function of |b| / h (`half_space_map`). The map rises
linearly from b = 0, a cone whose gradient b / |b| would jump wherever a particle's neighbours
balance, so it is read at psi(|b| / h), rounded below ROUNDING (psi(s) = s^2 / (2 ROUNDING) below,
s - ROUNDING / 2 above; ROUNDING is several times the moment's spread deep in a settled drop). It is
tabulated, linear between samples, and the gradient uses each segment's slope, so that energy and
gradient agree exactly.

D is part of the energy and of its gradient, not a field held through a descent: held, each step's
new D moves the minimum the descent must find, and the descent takes several times the iterations
(docs/method.md, "The liquid model", has both measured). E_i depends on b_i, and with the pull
c_i = dE_i / db_i = V0 f'_expansion,i rho0 D'(|b_i| / h) b_i / (h |b_i|) its gradient is the pair sum
    d/dx_i sum_k E_k = V sum_j [((c_j - c_i) . r_ij) gradW_ij + W_ij (c_j - c_i)],   r_ij = x_i - x_j,
antisymmetric in (i, j); the density pass sums b and the gradient pass this term
(meniscus.objective.pair_sums).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import warp as wp

ROUNDING = 0.01  # |b| / h below which D is rounded to a parabola
EDGE_DEPTH = 0.5  # the depth of a flat liquid's outermost layer below its surface, in spacings
TABLE_SAMPLES = 4096


@lru_cache(maxsize=16)
def half_space_map(support: float, spacing: float, samples: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(|b| / h, D), |b| increasing: under a flat surface over a uniform liquid, b the first moment
    of W over the liquid and D the share of W's integral beyond the surface, at depths from h up to
    EDGE_DEPTH spacings below the surface; above that, the straight line on with the slope there.

    Along the map dD/d(|b| / h) = h / depth exactly (both are integrals of W over the plane at the
    surface, the moment's weighted by the depth), so the raw map is steepest at the surface, where
    its slope grows without bound and a particle's pull c = dE/db with it. No particle of a flat
    liquid sits above its outermost layer, EDGE_DEPTH spacings below the surface, so the half-space
    has nothing to say there; the particles that do reach beyond that moment stand on a convex edge
    or on the surface alone. The map stops at the outermost layer's depth and goes on with the slope
    h / depth it has there up to D = 1/2, so that D' and the pull stay bounded (docs/method.md, "The
    uniform liquid's deficit")."""
    from meniscus.kernels import SIGMA, spline_w_numpy

    u = np.linspace(0.0, support, 4001)  # depth below the surface, and radius
    w = SIGMA / support**3 * spline_w_numpy(u / support)
    plane = 2 * np.pi * tail_integral(w * u, u)  # W's integral over the plane at distance u
    deficit, moment = tail_integral(plane, u), tail_integral(u * plane, u) / support
    edge = min(EDGE_DEPTH * spacing, support)
    depths = np.linspace(support, edge, samples)
    moment, deficit = np.interp(depths, u, moment), np.interp(depths, u, deficit)
    slope = support / edge
    top = moment[-1] + max(0.5 - deficit[-1], 0.0) / slope
    line = np.linspace(moment[-1], top, samples)[1:]
    return np.concatenate([moment, line]), np.concatenate([deficit, deficit[-1] + slope * (line - moment[-1])])


def tail_integral(f: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The integral of f from each u[k] to u[-1] (the trapezoid rule)."""
    pieces = 0.5 * (f[1:] + f[:-1]) * np.diff(u)
    return np.concatenate([np.cumsum(pieces[::-1])[::-1], [0.0]])


@lru_cache(maxsize=16)
def deficit_table(support: float, spacing: float) -> tuple[float, np.ndarray]:
    """(the table's step in |b| / h, D at each step): the rounded half-space map up to its largest
    moment, constant beyond it (a particle beyond the map's end reads its last D)."""
    moment, deficit = half_space_map(support, spacing)
    top = float(moment[-1]) + ROUNDING
    s = np.linspace(0.0, top, TABLE_SAMPLES)
    rounded = np.where(s < ROUNDING, s * s / (2.0 * ROUNDING), s - 0.5 * ROUNDING)
    return top / (TABLE_SAMPLES - 1), np.interp(rounded, moment, deficit).astype(np.float32)


def deficit_numpy(s: np.ndarray, step: float, table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D, dD/ds) at s = |b| / h, read as the kernels read the table."""
    table = table.astype(np.float64)
    u = np.asarray(s, dtype=np.float64) / step
    last = len(table) - 1
    k = np.clip(np.floor(u).astype(int), 0, last - 1)
    slope = (table[k + 1] - table[k]) / step
    value = table[k] + (u - k) * (table[k + 1] - table[k])
    beyond = u >= last
    return np.where(beyond, table[last], value), np.where(beyond, 0.0, slope)


@wp.func
def uniform_deficit(table: wp.array(dtype=float), step: float, s: float) -> wp.vec2:
    """(D, dD/ds) at s = |b| / h (`deficit_numpy`)."""
    last = table.shape[0] - 1
    u = s / step
    if u >= float(last):
        return wp.vec2(table[last], 0.0)
    k = int(u)
    rise = table[k + 1] - table[k]
    return wp.vec2(table[k] + (u - float(k)) * rise, rise / step)


@wp.func
def moment_pull(b: wp.vec3, slope: float, expansion_derivative: float, volume: float, rho0: float, h: float) -> wp.vec3:
    """c = dE/db = V0 f'_expansion rho0 D'(|b| / h) b / (h |b|) (zero at b = 0, where D' is)."""
    length = wp.length(b)
    if length <= 0.0:
        return wp.vec3(0.0, 0.0, 0.0)
    return (volume * expansion_derivative * rho0 * slope / (h * length)) * b


@wp.func
def moment_pair_gradient(d: wp.vec3, w: float, grad_w: wp.vec3, pull_i: wp.vec3, pull_j: wp.vec3,
                         moment_volume: float) -> wp.vec3:
    """The pair (i, j)'s part of d/dx_i sum_k E_k through the moments b_i and b_j (d = x_i - x_j,
    w = W_ij, grad_w = gradW_ij with respect to x_i, moment_volume = m / rho0)."""
    dc = pull_j - pull_i
    return moment_volume * (wp.dot(dc, d) * grad_w + w * dc)
