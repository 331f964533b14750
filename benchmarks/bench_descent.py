"""How hard the descent works: iterations per step, how steps end, and time per frame, on a scene.

Run: .venv/bin/python -m benchmarks.bench_descent [SCENE] [warm_frames] [timed_frames] [max_iterations] [KEY=VALUE ...]
(defaults: scenes/droplet.toml 20 3; the scene's cap; KEY=VALUE as `meniscus run --set`). One thread, so that the iteration counts and
times of two commits compare on a machine that is doing other work.
"""

from __future__ import annotations

import json
import sys
import time

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(path: str = "scenes/droplet.toml", warm: int = 20, frames: int = 3, cap: int | None = None,
         extra: tuple[str, ...] = ()) -> dict:
    overrides = ['simulation.device="cpu"', *([f"solver.max_iterations={cap}"] if cap else []), *extra]
    sim = Simulation(Scene.load(path, overrides), threads=1)
    sim.advance(warm)
    before = sim.descent_report()
    t0 = time.perf_counter()
    sim.advance(frames)
    seconds = (time.perf_counter() - t0) / frames
    after = sim.descent_report()
    steps = after["steps"] - before["steps"]
    count = lambda key: after[key] - before[key]  # noqa: E731
    return {
        "scene": path, "particles": sim.count, "steps": steps,
        "iterations_per_step": round(count("iterations") / steps, 2),
        "converged": count("stopped_converged"), "stalled": count("stopped_stalled"), "capped": count("stopped_at_cap"),
        "seconds_per_frame": round(seconds, 3),
    }


if __name__ == "__main__":
    settings = tuple(a for a in sys.argv[1:] if "=" in a)
    args = [a for a in sys.argv[1:] if "=" not in a]
    print(json.dumps(main(*(args[:1]), *(int(a) for a in args[1:4]), extra=settings)))
