"""The objective's pair sums: the loops over each particle's neighbour list that the density and
gradient passes of the descent run, about two thirds of a step's time on the CPU.

One pass over a particle's list serves several terms at once, because the pairs and their
distances are shared: the density pass sums W for the bulk term and the first moment b that its
expansion side reads (meniscus.objective.uniform_deficit), and evaluates Psi for cohesion (its
energy and its gradient, which depends on the positions alone); the gradient pass sums the bulk
term's pair forces, the moments' part of the gradient and the preconditioner's curvature. Each
pair's contribution is the term's own function (meniscus.objective.bulk, .cohesion,
.uniform_deficit). With half lists (meniscus.neighbors) each pair is listed once and adds its
mirror to j.

The partial sums go to rows that the per-particle kernels of meniscus.objective.total add up
(`take_rows`). This module is compiled with relaxed floating-point rules (RELAXED_FP: products
fused into FMAs, sums reassociated, the sign of zero ignored): these loops add smooth float32
terms whose order is already not IEEE-exact across devices, and nothing in them depends on the
sign of a zero (1.09-1.18x faster loops). The loops here are Warp's, which CUDA runs; the CPU runs
the same passes with C++ loops that LLVM vectorises (meniscus.backend.cpu_pair_loops), built by
the same kernel factories, and tests compare the two. The solids' integrals, whose closed forms
rely on the order of their operations, stay in modules compiled with Warp's strict defaults.
"""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import chunk_item, chunk_row
from meniscus.kernels import kernel_grad, kernel_w
from meniscus.objective.bulk import bulk_pair_force
from meniscus.objective.cohesion import cohesion_pair_terms
from meniscus.objective.uniform_deficit import moment_pair_gradient
from meniscus.params import FluidParams

RELAXED_FP = "-ffp-contract=fast -mreassociate -fno-signed-zeros"  # clang cc1 options
wp.set_module_options({"enable_backward": False,  # no adjoints: nothing is differentiated (half the compile time)
                       "cpu_compiler_flags": f"{wp.config.cpu_compiler_flags or '-march=native'} {RELAXED_FP}"})


vec8 = wp.types.vector(length=8, dtype=float)  # the density pass's per-particle results
vec7 = wp.types.vector(length=7, dtype=float)  # the gradient pass's


@wp.func
def pair_reach_sq(P: FluidParams) -> float:
    """The squared distance beyond which a listed pair adds nothing: the larger of W's and Psi's supports."""
    return wp.max(P.h * P.h, P.psi.support * P.psi.support)


@wp.func
def add_to_row(rows: wp.array2d(dtype=wp.vec4), row: int, j: int, value: wp.vec4):
    rows[row, j] = rows[row, j] + value


@wp.func
def density_list(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3), xi: wp.vec3,
                 P: FluidParams, rows: wp.array2d(dtype=wp.vec4), rows_moment: wp.array2d(dtype=wp.vec4),
                 row: int) -> wp.types.vector(length=8, dtype=float):
    """Particle i's entries of the density pass, Warp's loop (CUDA's): (sum_j W_ij, the cohesion's
    gradient on i, i's share of the cohesion energy, b_i = V sum_j W_ij (x_j - x_i)), each entry's
    mirror added to row `row` of `rows` (b's to `rows_moment`) with half lists. The cohesion's
    gradient depends on the positions alone, so it is taken here, from the same evaluation of Psi
    as its energy, and the gradient pass needs only the pairs within h. W is symmetric and the
    gradient antisymmetric, so with half lists each pair adds its mirror to j (half the kernel
    evaluations; the gather of full lists would count every pair twice), and i keeps the whole
    pair's energy."""
    sums = wp.vec4(0.0, 0.0, 0.0, 0.0)
    moment = wp.vec3(0.0, 0.0, 0.0)
    e_coh = float(0.0)
    h2 = P.h * P.h
    cut2 = pair_reach_sq(P)
    for k in range(count):
        j = nbr_index[base + k]
        d = xi - x[j]
        r2 = wp.dot(d, d)
        if r2 >= cut2:  # in the list's skin: every term below is zero
            continue
        w = float(0.0)
        if r2 < h2:
            w = kernel_w(wp.sqrt(r2), P.h)
            share = (P.moment_volume * w) * d  # V W_ij (x_i - x_j): j's share of b_j, minus i's
            moment -= share
            if P.half_pairs != 0:
                add_to_row(rows_moment, row, j, wp.vec4(share[0], share[1], share[2], 0.0))
        c = wp.vec4(0.0, 0.0, 0.0, 0.0)
        if P.surface != 0:
            c = cohesion_pair_terms(d, r2, P.cohesion_weight, P.psi)
        e_coh += c[0]
        sums += wp.vec4(w, c[1], c[2], c[3])
        if P.half_pairs != 0:
            add_to_row(rows, row, j, wp.vec4(w, -c[1], -c[2], -c[3]))
    t = vec8()
    for a in range(4):
        t[a] = sums[a]
    t[4] = e_coh
    for a in range(3):
        t[5 + a] = moment[a]
    return t


