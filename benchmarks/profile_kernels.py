"""Where a step's time goes: every launch of a scene's steps timed by kernel, on the CPU.

CPU launches return when the kernel has run, so timing the launcher's calls times the kernels.
Run: .venv/bin/python -m benchmarks.profile_kernels [scene] [warm_frames] [frames] [KEY=VALUE ...]
(defaults: scenes/droplet.toml, 20 frames to get the drop moving, 5 timed; one thread unless
simulation.threads=N is given).
"""

from __future__ import annotations

import json
import sys
import time
from collections import Counter

from meniscus import parallel
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(scene_file: str = "scenes/droplet.toml", warm: int = 20, frames: int = 5,
         settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load(scene_file, ['simulation.device="cpu"', "simulation.threads=1", *settings])
    sim = Simulation(scene)
    sim.advance(warm)
    seconds: Counter = Counter()
    calls: Counter = Counter()
    launch_many, launch_one = parallel.Launcher.__call__, parallel.Launcher.single

    def timed(name: str, launch, *args) -> None:
        t0 = time.perf_counter()
        launch(*args)
        seconds[name] += time.perf_counter() - t0
        calls[name] += 1

    parallel.Launcher.__call__ = lambda self, kernel, n, args, light=False, role="": timed(kernel.key, launch_many, self, kernel, n, args, light, role)
    parallel.Launcher.single = lambda self, kernel, args: timed(kernel.key, launch_one, self, kernel, args)
    try:
        t0 = time.perf_counter()
        sim.advance(frames)
        total = time.perf_counter() - t0
    finally:
        parallel.Launcher.__call__, parallel.Launcher.single = launch_many, launch_one
    steps = frames * sim.steps_per_frame
    return {"scene": scene_file, "settings": list(settings), "particles": sim.count, "ms_per_step": round(total / steps * 1e3, 2),
            "mean_iterations": round(sim.descent_report()["mean_iterations"], 2),
            "kernels_ms_per_step": {k: round(v / steps * 1e3, 3) for k, v in seconds.most_common()},
            "calls_per_step": {k: round(calls[k] / steps, 2) for k, _ in seconds.most_common()}}


if __name__ == "__main__":
    settings = tuple(a for a in sys.argv[1:] if "=" in a)
    args = [a for a in sys.argv[1:] if "=" not in a]
    print(json.dumps(main(*args[:1], *(int(a) for a in args[1:3]), settings=settings), indent=1))
