"""The CPU's vectorised density pass (meniscus.pair_passes.density_pairs_cpu) against Warp's loop
(density_pairs, which CUDA runs), alternated in one process on one thread, over the droplet at
rest (frame 21): median ms per launch and the median of the blockwise ratios.
Run: .venv/bin/python -m benchmarks.bench_density_cpu [blocks]
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import warp as wp

from benchmarks.bench_relaxed_fp import captured_launches
from meniscus import pair_passes


def main(blocks: int = 15) -> dict:
    n, args = captured_launches()["density_pairs_cpu"]
    ms: dict[str, list[float]] = {"warp": [], "cpu": []}
    for _ in range(blocks):
        for name, kernel in (("warp", pair_passes.density_pairs), ("cpu", pair_passes.density_pairs_cpu)):
            wp.launch(kernel, n, args, device="cpu")
            t0 = time.perf_counter()
            for _ in range(20):
                wp.launch(kernel, n, args, device="cpu")
            ms[name].append((time.perf_counter() - t0) / 20 * 1e3)
    return {"warp_ms": round(float(np.median(ms["warp"])), 3), "cpu_ms": round(float(np.median(ms["cpu"])), 3),
            "speed_up": round(float(np.median(np.array(ms["warp"]) / np.array(ms["cpu"]))), 3)}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:2]))))
