"""The CPU's pair loops: the objective's density and gradient passes and the XSPH sum in C++ that
LLVM vectorises, the same terms as Warp's loops (meniscus.objective.pair_sums,
meniscus.viscosity), which CUDA runs and whose generated loops LLVM cannot vectorise (their loads
return vector aggregates by value): 1.4-1.7x faster (BENCHMARKS.md), and relaxed floating-point
rules add 1.04-1.10x. Each C++ function takes the same entries as its Warp twin, and the kernels
are built by the same factories, so the backend launches either (meniscus.backend). The spline
and psi's Hermite pieces come from their one C++ source (meniscus.kernels.SPLINE_CPP,
meniscus.surface_kernel.HERMITE_PIECE_CPP). The bits do not depend on the thread count, since
every share runs the same compiled body.
"""

from __future__ import annotations

import warp as wp

from meniscus.kernels import SPLINE_CPP, kernel_w
from meniscus.objective.pair_sums import RELAXED_FP, density_pairs, gradient_pairs, make_density_pairs, make_gradient_pairs
from meniscus.params import FluidParams

__all__ = ["density_pairs", "gradient_pairs", "xsph_pairs", "density_pairs_cpu", "gradient_pairs_cpu",
           "xsph_pairs_cpu"]  # each pass as Warp's loop (CUDA's) and as the CPU's
from meniscus.surface_kernel import HERMITE_PIECE_CPP, PSI_INTERVALS, PSI_SQ_FROM, PSI_SQ_INTERVALS
from meniscus.viscosity import make_xsph_pairs, xsph_pairs

