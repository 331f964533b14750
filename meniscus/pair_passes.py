"""The pair sums of the descent's density and gradient passes and of XSPH viscosity: the loops
over each particle's neighbour list, about two thirds of a step's time on the CPU.

Their partial sums go to rows that the per-particle kernels of meniscus.solver add up
(`take_rows`). On the CPU this module is compiled with relaxed floating-point rules
(RELAXED_FP: products fused into FMAs, sums reassociated, the sign of zero ignored). These loops
add smooth float32 terms whose order is already not IEEE-exact across devices, and nothing in
them depends on the sign of a zero. The rules make Warp's loops 1.09-1.18x faster. The CPU runs
C++ loops that LLVM vectorises (`density_pairs_cpu`, `gradient_pairs_cpu`, `xsph_pairs_cpu`:
1.4-1.7x faster than Warp's, whose generated loops LLVM cannot vectorise; BENCHMARKS.md), and
the rules add 1.04-1.10x to them. CUDA runs Warp's loops (`density_pairs`, `gradient_pairs`,
`xsph_pairs`), which tests compare with the C++ ones on the CPU; each CPU kernel takes the same
arguments as its Warp twin, so the simulation launches either. The bits do not depend on the
thread count, since every share runs the same compiled body. The solids' integrals, whose closed
forms rely on the order of their operations, stay in modules compiled with Warp's strict
defaults.
"""

from __future__ import annotations

import warp as wp

from meniscus.energies.surface import cohesion_pair_terms
from meniscus.kernels import kernel_grad, kernel_w
from meniscus.parallel import chunk_item, chunk_row
from meniscus.solver import FluidParams
from meniscus.surface_kernel import PSI_INTERVALS, PSI_SQ_FROM, PSI_SQ_INTERVALS

RELAXED_FP = "-ffp-contract=fast -mreassociate -fno-signed-zeros"  # clang cc1 options
wp.set_module_options({"enable_backward": False,  # no adjoints: nothing is differentiated (half the compile time)
                       "cpu_compiler_flags": f"{wp.config.cpu_compiler_flags or '-march=native'} {RELAXED_FP}"})


vec5 = wp.types.vector(length=5, dtype=float)  # the density pass's per-particle results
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
                 P: FluidParams, rows: wp.array2d(dtype=wp.vec4), row: int) -> wp.types.vector(length=5, dtype=float):
    """Particle i's entries of the density pass, Warp's loop (CUDA's): (sum_j W_ij, the cohesion's
    gradient on i, i's share of the cohesion energy), each entry's mirror added to row `row` of
    `rows` with half lists. The cohesion's gradient depends on the positions alone, so it is taken
    here, from the same evaluation of Psi as its energy, and the gradient pass needs only the pairs
    within h. W is symmetric and the gradient antisymmetric, so with half lists each pair adds its
    mirror to j (half the kernel evaluations; the gather of full lists would count every pair
    twice), and i keeps the whole pair's energy."""
    sums = wp.vec4(0.0, 0.0, 0.0, 0.0)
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
        c = wp.vec4(0.0, 0.0, 0.0, 0.0)
        if P.surface != 0:
            c = cohesion_pair_terms(d, r2, P.cohesion_weight, P.psi)
        e_coh += c[0]
        sums += wp.vec4(w, c[1], c[2], c[3])
        if P.half_pairs != 0:
            add_to_row(rows, row, j, wp.vec4(w, -c[1], -c[2], -c[3]))
    t = vec5()
    for a in range(4):
        t[a] = sums[a]
    t[4] = e_coh
    return t


