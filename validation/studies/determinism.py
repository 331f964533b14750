"""Run-to-run repeatability: the same scene twice on one device, frame by frame.

On the CPU every kernel runs in a fixed order and the frames are identical (tests/test_reliability.py).
On a GPU the order of floating-point atomic additions (the objective's sums, the net residual)
varies between runs, so a line-search decision can flip and the runs part; this measures by how
much. Run: python -m validation.studies.determinism [device] [frames]   (prints one JSON line)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation

SCENE = Path(__file__).resolve().parents[2] / "meniscus" / "scenes" / "droplet.toml"


def trajectory(device: str, frames: int) -> list[np.ndarray]:
    sim = Simulation(Scene.load(SCENE, [f'simulation.device="{device}"']))
    out = []
    for _ in range(frames):
        sim.advance(1)
        out.append(sim.positions())
    return out


def main(device: str = "cpu", frames: int = 30) -> dict:
    a, b = trajectory(device, frames), trajectory(device, frames)
    d0 = Scene.load(SCENE).spacing
    gaps = [float(np.abs(p - q).max() / d0) for p, q in zip(a, b)]
    return {"device": device, "frames": frames, "identical_frames": sum(g == 0.0 for g in gaps),
            "max_difference_d0_per_frame": gaps}


if __name__ == "__main__":
    args = sys.argv[1:]
    print(json.dumps(main(args[0] if args else "cpu", int(args[1]) if len(args) > 1 else 30)))
