"""The droplet's first frames as benchmarks/vs_splishsplash.py times them (a fresh simulation after
one step that loads the kernels, frame 0 included), ms per step of each frame and their mean.

Run: .venv/bin/python -m benchmarks.droplet_frames [frames] [KEY=VALUE ...]   (default 30 frames, 2 threads)
Compare commits by alternating runs (PYTHONPATH=<checkout>): the machine's speed drifts.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(frames: int = 30, settings: tuple[str, ...] = ()) -> list[float]:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"', "simulation.threads=2", *settings])
    Simulation(scene).step()
    sim = Simulation(scene)
    per_frame = []
    for _ in range(frames):
        t0 = time.perf_counter()
        sim.advance(1)
        per_frame.append((time.perf_counter() - t0) * 1e3 / sim.steps_per_frame)
    return per_frame


if __name__ == "__main__":
    numbers = [int(a) for a in sys.argv[1:] if "=" not in a]
    ms = main(*numbers[:1], settings=tuple(a for a in sys.argv[1:] if "=" in a))
    print(" ".join(f"{v:.1f}" for v in ms), f"| mean {np.mean(ms):.2f} ms per step")
