"""Cost of one evaluation of the surface pair kernel psi against the cubic spline w, in ns.

Run: .venv/bin/python benchmarks/bench_psi_eval.py
"""

import time

import numpy as np
import warp as wp

from meniscus.kernels import w_of_q
from meniscus.surface_kernel import PsiKernel, psi_kernel, psi_of_q

wp.config.quiet = True


@wp.kernel
def _evaluate(which: int, q: wp.array(dtype=float), K: PsiKernel, out: wp.array(dtype=float)):
    """100 evaluations per thread of psi (which = 0) or w (which = 1)."""
    i = wp.tid()
    acc = float(0.0)
    for k in range(100):
        x = q[i] + 0.001 * float(k)
        if which == 0:
            acc += psi_of_q(x, K)
        else:
            acc += w_of_q(x)
    out[i] = acc


def per_eval_ns(which: int, n: int = 20000, repeats: int = 5) -> float:
    q = wp.array(np.random.default_rng(0).random(n).astype(np.float32) * 0.9)
    out = wp.zeros(n)
    kernel = psi_kernel(1.0, "cpu")
    wp.launch(_evaluate, n, [which, q, kernel, out])
    wp.synchronize()
    t0 = time.perf_counter()
    for _ in range(repeats):
        wp.launch(_evaluate, n, [which, q, kernel, out])
    wp.synchronize()
    return (time.perf_counter() - t0) / repeats / (100 * n) * 1e9


if __name__ == "__main__":
    psi, w = per_eval_ns(0), per_eval_ns(1)
    print(f"psi {psi:.1f} ns, w {w:.1f} ns, ratio {psi / w:.1f}")
