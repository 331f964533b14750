"""XSPH viscosity (Monaghan 1989): after the descent, each velocity moves towards its
neighbours' weighted mean, v_i += c sum_j 2m / (rho_i + rho_j) (v_j - v_i) W_ij. Symmetric, so
momentum is conserved. The pair sum is a pair loop like the objective's (meniscus.objective.
pair_sums: relaxed floating-point rules, half lists, rows added up by `xsph_viscosity` in
meniscus.time_step); the CPU runs a vectorised C++ twin (meniscus.backend.cpu_pair_loops).
"""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import chunk_item, chunk_row
from meniscus.kernels import kernel_w
from meniscus.objective.pair_sums import RELAXED_FP, add_to_row
from meniscus.params import FluidParams

wp.set_module_options({"enable_backward": False,  # no adjoints: nothing is differentiated (half the compile time)
                       "cpu_compiler_flags": f"{wp.config.cpu_compiler_flags or '-march=native'} {RELAXED_FP}"})


@wp.func
def xsph_list(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
              v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), xi: wp.vec3, vi: wp.vec3, rho_i: float,
              P: FluidParams, rows: wp.array2d(dtype=wp.vec4), row: int) -> wp.vec3:
    """Particle i's entries of the XSPH sum, sum_j 2m / (rho_i + rho_j) (v_j - v_i) W_ij, Warp's
    loop (CUDA's): antisymmetric, so with half lists each pair adds its negative to j."""
    acc = wp.vec3(0.0, 0.0, 0.0)
    h2 = P.h * P.h
    for k in range(count):
        j = nbr_index[base + k]
        d = xi - x[j]
        r2 = wp.dot(d, d)
        if r2 < h2:
            a = (2.0 * P.mass / (rho_i + rho[j])) * kernel_w(wp.sqrt(r2), P.h) * (v[j] - vi)
            acc += a
            if P.half_pairs != 0:
                add_to_row(rows, row, j, wp.vec4(-a[0], -a[1], -a[2], 0.0))
    return acc


def make_xsph_pairs(pair_list, name: str):
    """The XSPH pass with `pair_list` for each particle's entries: Warp's loop (CUDA) or the CPU's C++ one."""

    @wp.kernel(name=name)
    def xsph_pairs(
        nbr_count: wp.array(dtype=wp.int32),
        nbr_index: wp.array(dtype=wp.int32),
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        rho: wp.array(dtype=float),
        P: FluidParams,
        pair_sums: wp.array2d(dtype=wp.vec4),
        chunks: int,
        chunk: int,
    ):
        """sum_j 2m / (rho_i + rho_j) (v_j - v_i) W_ij (xyz) in this block's row (xsph_list)."""
        i = chunk_item(wp.tid(), chunk, chunks)
        row = chunk_row(wp.tid(), chunk, chunks, pair_sums.shape[0])
        a = pair_list(nbr_index, i * P.max_neighbors, nbr_count[i], x, v, rho, x[i], v[i], rho[i], P, pair_sums, row)
        add_to_row(pair_sums, row, i, wp.vec4(a[0], a[1], a[2], 0.0))

    return xsph_pairs




xsph_pairs = make_xsph_pairs(xsph_list, "xsph_pairs")  # Warp's loop: CUDA's
