"""The CPU's vectorised pair passes (meniscus.pair_passes.density_pairs_cpu, gradient_pairs_cpu,
xsph_pairs_cpu) against Warp's loops (density_pairs, gradient_pairs, xsph_pairs, which CUDA runs), alternated in one process
on one thread, over the droplet at rest (frame 21): median ms per launch and the median of the
blockwise ratios.
Run: .venv/bin/python -m benchmarks.bench_vectorised_passes [blocks]
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import warp as wp

from benchmarks.bench_relaxed_fp import captured_launches
from meniscus import pair_passes

PASSES = {"density": ("density_pairs", "density_pairs_cpu"), "gradient": ("gradient_pairs", "gradient_pairs_cpu"),
          "xsph": ("xsph_pairs", "xsph_pairs_cpu")}


def main(blocks: int = 15) -> dict:
    launches = captured_launches()
    result = {}
    for name, (warp_loop, cpu_loop) in PASSES.items():
        n, args = launches[cpu_loop]  # both take the same arguments
        ms: dict[str, list[float]] = {warp_loop: [], cpu_loop: []}
        for _ in range(blocks):
            for key in ms:
                kernel = getattr(pair_passes, key)
                wp.launch(kernel, n, args, device="cpu")
                t0 = time.perf_counter()
                for _ in range(20):
                    wp.launch(kernel, n, args, device="cpu")
                ms[key].append((time.perf_counter() - t0) / 20 * 1e3)
        result[name] = {"warp_ms": round(float(np.median(ms[warp_loop])), 3),
                        "cpu_ms": round(float(np.median(ms[cpu_loop])), 3),
                        "speed_up": round(float(np.median(np.array(ms[warp_loop]) / np.array(ms[cpu_loop]))), 3)}
    return result


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:2]))))
