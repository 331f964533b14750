"""Trials far from every solid without the collision test: both ways, alternated in one process.

A particle with no triangle within the trust radius (plus the collision gap) of its x* cannot meet
a solid in any of its step's trials (meniscus/solver.py `predict`, `trial_positions`), so those
trials skip the ray and gap tests. The steps are bit-for-bit the same (tests/test_descent.py).
Run: .venv/bin/python -m benchmarks.bench_clear_collisions [blocks] [steps_per_block] [scene] [KEY=VALUE ...]
(defaults: 6 blocks of 17 steps of scenes/teardrops.toml after 30 frames).
"""

from __future__ import annotations

import platform

from benchmarks.alternating import alternate, command_line
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 6, steps: int = 17, scene_file: str = "scenes/teardrops.toml", settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load(scene_file, ['simulation.device="cpu"', *settings])
    sims = {}
    for name, skip in (("every trial tested", 0.0), ("clear trials skipped", 1.0)):
        sim = Simulation(scene)
        sim.skip_clear_collisions = skip
        sim.advance(30)
        sims[name] = sim
    result = alternate(sims, blocks, steps)
    clear = sims["clear trials skipped"].clear.numpy()[: sims["clear trials skipped"].count]
    ratio = result["every trial tested"]["ms_per_step"] / result["clear trials skipped"]["ms_per_step"]
    return {"scene": scene_file, "settings": list(settings), "machine": platform.processor() or platform.machine(),
            "particles": int(len(clear)), "clear_fraction": round(float(clear.mean()), 3), **result,
            "speedup": round(ratio, 3)}


if __name__ == "__main__":
    command_line(main)
