"""The pair passes compiled with Warp's strict floating point against meniscus.pair_passes.RELAXED_FP,
alternated in one process on one thread (the CPU's passes, since they exist: their C++ loops are
vectorised only with RELAXED_FP).

The droplet is run 20 frames; the arguments of its next density, gradient and XSPH pair launches
are kept; then, in blocks of 20 launches per kernel, the module is switched between its shipped
flags and the same without RELAXED_FP (Warp reloads the cached objects), so both meet the same
machine. Reports the median ms per launch and the median of the blockwise ratios.
Run: .venv/bin/python -m benchmarks.bench_relaxed_fp [blocks]
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import warp as wp

from meniscus import pair_passes, parallel
from meniscus.scene import Scene
from meniscus.simulation import Simulation

KERNELS = ("density_pairs_cpu", "gradient_pairs_cpu", "xsph_pairs_cpu")


def captured_launches() -> dict[str, tuple[int, list]]:
    """(n, args) of the droplet's pair launches in the frame after 20 (the density pass's `done`
    flag replaced by a zero one, so that every launch does its work; Warp's density loop,
    `density_pairs`, takes the same arguments)."""
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"', "simulation.threads=1", 'simulation.graph="off"'])
    sim = Simulation(scene)
    sim.advance(20)
    captured: dict[str, tuple[int, list]] = {}
    launch = parallel.Launcher.__call__

    def keep(self, kernel, n, args, light=False, role=""):
        if kernel.key in KERNELS and kernel.key not in captured:
            captured[kernel.key] = (n, [*args, 1, 0])
        return launch(self, kernel, n, args, light, role)

    parallel.Launcher.__call__ = keep
    try:
        sim.advance(1)
    finally:
        parallel.Launcher.__call__ = launch
    captured["density_pairs_cpu"][1][4] = wp.zeros(1, dtype=wp.int32, device="cpu")
    return captured


def main(blocks: int = 15) -> dict:
    launches = captured_launches()
    relaxed = wp.get_module_options(pair_passes)["cpu_compiler_flags"]
    flags = {"strict": relaxed.replace(pair_passes.RELAXED_FP, "").strip(), "relaxed": relaxed}
    ms = {name: {key: [] for key in launches} for name in flags}
    for _ in range(blocks):
        for name, f in flags.items():
            wp.set_module_options({"cpu_compiler_flags": f}, module=pair_passes)
            for key, (n, args) in launches.items():
                kernel = getattr(pair_passes, key)
                wp.launch(kernel, n, args, device="cpu")  # loads the module
                t0 = time.perf_counter()
                for _ in range(20):
                    wp.launch(kernel, n, args, device="cpu")
                ms[name][key].append((time.perf_counter() - t0) / 20 * 1e3)
    wp.set_module_options({"cpu_compiler_flags": relaxed}, module=pair_passes)
    return {key: {"strict_ms": round(float(np.median(ms["strict"][key])), 3),
                  "relaxed_ms": round(float(np.median(ms["relaxed"][key])), 3),
                  "speed_up": round(float(np.median(np.array(ms["strict"][key]) / np.array(ms["relaxed"][key]))), 3)}
            for key in launches}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:2])), indent=1))