# The pass loops for the CPU, in C++ that LLVM vectorises (BENCHMARKS.md: Warp's own loops are
# not, as their loads return vector aggregates by value). The entries are taken
# PAIR_BATCH at a time: one loop computes their terms into a local buffer (the gathers of x
# and of Psi's pieces run eight or sixteen pairs wide), a second adds the mirrors to the rows.
# The terms are those of the Warp loops (`density_pairs`, `gradient_pairs`, `xsph_pairs`, kept
# for CUDA; tests check the two agree): in the density pass W within h and Psi from its pieces in
# s = (r/h_psi)^2; pairs closer than a quarter of h_psi, few in a liquid, are left out of the
# vectorised loop and take Psi from its pieces in q in a scalar one after it (one table's gathers
# instead of two: BENCHMARKS.md). The density and XSPH loops add each mirror to its row as one
# 16-byte vector (1.1-1.15x a launch; the gradient loop's two rows gained nothing). The snippets
# compile to empty bodies for CUDA, which never calls them.
PAIR_BATCH = 64  # entries per pass of the vectorised loops (their terms' stack buffer)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec_t<5, float>();
#else
const int* list = (const int*)(nbr_index.data) + base;
const float* xs = (const float*)(x.data);
const float* tab_q = (const float*)(psi_q.data);
const float* tab_s = (const float*)(psi_s.data);
float* dst = (float*)((char*)(rows.data) + row * rows.strides[0]);
const float x0 = xi[0], x1 = xi[1], x2 = xi[2];
const float inv_h = 1.0f / h, h2 = h * h;  // W = W(0) w(q), W(0) = w_zero = 8/(pi h^3)
const float inv_s = inv_support, inv_s2 = inv_s * inv_s, scale = inv_s2 * inv_s2 * inv_s, tiny = 1.0e-9f * support;
const float coh = surface != 0 ? weight : 0.0f;
// (value, slope in the table's variable) of the Hermite pieces `tab`, `n` of them on [0, 1], at f = n min(t, 1)
auto piece = [](const float* tab, int n, float f, float& value, float& slope) {
    const int k = wp::min((int)f, n - 1);
    const float t = f - (float)k;
    const float* c = tab + 4 * k;
    value = ((c[3] * t + c[2]) * t + c[1]) * t + c[0];
    slope = ((3.0f * c[3] * t + 2.0f * c[2]) * t + c[1]) * (float)n;
};
float sw = 0.0f, sx = 0.0f, sy = 0.0f, sz = 0.0f, e = 0.0f;
alignas(16) float terms[4 * %(BATCH)d];
int close[%(BATCH)d];
for (int start = 0; start < count; start += %(BATCH)d) {
    const int m = count - start < %(BATCH)d ? count - start : %(BATCH)d;
    int closer = 0;
#pragma clang loop vectorize(assume_safety)
    for (int k = 0; k < m; ++k) {
        const int j = list[start + k];
        const float dx = x0 - xs[3 * j], dy = x1 - xs[3 * j + 1], dz = x2 - xs[3 * j + 2];
        const float r2 = dx * dx + dy * dy + dz * dz;
        const float r = wp::sqrt(r2);
        const float q = r * inv_h, u = 1.0f - q;
        const float w = r2 < h2 ? w_zero * (q <= 0.5f ? (6.0f * q - 6.0f) * q * q + 1.0f : 2.0f * u * u * u) : 0.0f;
        const float s = r2 * inv_s2;
        float vs, ds;
        piece(tab_s, %(SQ)d, wp::min(s, 1.0f) * %(SQ)d.0f, vs, ds);
        close[k] = s < %(FROM)rf;  // Psi from its pieces in q: below, one by one
        closer += close[k];
        const float within = s < 1.0f && !close[k] ? scale : 0.0f;
        const float g = (4.0f * coh) * ds * within * inv_s2;
        e += coh * vs * within;
        sw += w; sx += g * dx; sy += g * dy; sz += g * dz;
        terms[4 * k] = w; terms[4 * k + 1] = -g * dx; terms[4 * k + 2] = -g * dy; terms[4 * k + 3] = -g * dz;
    }
    for (int k = 0; closer != 0 && k < m; ++k) {  // the few pairs closer than a quarter of Psi's support
        if (!close[k])
            continue;
        const int j = list[start + k];
        const float dx = x0 - xs[3 * j], dy = x1 - xs[3 * j + 1], dz = x2 - xs[3 * j + 2];
        const float r = wp::sqrt(dx * dx + dy * dy + dz * dz);
        float vq, dq;
        piece(tab_q, %(Q)d, wp::min(r * inv_s, 1.0f) * %(Q)d.0f, vq, dq);
        const float g = (2.0f * coh) * dq * (scale * inv_s) / wp::max(r, tiny);
        e += coh * vq * scale;
        sx += g * dx; sy += g * dy; sz += g * dz;
        terms[4 * k + 1] = -g * dx; terms[4 * k + 2] = -g * dy; terms[4 * k + 3] = -g * dz;
    }
    if (half != 0) {
        typedef float quad __attribute__((vector_size(16)));  // one row entry: a 16-byte load, add and store
        for (int k = 0; k < m; ++k) {
            quad* to = (quad*)(dst + 4 * list[start + k]);
            *to += *(const quad*)(terms + 4 * k);
        }
    }
}
wp::vec_t<5, float> total;
total[0] = sw; total[1] = sx; total[2] = sy; total[3] = sz; total[4] = e;
return total;
#endif
""" % {"BATCH": PAIR_BATCH, "SQ": int(PSI_SQ_INTERVALS), "Q": int(PSI_INTERVALS), "FROM": float(PSI_SQ_FROM)})
def density_list_cpu(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                     xi: wp.vec3, h: float, w_zero: float, support: float, inv_support: float,
                     psi_q: wp.array(dtype=wp.vec4), psi_s: wp.array(dtype=wp.vec4), weight: float, surface: int,
                     half: int, rows: wp.array2d(dtype=wp.vec4), row: int) -> wp.types.vector(length=5, dtype=float):
    """Particle i's entries of the density pass: (sum_j W_ij, the cohesion's gradient on i, i's half
    of the cohesion energy), each entry's mirror added to row `row` of `rows` when `half`."""
    ...


