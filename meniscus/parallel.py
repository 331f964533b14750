"""Per-particle kernels on every CPU core, from the same kernels that run on CUDA.

Warp runs a CPU launch on one thread, but releases Python's lock while it runs, so contiguous
ranges of particles launched from a pool of Python threads run at once (measured: 1.6x on 2 cores
for a compute-bound kernel). Every per-particle kernel therefore takes two last parameters:
`offset` (its first particle) and `chunk` (its range's index). Sums that many particles add to
are kept per chunk (one row each, `rows` in all) and added up, in a fixed order, by the
single-thread kernel that reads them: no two threads ever write the same value, and the result
depends only on the number of chunks, never on thread timing. On CUDA there is one chunk.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import warp as wp

MIN_PARTICLES_PER_CHUNK = 256  # below this a thread costs more than it saves


def default_threads() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


class Launcher:
    """Launches per-particle kernels over [0, n) as `chunks(n)` contiguous ranges."""

    def __init__(self, device: str, threads: int) -> None:
        self.device = device
        self.threads = threads if device == "cpu" else 1
        self.rows = self.threads  # rows of every per-chunk sum
        self.pool = ThreadPoolExecutor(self.threads, thread_name_prefix="meniscus") if self.threads > 1 else None

    def chunks(self, n: int) -> int:
        """How many ranges n particles are split into: fixed for a run, so results repeat exactly."""
        return max(1, min(self.threads, n // MIN_PARTICLES_PER_CHUNK))

    def __call__(self, kernel: wp.Kernel, n: int, args: list) -> None:
        parts = self.chunks(n)
        if parts == 1:
            wp.launch(kernel, n, [*args, 0, 0], device=self.device)
            return
        bounds = [n * c // parts for c in range(parts + 1)]
        futures = [
            self.pool.submit(wp.launch, kernel, bounds[c + 1] - bounds[c], [*args, bounds[c], c], device=self.device)
            for c in range(parts)
        ]
        for f in futures:
            f.result()  # re-raises a launch error in the caller

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=False)