wp.set_module_options({"enable_backward": False,  # no adjoints: nothing is differentiated (half the compile time)
                       "cpu_compiler_flags": f"{wp.config.cpu_compiler_flags or '-march=native'} {RELAXED_FP}"})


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
return wp::vec_t<8, float>();
#else
const int* list = (const int*)(nbr_index.data) + base;
const float* xs = (const float*)(x.data);
const float* tab_q = (const float*)(psi_q.data);
const float* tab_s = (const float*)(psi_s.data);
float* dst = (float*)((char*)(rows.data) + row * rows.strides[0]);
float* dst_m = (float*)((char*)(rows_moment.data) + row * rows_moment.strides[0]);
const float x0 = xi[0], x1 = xi[1], x2 = xi[2];
const float inv_h = 1.0f / h, h2 = h * h;  // W = W(0) w(q), W(0) = w_zero = 8/(pi h^3)
const float vol = moment_volume;
const float inv_s = inv_support, inv_s2 = inv_s * inv_s, scale = inv_s2 * inv_s2 * inv_s, tiny = 1.0e-9f * support;
const float coh = surface != 0 ? weight : 0.0f;
%(SPLINE)s%(PIECE)sfloat sw = 0.0f, sx = 0.0f, sy = 0.0f, sz = 0.0f, e = 0.0f, bx = 0.0f, by = 0.0f, bz = 0.0f;
alignas(16) float terms[4 * %(BATCH)d];
alignas(16) float shares[4 * %(BATCH)d];  // V W_ij (x_i - x_j): j's share of b_j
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
        const float q = r * inv_h;
        const float w = r2 < h2 ? w_zero * spline_w(q) : 0.0f;
        const float s = r2 * inv_s2;
        float vs, ds;
        hermite_piece(tab_s, %(SQ)d, wp::min(s, 1.0f) * %(SQ)d.0f, vs, ds);
        close[k] = s < %(FROM)rf;  // Psi from its pieces in q: below, one by one
        closer += close[k];
        const float within = s < 1.0f && !close[k] ? scale : 0.0f;
        const float g = (4.0f * coh) * ds * within * inv_s2;
        e += coh * vs * within;
        const float vw = vol * w;
        sw += w; sx += g * dx; sy += g * dy; sz += g * dz;
        bx -= vw * dx; by -= vw * dy; bz -= vw * dz;
        terms[4 * k] = w; terms[4 * k + 1] = -g * dx; terms[4 * k + 2] = -g * dy; terms[4 * k + 3] = -g * dz;
        shares[4 * k] = vw * dx; shares[4 * k + 1] = vw * dy; shares[4 * k + 2] = vw * dz; shares[4 * k + 3] = 0.0f;
    }
    for (int k = 0; closer != 0 && k < m; ++k) {  // the few pairs closer than a quarter of Psi's support
        if (!close[k])
            continue;
        const int j = list[start + k];
        const float dx = x0 - xs[3 * j], dy = x1 - xs[3 * j + 1], dz = x2 - xs[3 * j + 2];
        const float r = wp::sqrt(dx * dx + dy * dy + dz * dz);
        float vq, dq;
        hermite_piece(tab_q, %(Q)d, wp::min(r * inv_s, 1.0f) * %(Q)d.0f, vq, dq);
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
            quad* to_m = (quad*)(dst_m + 4 * list[start + k]);
            *to_m += *(const quad*)(shares + 4 * k);
        }
    }
}
wp::vec_t<8, float> total;
total[0] = sw; total[1] = sx; total[2] = sy; total[3] = sz; total[4] = e; total[5] = bx; total[6] = by; total[7] = bz;
return total;
#endif
""" % {"BATCH": PAIR_BATCH, "SQ": int(PSI_SQ_INTERVALS), "Q": int(PSI_INTERVALS), "FROM": float(PSI_SQ_FROM),
       "SPLINE": SPLINE_CPP, "PIECE": HERMITE_PIECE_CPP})
def density_list_cpu(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                     xi: wp.vec3, h: float, w_zero: float, support: float, inv_support: float,
                     psi_q: wp.array(dtype=wp.vec4), psi_s: wp.array(dtype=wp.vec4), weight: float, surface: int,
                     half: int, moment_volume: float, rows: wp.array2d(dtype=wp.vec4),
                     rows_moment: wp.array2d(dtype=wp.vec4), row: int) -> wp.types.vector(length=8, dtype=float):
    """Particle i's entries of the density pass: (sum_j W_ij, the cohesion's gradient on i, i's half
    of the cohesion energy, b_i), each entry's mirror added to row `row` of `rows` (b's to
    `rows_moment`) when `half`."""
    ...


@wp.func
def density_list_native(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                        xi: wp.vec3, P: FluidParams, rows: wp.array2d(dtype=wp.vec4), rows_moment: wp.array2d(dtype=wp.vec4),
                        row: int) -> wp.types.vector(length=8, dtype=float):
    """`density_list` by the loop of `density_list_cpu`."""
    return density_list_cpu(nbr_index, base, count, x, xi, P.h, kernel_w(0.0, P.h), P.psi.support, P.psi.inv_support,
                            P.psi.psi, P.psi.psi_sq, P.cohesion_weight, P.surface, P.half_pairs, P.moment_volume, rows,
                            rows_moment, row)


density_pairs_cpu = make_density_pairs(density_list_native, "density_pairs_cpu")


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec_t<7, float>();
#else
%(SPLINE)sconst int* list = (const int*)(nbr_index.data) + base;
const float* xs = (const float*)(x.data);
const float* fps = (const float*)(fp.data);
const float* fpps = (const float*)(fpp.data);
const float* pulls = (const float*)(pull.data);
float* dst_f = (float*)((char*)(rows_force.data) + row * rows_force.strides[0]);
float* dst_g = (float*)((char*)(rows_grad_w.data) + row * rows_grad_w.strides[0]);
const float x0 = xi[0], x1 = xi[1], x2 = xi[2];
const float inv_h = 1.0f / h, h2 = h * h, dw_scale = w_zero * inv_h;  // dW/dr = W(0) w'(q) / h
const float tiny = 1.0e-12f * h, pair_mass = volume_mass, fp_own = fp_i, fpp_own = fpp_i, vol = moment_volume;
const float c0 = pull_i[0], c1 = pull_i[1], c2 = pull_i[2];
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
        const float q = r * inv_h;
        const float dw = dw_scale * spline_dw(q);
        const float a = r2 < h2 && r >= tiny ? dw / r : 0.0f;  // grad W = d dW/dr / r
        const float wx = a * dx, wy = a * dy, wz = a * dz;
        const float b = pair_mass * (fp_own + fps[j]);
        const float gg = wx * wx + wy * wy + wz * wz;
        // the moments' part, V [((c_j - c_i) . d) gradW + W (c_j - c_i)] (uniform_deficit.moment_pair_gradient)
        const float vw = r2 < h2 ? vol * w_zero * spline_w(q) : 0.0f;
        const float ex = pulls[3 * j] - c0, ey = pulls[3 * j + 1] - c1, ez = pulls[3 * j + 2] - c2;
        const float ed = vol * (ex * dx + ey * dy + ez * dz);
        const float mx = ed * wx + vw * ex, my = ed * wy + vw * ey, mz = ed * wz + vw * ez;
        fx += b * wx + mx; fy += b * wy + my; fz += b * wz + mz;
        gx += wx; gy += wy; gz += wz;
        curv += fpps[j] * gg;
        float* t = terms + 7 * k;
        t[0] = -b * wx - mx; t[1] = -b * wy - my; t[2] = -b * wz - mz; t[3] = fpp_own * gg; t[4] = -wx; t[5] = -wy; t[6] = -wz;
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
""" % {"BATCH": PAIR_BATCH, "SPLINE": SPLINE_CPP})
def gradient_list_cpu(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                      xi: wp.vec3, h: float, w_zero: float, volume_mass: float, moment_volume: float,
                      fp: wp.array(dtype=float), fpp: wp.array(dtype=float), pull: wp.array(dtype=wp.vec3), fp_i: float,
                      fpp_i: float, pull_i: wp.vec3, half: int,
                      rows_force: wp.array2d(dtype=wp.vec4),
                      rows_grad_w: wp.array2d(dtype=wp.vec4), row: int) -> wp.types.vector(length=7, dtype=float):
    """Particle i's entries of the gradient pass: (the bulk's force on i with the moments' part,
    sum_j f''_j |gradW_ij|^2, sum_j gradW_ij), each entry's mirror added to row `row` of the two row
    arrays when `half`."""
    ...