@wp.func
def density_list_native(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                        xi: wp.vec3, P: FluidParams, rows: wp.array2d(dtype=wp.vec4),
                        row: int) -> wp.types.vector(length=5, dtype=float):
    """`density_list` by the loop of `density_list_cpu`."""
    return density_list_cpu(nbr_index, base, count, x, xi, P.h, kernel_w(0.0, P.h), P.psi.support, P.psi.inv_support,
                            P.psi.psi, P.psi.psi_sq, P.cohesion_weight, P.surface, P.half_pairs, rows, row)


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
        pair_energy: wp.array(dtype=float),
        chunks: int,
        chunk: int,
    ):
        """The pair sums of the density pass in this block's row (meniscus.parallel.chunk_row):
        (sum_j W_ij, the cohesion's gradient on i) and, in pair_energy[i], i's share of the cohesion
        energy (density_list)."""
        i = chunk_item(wp.tid(), chunk, chunks)
        row = chunk_row(wp.tid(), chunk, chunks, pair_sums.shape[0])
        if done[0] != 0:
            return
        t = pair_list(nbr_index, i * P.max_neighbors, nbr_count[i], x, x[i], P, pair_sums, row)
        add_to_row(pair_sums, row, i, wp.vec4(t[0], t[1], t[2], t[3]))
        pair_energy[i] = t[4] * float(1 + P.half_pairs)

    return density_pairs


density_pairs = make_density_pairs(density_list, "density_pairs")  # Warp's: CUDA's
density_pairs_cpu = make_density_pairs(density_list_native, "density_pairs_cpu")


