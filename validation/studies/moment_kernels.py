"""Kernels of the candidate liquid with its offset in the energy (validation.studies.uniform_window,
--exact): the expansion side reads rho_fluid + rho0 D(|b| / h), b_i = V sum_j W_ij (x_j - x_i), D
evaluated at every evaluation of the objective and differentiated with it, so that each descent
minimises the energy the dynamics conserve (with D held through a descent, as the first candidate
had it, each step's fresh D moves the minimum the descent must then find).

D is the half-space map of W (uniform_window.half_space_map) read at psi(|b| / h), psi(s) = s^2 /
(2 EPSILON) below EPSILON and s - EPSILON / 2 above: the map itself rises linearly from b = 0, a
cone whose gradient b / |b| jumps where a particle's neighbours balance, and a deep particle's
moment is never exactly zero. The rounding acts below EPSILON, five times the moment's spread deep
in a settled drop. The map is tabulated (TABLE_SAMPLES samples, linear between them, so the
slope the gradient uses is that of the energy's segment).

The passes are Warp loops over the lists within h, with the same chunk rows and half-list mirrors as
meniscus.objective.pair_sums; they are the study's and run beside the solver's own passes.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.backend.parallel import chunk_item, chunk_row
from meniscus.kernels import kernel_grad, kernel_w
from meniscus.params import FluidParams

wp.set_module_options({"enable_backward": False})

EPSILON = 0.01  # |b| / h below which D is rounded to a parabola
TABLE_SAMPLES = 4096


def offset_table(support: float) -> tuple[float, np.ndarray]:
    """(the table's step in |b| / h, D at each step): the rounded half-space map up to the largest
    moment, constant beyond (a particle outside the liquid's surface reads the surface's D)."""
    from validation.studies.uniform_window import half_space_map

    moment, deficit = half_space_map(support)
    top = float(moment[-1]) + EPSILON
    s = np.linspace(0.0, top, TABLE_SAMPLES)
    rounded = np.where(s < EPSILON, s * s / (2.0 * EPSILON), s - 0.5 * EPSILON)
    return top / (TABLE_SAMPLES - 1), np.interp(rounded, moment, deficit)


def offset_numpy(b_norm_over_h: np.ndarray, step: float, table: np.ndarray) -> np.ndarray:
    """The table read as the kernels read it."""
    u = np.clip(b_norm_over_h / step, 0.0, len(table) - 1.000001)
    k = np.floor(u).astype(int)
    return table[k] + (u - k) * (table[k + 1] - table[k])


def offset_slope_numpy(b_norm_over_h: np.ndarray, step: float, table: np.ndarray) -> np.ndarray:
    """dD/ds of the segment `offset_numpy` reads (zero beyond the table, as in the kernels)."""
    u = b_norm_over_h / step
    k = np.clip(np.floor(u).astype(int), 0, len(table) - 2)
    return np.where(u >= len(table) - 1, 0.0, (table[k + 1] - table[k]) / step)


@wp.func
def table_offset(table: wp.array(dtype=float), step: float, s: float) -> wp.vec2:
    """(D, dD/ds) at s = |b| / h."""
    last = table.shape[0] - 1
    u = s / step
    if u >= float(last):
        return wp.vec2(table[last], 0.0)
    k = int(u)
    t = u - float(k)
    slope = (table[k + 1] - table[k]) / step
    return wp.vec2(table[k] + t * (table[k + 1] - table[k]), slope)


@wp.func
def add_row(rows: wp.array2d(dtype=wp.vec4), row: int, j: int, v: wp.vec3):
    rows[row, j] = rows[row, j] + wp.vec4(v[0], v[1], v[2], 0.0)


@wp.kernel
def moment_pairs(nbr_count: wp.array(dtype=wp.int32), nbr_index: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3),
                 P: FluidParams, done: wp.array(dtype=wp.int32), rows: wp.array2d(dtype=wp.vec4), chunks: int, chunk: int):
    """b_i = V sum_j W_ij (x_j - x_i), V = m / rho0, into this block's row."""
    i = chunk_item(wp.tid(), chunk, chunks)
    row = chunk_row(wp.tid(), chunk, chunks, rows.shape[0])
    if done[0] != 0:
        return
    xi = x[i]
    v = P.mass / P.rho0
    b = wp.vec3(0.0, 0.0, 0.0)
    base = i * P.max_neighbors
    for k in range(nbr_count[i]):
        j = nbr_index[base + k]
        d = x[j] - xi
        r2 = wp.dot(d, d)
        if r2 >= P.h * P.h:
            continue
        share = (v * kernel_w(wp.sqrt(r2), P.h)) * d
        b += share
        if P.half_pairs != 0:
            add_row(rows, row, j, -share)
    add_row(rows, row, i, b)


@wp.kernel
def moment_pull(moments: wp.array2d(dtype=wp.vec4), fp: wp.array(dtype=float), fp_solid: wp.array(dtype=float),
                P: FluidParams, table: wp.array(dtype=float), step: float, pull: wp.array(dtype=wp.vec3),
                chunks: int, chunk: int):
    """c_i = dE_i / db_i = V0 f'_expansion rho0 D'(|b| / h) / h b / |b| (f'_expansion = f' - f'_solid)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    b = wp.vec3(0.0, 0.0, 0.0)
    for r in range(moments.shape[0]):
        m = moments[r, i]
        b += wp.vec3(m[0], m[1], m[2])
        moments[r, i] = wp.vec4(0.0, 0.0, 0.0, 0.0)
    length = wp.length(b)
    c = wp.vec3(0.0, 0.0, 0.0)
    if length > 0.0:
        slope = table_offset(table, step, length / P.h)[1]
        c = (P.volume * (fp[i] - fp_solid[i]) * P.rho0 * slope / (P.h * length)) * b
    pull[i] = c


@wp.kernel
def moment_gradient_pairs(nbr_count: wp.array(dtype=wp.int32), nbr_index: wp.array(dtype=wp.int32),
                          x: wp.array(dtype=wp.vec3), P: FluidParams, pull: wp.array(dtype=wp.vec3),
                          rows: wp.array2d(dtype=wp.vec4), chunks: int, chunk: int):
    """sum_k c_k . db_k / dx_i = V sum_j [((c_j - c_i) . r_ij) gradW_ij + W_ij (c_j - c_i)], r_ij = x_i - x_j:
    antisymmetric in (i, j), so with half lists each pair adds its negative to j."""
    i = chunk_item(wp.tid(), chunk, chunks)
    row = chunk_row(wp.tid(), chunk, chunks, rows.shape[0])
    xi = x[i]
    ci = pull[i]
    v = P.mass / P.rho0
    g = wp.vec3(0.0, 0.0, 0.0)
    base = i * P.max_neighbors
    for k in range(nbr_count[i]):
        j = nbr_index[base + k]
        d = xi - x[j]
        r2 = wp.dot(d, d)
        if r2 >= P.h * P.h:
            continue
        r = wp.sqrt(r2)
        dc = pull[j] - ci
        term = v * (wp.dot(dc, d) * kernel_grad(d, r, P.h) + kernel_w(r, P.h) * dc)
        g += term
        if P.half_pairs != 0:
            add_row(rows, row, j, -term)
    add_row(rows, row, i, g)