@wp.func
def gradient_list_native(nbr_index: wp.array(dtype=wp.int32), base: int, count: int, x: wp.array(dtype=wp.vec3),
                         xi: wp.vec3, P: FluidParams, fp: wp.array(dtype=float), fpp: wp.array(dtype=float),
                         pull: wp.array(dtype=wp.vec3), fp_i: float, fpp_i: float, pull_i: wp.vec3,
                         rows_force: wp.array2d(dtype=wp.vec4), rows_grad_w: wp.array2d(dtype=wp.vec4),
                         row: int) -> wp.types.vector(length=7, dtype=float):
    """`gradient_list` by the loop of `gradient_list_cpu`."""
    return gradient_list_cpu(nbr_index, base, count, x, xi, P.h, kernel_w(0.0, P.h), P.volume * P.mass, P.moment_volume,
                             fp, fpp, pull, fp_i, fpp_i, pull_i, P.half_pairs, rows_force, rows_grad_w, row)


gradient_pairs_cpu = make_gradient_pairs(gradient_list_native, "gradient_pairs_cpu")


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec3();
#else
%(SPLINE)sconst int* list = (const int*)(nbr_index.data) + base;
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
        const float q = wp::sqrt(r2) * inv_h;
        const float w = r2 < h2 ? w_zero * spline_w(q) : 0.0f;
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
""" % {"BATCH": PAIR_BATCH, "SPLINE": SPLINE_CPP})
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


xsph_pairs_cpu = make_xsph_pairs(xsph_list_native, "xsph_pairs_cpu")