@wp.func
def gradient_list(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3), xi: wp.vec3,
                  P: FluidParams, fp: wp.array(dtype=float), fpp: wp.array(dtype=float), fp_i: float, fpp_i: float,
                  rows_force: wp.array2d(dtype=wp.vec4), rows_grad_w: wp.array2d(dtype=wp.vec4),
                  row: int) -> wp.types.vector(length=7, dtype=float):
    """Particle i's entries of the gradient pass over the pairs within h, Warp's loop (CUDA's): the
    bulk's force on i, V0 m (f'_i + f'_j) gradW_ij, sum_j f''_j |gradW_ij|^2 (for D) and sum_j
    gradW_ij. Each is antisymmetric in (i, j) or, for the curvature, symmetric with i and j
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
        gw = kernel_grad(d, wp.sqrt(r2), P.h)
        f = (P.volume * P.mass * (fp_i + fp[j])) * gw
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


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec_t<7, float>();
#else
const int* list = (const int*)(nbr_index.data) + base;
const float* xs = (const float*)(x.data);
const float* fps = (const float*)(fp.data);
const float* fpps = (const float*)(fpp.data);
float* dst_f = (float*)((char*)(rows_force.data) + row * rows_force.strides[0]);
float* dst_g = (float*)((char*)(rows_grad_w.data) + row * rows_grad_w.strides[0]);
const float x0 = xi[0], x1 = xi[1], x2 = xi[2];
const float inv_h = 1.0f / h, h2 = h * h, dw_scale = w_zero * inv_h;  // dW/dr = W(0) w'(q) / h
const float tiny = 1.0e-12f * h, pair_mass = volume_mass, fp_own = fp_i, fpp_own = fpp_i;
float fx = 0.0f, fy = 0.0f, fz = 0.0f, gx = 0.0f, gy = 0.0f, gz = 0.0f, curv = 0.0f;
float terms[7 * %(BATCH)d];
for (int start = 0; start < count; start += %(BATCH)d) {
    const int m = count - start < %(BATCH)d ? count - start : %(BATCH)d;
#pragma clang loop vectorize(assume_safety)
    for (int k = 0; k < m; ++k) {
        const int j = list[start + k];
        const float dx = x0 - xs[3 * j], dy = x1 - xs[3 * j + 1], dz = x2 - xs[3 * j + 2];
        const float r2 = dx * dx + dy * dy + dz * dz;
        const float r = wp::sqrt(r2);
        const float q = r * inv_h, u = 1.0f - q;
        const float dw = dw_scale * (q <= 0.5f ? (18.0f * q - 12.0f) * q : -6.0f * u * u);
        const float a = r2 < h2 && r >= tiny ? dw / r : 0.0f;  // grad W = d dW/dr / r
        const float wx = a * dx, wy = a * dy, wz = a * dz;
        const float b = pair_mass * (fp_own + fps[j]);
        const float gg = wx * wx + wy * wy + wz * wz;
        fx += b * wx; fy += b * wy; fz += b * wz;
        gx += wx; gy += wy; gz += wz;
        curv += fpps[j] * gg;
        float* t = terms + 7 * k;
        t[0] = -b * wx; t[1] = -b * wy; t[2] = -b * wz; t[3] = fpp_own * gg; t[4] = -wx; t[5] = -wy; t[6] = -wz;
    }
    if (half != 0) {
        for (int k = 0; k < m; ++k) {
            const int j = list[start + k];
            const float* t = terms + 7 * k;
            float* to_f = dst_f + 4 * j;
            float* to_g = dst_g + 4 * j;
            to_f[0] += t[0]; to_f[1] += t[1]; to_f[2] += t[2]; to_f[3] += t[3];
            to_g[0] += t[4]; to_g[1] += t[5]; to_g[2] += t[6];
        }
    }
}
wp::vec_t<7, float> total;
total[0] = fx; total[1] = fy; total[2] = fz; total[3] = curv; total[4] = gx; total[5] = gy; total[6] = gz;
return total;
#endif
""" % {"BATCH": PAIR_BATCH})
def gradient_list_cpu(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                      xi: wp.vec3, h: float, w_zero: float, volume_mass: float, fp: wp.array(dtype=float),
                      fpp: wp.array(dtype=float), fp_i: float, fpp_i: float, half: int,
                      rows_force: wp.array2d(dtype=wp.vec4),
                      rows_grad_w: wp.array2d(dtype=wp.vec4), row: int) -> wp.types.vector(length=7, dtype=float):
    """Particle i's entries of the gradient pass: (the bulk's force on i, sum_j f''_j |gradW_ij|^2,
    sum_j gradW_ij), each entry's mirror added to row `row` of the two row arrays when `half`."""
    ...


@wp.func
def gradient_list_native(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                         xi: wp.vec3, P: FluidParams, fp: wp.array(dtype=float), fpp: wp.array(dtype=float), fp_i: float,
                         fpp_i: float, rows_force: wp.array2d(dtype=wp.vec4), rows_grad_w: wp.array2d(dtype=wp.vec4),
                         row: int) -> wp.types.vector(length=7, dtype=float):
    """`gradient_list` by the loop of `gradient_list_cpu`."""
    return gradient_list_cpu(nbr_index, base, count, x, xi, P.h, kernel_w(0.0, P.h), P.volume * P.mass, fp, fpp, fp_i,
                             fpp_i, P.half_pairs, rows_force, rows_grad_w, row)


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
        t = pair_list(nbr_index, i * P.max_neighbors, nbr_count[i], x, x[i], P, fp, fpp, fp[i], fpp[i], pair_force,
                      pair_grad_w, row)
        add_to_row(pair_force, row, i, wp.vec4(t[0], t[1], t[2], t[3]))
        add_to_row(pair_grad_w, row, i, wp.vec4(t[4], t[5], t[6], 0.0))

    return gradient_pairs


