"""How far the descent moves particles from x*: per frame, the largest and the 99.9th and 99th
percentiles of |x - x*| / h over the frame's steps (Simulation.correction), against the trust
region's h/8 and the least trust radius h/32 (meniscus.solver.predict).

Run: .venv/bin/python -m benchmarks.correction_sizes [scene] [frames]
"""

from __future__ import annotations

import json
import sys

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(scene_file: str = "scenes/droplet.toml", frames: int = 40) -> dict:
    sim = Simulation(Scene.load(scene_file, ['simulation.device="cpu"']))
    h = sim.scene.support
    per_frame = []
    for _ in range(frames):
        sizes = []
        for _ in range(sim.steps_per_frame):
            sim.step()
            if sim.count:
                c = np.linalg.norm(sim.correction[: sim.count].numpy(), axis=1) / h
                sizes.append((c.max(), np.percentile(c, 99.9), np.percentile(c, 99)))
        if sizes:
            per_frame.append([round(float(v), 4) for v in np.max(sizes, axis=0)])
    worst = np.max(per_frame, axis=0)
    return {"scene": scene_file, "frames": frames, "per_frame_max_p999_p99": per_frame,
            "after_first_frame": [round(float(v), 4) for v in np.max(per_frame[1:], axis=0)],
            "overall": [round(float(v), 4) for v in worst], "trust": 0.125, "least_trust_radius": 0.03125}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1] if len(sys.argv) > 1 else "scenes/droplet.toml",
                          int(sys.argv[2]) if len(sys.argv) > 2 else 40)))
