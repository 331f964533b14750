"""Two or more simulations of one scene stepped in alternating blocks in one process.

The fair way to measure a change: every variant sees the same machine load, and the result is
a ratio from one run (the benchmarks bench_threads, bench_safeguards and bench_warm_start use it).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Callable

from meniscus.scene import Scene
from meniscus.simulation import Simulation


def alternate(sims: dict[str, Simulation], blocks: int, steps: int) -> dict[str, dict]:
    """Per variant: ms per step over `blocks` blocks of `steps` steps, and the mean descent iterations."""
    for sim in sims.values():  # kernels loaded, the fluid in motion
        for _ in range(steps):
            sim.step()
    before = {name: sim.descent_report()["iterations"] for name, sim in sims.items()}
    seconds = dict.fromkeys(sims, 0.0)
    for _ in range(blocks):
        for name, sim in sims.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            seconds[name] += time.perf_counter() - t0
    n = blocks * steps
    return {name: {"ms_per_step": round(seconds[name] / n * 1e3, 1),
                   "iterations_per_step": round((sim.descent_report()["iterations"] - before[name]) / n, 2)}
            for name, sim in sims.items()}


def against(scene_file: str, change: Callable[[Simulation], None], names: tuple[str, str], blocks: int, steps: int,
            warm: int) -> dict[str, dict]:
    """A scene's simulation as it is (names[0]) against one changed by `change` (names[1]), on the
    CPU, after `warm` frames each; "speedup": the changed one's ms per step over the first's."""
    scene = Scene.load(scene_file, ['simulation.device="cpu"'])
    sims = {names[0]: Simulation(scene), names[1]: Simulation(scene)}
    change(sims[names[1]])
    for sim in sims.values():
        sim.advance(warm)
    result = alternate(sims, blocks, steps)
    result["speedup"] = round(result[names[1]]["ms_per_step"] / result[names[0]]["ms_per_step"], 3)
    return result


def command_line(main: Callable[..., dict]) -> None:
    """Run main(blocks, steps_per_block, scene, settings=KEY=VALUE ...) from sys.argv and print its JSON."""
    settings = tuple(a for a in sys.argv[1:] if "=" in a)
    args = [a for a in sys.argv[1:] if "=" not in a]
    print(json.dumps(main(*(int(a) for a in args[:2]), *args[2:3], settings=settings)))