gradient_pairs = make_gradient_pairs(gradient_list, "gradient_pairs")  # Warp's: CUDA's
gradient_pairs_cpu = make_gradient_pairs(gradient_list_native, "gradient_pairs_cpu")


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


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec3();
#else
const int* list = (const int*)(nbr_index.data) + base;
const float* xs = (const float*)(x.data);
const float* vs = (const float*)(v.data);
const float* rhos = (const float*)(rho.data);
float* dst = (float*)((char*)(rows.data) + row * rows.strides[0]);
const float x0 = xi[0], x1 = xi[1], x2 = xi[2], v0 = vi[0], v1 = vi[1], v2 = vi[2], rho_own = rho_i;
const float inv_h = 1.0f / h, h2 = h * h;  // W = W(0) w(q), W(0) = w_zero = 8/(pi h^3)
const float two_m = 2.0f * mass;
float ax = 0.0f, ay = 0.0f, az = 0.0f;
alignas(16) float terms[4 * %(BATCH)d];
for (int start = 0; start < count; start += %(BATCH)d) {
    const int m = count - start < %(BATCH)d ? count - start : %(BATCH)d;
#pragma clang loop vectorize(assume_safety)
    for (int k = 0; k < m; ++k) {
        const int j = list[start + k];
        const float dx = x0 - xs[3 * j], dy = x1 - xs[3 * j + 1], dz = x2 - xs[3 * j + 2];
        const float r2 = dx * dx + dy * dy + dz * dz;
        const float q = wp::sqrt(r2) * inv_h, u = 1.0f - q;
        const float w = r2 < h2 ? w_zero * (q <= 0.5f ? (6.0f * q - 6.0f) * q * q + 1.0f : 2.0f * u * u * u) : 0.0f;
        const float c = two_m / (rho_own + rhos[j]) * w;
        const float px = c * (vs[3 * j] - v0), py = c * (vs[3 * j + 1] - v1), pz = c * (vs[3 * j + 2] - v2);
        ax += px; ay += py; az += pz;
        terms[4 * k] = -px; terms[4 * k + 1] = -py; terms[4 * k + 2] = -pz; terms[4 * k + 3] = 0.0f;
    }
    if (half != 0) {
        typedef float quad __attribute__((vector_size(16)));  // one row entry: a 16-byte load, add and store
        for (int k = 0; k < m; ++k)
            *(quad*)(dst + 4 * list[start + k]) += *(const quad*)(terms + 4 * k);
    }
}
return wp::vec3(ax, ay, az);
#endif
""" % {"BATCH": PAIR_BATCH})
def xsph_list_cpu(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                  v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), xi: wp.vec3, vi: wp.vec3, rho_i: float,
                  h: float, w_zero: float, mass: float, half: int, rows: wp.array2d(dtype=wp.vec4),
                  row: int) -> wp.vec3:
    """Particle i's entries of the XSPH sum, sum_j 2m / (rho_i + rho_j) (v_j - v_i) W_ij, each
    entry's negative added to row `row` of `rows` when `half`."""
    ...


@wp.func
def xsph_list_native(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                     v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), xi: wp.vec3, vi: wp.vec3, rho_i: float,
                     P: FluidParams, rows: wp.array2d(dtype=wp.vec4), row: int) -> wp.vec3:
    """`xsph_list` by the loop of `xsph_list_cpu`."""
    return xsph_list_cpu(nbr_index, base, count, x, v, rho, xi, vi, rho_i, P.h, kernel_w(0.0, P.h), P.mass,
                         P.half_pairs, rows, row)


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


xsph_pairs = make_xsph_pairs(xsph_list, "xsph_pairs")  # Warp's: CUDA's
xsph_pairs_cpu = make_xsph_pairs(xsph_list_native, "xsph_pairs_cpu")