def make_density_pairs(pair_list, name: str):
    """The density pass with `pair_list` for each particle's entries: Warp's loop (CUDA) or the CPU's C++ one."""

    @wp.kernel(name=name)
    def density_pairs(
        nbr_count: wp.array(dtype=wp.int32),
        nbr_index: wp.array(dtype=wp.int32),
        x: wp.array(dtype=wp.vec3),
        P: FluidParams,
        done: wp.array(dtype=wp.int32),
        pair_sums: wp.array2d(dtype=wp.vec4),
        moment_sums: wp.array2d(dtype=wp.vec4),
        pair_energy: wp.array(dtype=float),
        chunks: int,
        chunk: int,
    ):
        """The pair sums of the density pass in this block's row (meniscus.backend.parallel.chunk_row):
        (sum_j W_ij, the cohesion's gradient on i), b_i in moment_sums and, in pair_energy[i], i's
        share of the cohesion energy (density_list)."""
        i = chunk_item(wp.tid(), chunk, chunks)
        row = chunk_row(wp.tid(), chunk, chunks, pair_sums.shape[0])
        if done[0] != 0:
            return
        t = pair_list(nbr_index, i * P.max_neighbors, nbr_count[i], x, x[i], P, pair_sums, moment_sums, row)
        add_to_row(pair_sums, row, i, wp.vec4(t[0], t[1], t[2], t[3]))
        add_to_row(moment_sums, row, i, wp.vec4(t[5], t[6], t[7], 0.0))
        pair_energy[i] = t[4] * float(1 + P.half_pairs)

    return density_pairs



density_pairs = make_density_pairs(density_list, "density_pairs")  # Warp's loop: CUDA's


@wp.func
def gradient_list(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3), xi: wp.vec3,
                  P: FluidParams, fp: wp.array(dtype=float), fpp: wp.array(dtype=float), pull: wp.array(dtype=wp.vec3),
                  fp_i: float, fpp_i: float, pull_i: wp.vec3, rows_force: wp.array2d(dtype=wp.vec4),
                  rows_grad_w: wp.array2d(dtype=wp.vec4), row: int) -> wp.types.vector(length=7, dtype=float):
    """Particle i's entries of the gradient pass over the pairs within h, Warp's loop (CUDA's): the
    bulk's force on i, V0 m (f'_i + f'_j) gradW_ij plus the part through the moments
    (uniform_deficit.moment_pair_gradient, from the pulls c), sum_j f''_j |gradW_ij|^2 (for D) and
    sum_j gradW_ij. Each is antisymmetric in (i, j) or, for the curvature, symmetric with i and j
    swapped, so with half lists each pair adds its mirror to j."""
    force = wp.vec3(0.0, 0.0, 0.0)
    grad_w = wp.vec3(0.0, 0.0, 0.0)
    curv = float(0.0)
    h2 = P.h * P.h
    for k in range(count):
        j = nbr_index[base + k]
        d = xi - x[j]
        r2 = wp.dot(d, d)
        if r2 >= h2:
            continue
        r = wp.sqrt(r2)
        gw = kernel_grad(d, r, P.h)
        f = bulk_pair_force(gw, fp_i, fp[j], P.volume * P.mass) + moment_pair_gradient(
            d, kernel_w(r, P.h), gw, pull_i, pull[j], P.moment_volume)
        gg = wp.dot(gw, gw)
        force += f
        grad_w += gw
        curv += fpp[j] * gg
        if P.half_pairs != 0:
            add_to_row(rows_force, row, j, wp.vec4(-f[0], -f[1], -f[2], fpp_i * gg))
            add_to_row(rows_grad_w, row, j, wp.vec4(-gw[0], -gw[1], -gw[2], 0.0))
    t = vec7()
    for a in range(3):
        t[a] = force[a]
        t[4 + a] = grad_w[a]
    t[3] = curv
    return t


def make_gradient_pairs(pair_list, name: str):
    """The gradient pass with `pair_list` for each particle's entries: Warp's loop (CUDA) or the CPU's C++ one."""

    @wp.kernel(name=name)
    def gradient_pairs(
        nbr_count: wp.array(dtype=wp.int32),
        nbr_index: wp.array(dtype=wp.int32),
        x: wp.array(dtype=wp.vec3),
        P: FluidParams,
        fp: wp.array(dtype=float),
        fpp: wp.array(dtype=float),
        pull: wp.array(dtype=wp.vec3),
        pair_force: wp.array2d(dtype=wp.vec4),
        pair_grad_w: wp.array2d(dtype=wp.vec4),
        chunks: int,
        chunk: int,
    ):
        """The pair sums of the gradient pass in this block's rows, over the pairs within h (nbr_count:
        the lists' counts_inner): the bulk's force on i (xyz; w: the curvature sum, for D) and
        sum_j gradW_ij (gradient_list)."""
        i = chunk_item(wp.tid(), chunk, chunks)
        row = chunk_row(wp.tid(), chunk, chunks, pair_force.shape[0])
        t = pair_list(nbr_index, i * P.max_neighbors, nbr_count[i], x, x[i], P, fp, fpp, pull, fp[i], fpp[i], pull[i],
                      pair_force, pair_grad_w, row)
        add_to_row(pair_force, row, i, wp.vec4(t[0], t[1], t[2], t[3]))
        add_to_row(pair_grad_w, row, i, wp.vec4(t[4], t[5], t[6], 0.0))

    return gradient_pairs



gradient_pairs = make_gradient_pairs(gradient_list, "gradient_pairs")  # Warp's loop: CUDA's
