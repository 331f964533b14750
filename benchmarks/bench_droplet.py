"""Time per 1/60 s frame of scenes/droplet.toml (2196 particles on a 2-triangle plane).

Run: .venv/bin/python benchmarks/bench_droplet.py [frames] [device] [KEY=VALUE ...]
(KEY=VALUE as `meniscus run --set`, e.g. the narrower colour kernel's scene: surface_tension.colour_support=0.5
surface_tension.cohesion=0.05 solid[0].adhesion=0.05).
Reports the mean over the frames after the first (kernel compilation and cache loading excluded),
split into the falling phase and the impact/spreading phase.
"""

from __future__ import annotations

import json
import platform
import sys
import time

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(frames: int = 40, device: str = "cpu", settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load("scenes/droplet.toml", [f'simulation.device="{device}"', *settings])
    sim = Simulation(scene)
    sim.advance(1)  # compile / load kernels
    per_frame = []
    for _ in range(frames):
        t0 = time.perf_counter()
        sim.advance(1)
        per_frame.append(time.perf_counter() - t0)
    ms = np.array(per_frame) * 1e3
    rep = sim.descent_report()
    return {
        "scene": "droplet", "settings": list(settings), "particles": sim.count, "device": sim.device, "machine": platform.processor() or platform.machine(),
        "frames": frames, "steps_per_frame": sim.steps_per_frame,
        "ms_per_frame_mean": round(float(ms.mean()), 1), "ms_per_frame_median": round(float(np.median(ms)), 1),
        "ms_per_frame_max": round(float(ms.max()), 1),
        "ms_per_step_mean": round(float(ms.mean() / sim.steps_per_frame), 2),
        "particle_steps_per_second": round(sim.count * sim.steps_per_frame / (ms.mean() / 1e3)),
        "mean_descent_iterations": round(rep["mean_iterations"], 2),
    }


if __name__ == "__main__":
    settings = tuple(a for a in sys.argv[1:] if "=" in a)
    args = [a for a in sys.argv[1:] if "=" not in a]
    print(json.dumps(main(int(args[0]) if args else 40, args[1] if len(args) > 1 else "cpu", settings), indent=2))
