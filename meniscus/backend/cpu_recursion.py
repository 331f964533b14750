"""The CPU's L-BFGS two-loop recursion (meniscus.minimize.lbfgs) in one launch, in C++.

On the CPU the per-particle launches of the recursion run on one thread too, and cost more to
launch than to run; this kernel takes the particles in turn instead, adding each particle's share
to the row chunk_row gives it in a launch of one chunk, in the same order: the same bits. This
module is compiled with Warp's strict rules.
"""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import BLOCK
from meniscus.minimize.lbfgs import COUNT, DOT_DOWN, DOT_UP, HEAD, SLOTS

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)


# The CPU's recursion in C++ (two_loops_in_turn): per step of either loop, a block of BLOCK
# particles' vector parts in a loop LLVM vectorises, their float64 shares then added in order to
# the block's row (chunk_row of a one-chunk launch), as the per-particle launches add them: the
# same bits. Every operation is one of Warp's (wp::dot's order, products and quotients as
# written), the module compiled with Warp's strict rules.
@wp.func_native("""
#if !defined(__CUDA_ARCH__)
const int* st = (const int*)(state.data);
const int count = st[%(COUNT)d], head = st[%(HEAD)d];
const float* d = (const float*)(diag.data);
const double* rh = (const double*)(rho.data);
float* v = (float*)(q.data);
char* dot_base = (char*)(dots.data);
const int rows = dots.shape[0];
auto cell = [&](int row, int slot) -> double& { return *(double*)(dot_base + row * dots.strides[0] + slot * 8); };
auto total = [&](int slot) { double t = 0.0; for (int r = 0; r < rows; ++r) t += cell(r, slot); return t; };
auto slot_of = [&](int newest_first) { return (head - 1 - newest_first + 2 * %(SLOTS)d) %% %(SLOTS)d; };
auto row_s = [&](int slot) { return (const float*)((const char*)(memory_s.data) + slot * memory_s.strides[0]); };
auto row_y = [&](int slot) { return (const float*)((const char*)(memory_y.data) + slot * memory_y.strides[0]); };
const float g = (float)(((const double*)(gamma.data))[0]);
double share[%(BLOCK)d];
// adds the block's shares, in order, to its row's `slot`
auto add_block = [&](int start, int m, int slot) {
    double& acc = cell((start / %(BLOCK)d) %% rows, slot);
    double a = acc;
    for (int k = 0; k < m; ++k) a += share[k];
    acc = a;
};
for (int k = 0; k <= count; ++k) {
    const int slot = k < count ? %(DOWN)d + k : %(UP)d;
    const float a_prev = k == 0 ? 0.0f : (float)(rh[slot_of(k - 1)] * total(%(DOWN)d + k - 1));
    const float* y_prev = k >= 1 ? row_y(slot_of(k - 1)) : nullptr;
    const float* s_k = k < count ? row_s(slot_of(k)) : nullptr;
    const float* y_old = k == count && count > 0 ? row_y(slot_of(count - 1)) : nullptr;
    for (int start = 0; start < n; start += %(BLOCK)d) {
        const int m = n - start < %(BLOCK)d ? n - start : %(BLOCK)d;
        for (int kk = 0; kk < m; ++kk) {
            const int i = start + kk;
            float v0 = v[3 * i], v1 = v[3 * i + 1], v2 = v[3 * i + 2];
            if (y_prev) {
                const float t0 = a_prev * y_prev[3 * i], t1 = a_prev * y_prev[3 * i + 1], t2 = a_prev * y_prev[3 * i + 2];
                v0 = v0 - t0; v1 = v1 - t1; v2 = v2 - t2;
            }
            double sh = 0.0;
            if (s_k) {
                const float p0 = s_k[3 * i] * v0, p1 = s_k[3 * i + 1] * v1, p2 = s_k[3 * i + 2] * v2;
                const float q01 = p0 + p1;
                sh = (double)(q01 + p2);
            } else if (y_old) {
                const float c = g / d[i];
                v0 = v0 * c; v1 = v1 * c; v2 = v2 * c;
                const float p0 = y_old[3 * i] * v0, p1 = y_old[3 * i + 1] * v1, p2 = y_old[3 * i + 2] * v2;
                const float q01 = p0 + p1;
                sh = (double)(q01 + p2);
            } else {
                const float di = d[i];
                v0 = v0 / di; v1 = v1 / di; v2 = v2 / di;
            }
            v[3 * i] = v0; v[3 * i + 1] = v1; v[3 * i + 2] = v2;
            share[kk] = sh;
        }
        add_block(start, m, slot);
    }
}
for (int j = 0; j < count; ++j) {
    const int newest_first = count - 1 - j;
    const double r = rh[slot_of(newest_first)];
    const float b = (float)(r * total(%(UP)d + j));
    const float c = (float)(r * total(%(DOWN)d + newest_first)) - b;
    const float* s_j = row_s(slot_of(newest_first));
    const float* y_next = j + 1 < count ? row_y(slot_of(newest_first - 1)) : nullptr;
    for (int start = 0; start < n; start += %(BLOCK)d) {
        const int m = n - start < %(BLOCK)d ? n - start : %(BLOCK)d;
        for (int kk = 0; kk < m; ++kk) {
            const int i = start + kk;
            const float t0 = c * s_j[3 * i], t1 = c * s_j[3 * i + 1], t2 = c * s_j[3 * i + 2];
            const float v0 = v[3 * i] + t0, v1 = v[3 * i + 1] + t1, v2 = v[3 * i + 2] + t2;
            v[3 * i] = v0; v[3 * i + 1] = v1; v[3 * i + 2] = v2;
            double sh = 0.0;
            if (y_next) {
                const float p0 = y_next[3 * i] * v0, p1 = y_next[3 * i + 1] * v1, p2 = y_next[3 * i + 2] * v2;
                const float q01 = p0 + p1;
                sh = (double)(q01 + p2);
            }
            share[kk] = sh;
        }
        add_block(start, m, %(UP)d + j + 1);
    }
}
#endif
""" % {"COUNT": int(COUNT), "HEAD": int(HEAD), "SLOTS": int(SLOTS), "DOWN": int(DOT_DOWN), "UP": int(DOT_UP), "BLOCK": BLOCK})
def two_loops_cpu(n: int, diag: wp.array(dtype=float), memory_s: wp.array2d(dtype=wp.vec3),
                  memory_y: wp.array2d(dtype=wp.vec3), state: wp.array(dtype=wp.int32),
                  rho: wp.array(dtype=wp.float64), gamma: wp.array(dtype=wp.float64),
                  dots: wp.array2d(dtype=wp.float64), q: wp.array(dtype=wp.vec3)):
    """Both loops over particles 0 ... n - 1 in turn: q becomes H q."""
    ...


@wp.kernel
def two_loops_in_turn(
    n: int,
    diag: wp.array(dtype=float),
    memory_s: wp.array2d(dtype=wp.vec3),
    memory_y: wp.array2d(dtype=wp.vec3),
    state: wp.array(dtype=wp.int32),
    rho: wp.array(dtype=wp.float64),
    gamma: wp.array(dtype=wp.float64),
    dots: wp.array2d(dtype=wp.float64),
    q: wp.array(dtype=wp.vec3),
):
    """Both loops on one thread (the CPU's way: there the per-particle launches above run on one
    thread too, and cost more to launch than to run), adding each particle's share to the row
    chunk_row gives it in a launch of one chunk, in the same order: the same bits (two_loops_cpu)."""
    two_loops_cpu(n, diag, memory_s, memory_y, state, rho, gamma, dots, q)
