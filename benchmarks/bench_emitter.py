"""Cost of one emission event with many particles alive: a 4 mm nozzle at d0 = 1 mm (49 points a
layer) beside N particles spread over a 10 cm box, 40 layers let in and timed after the first.

Run: .venv/bin/python -m benchmarks.bench_emitter [particles]   (default 100000)
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import warp as wp

from meniscus.emitters import ParticleSources
from meniscus.scene import Scene


def main(particles: int = 100_000, events: int = 40) -> dict:
    wp.init()
    scene = Scene.from_dict({"simulation": {"particle_spacing": 0.001, "frames": 600},
                             "emitter": [{"center": [0.0, 0.0, 0.1], "direction": [0.0, 0.0, -1.0],
                                          "radius": 0.004, "speed": 0.05}]})
    sources = ParticleSources(scene, "cpu")
    capacity = particles + sources.budget
    sources.reserve(capacity)
    rng = np.random.default_rng(0)
    x = wp.array(rng.uniform(-0.05, 0.05, (capacity, 3)).astype(np.float32), dtype=wp.vec3, device="cpu")
    v, correction = wp.zeros_like(x), wp.zeros_like(x)
    sources.emit(0.0, particles, x, v, correction)  # the first layer, and the kernels' loading
    period = sources.nozzles[0].period
    start = time.perf_counter()
    for k in range(1, events + 1):
        sources.emit(k * period, particles, x, v, correction)  # the same N alive each time
    seconds = (time.perf_counter() - start) / events
    return {"particles_alive": particles, "points_per_layer": len(sources.nozzles[0].offsets),
            "ms_per_event": round(1e3 * seconds, 3)}


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)))
