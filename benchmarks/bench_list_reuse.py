"""Neighbour lists kept over steps (rebuilt when a particle drifts past the slack) against lists
rebuilt every step.

Kept lists reach 2 slack further, so every pair loop visits more skin entries; the build they save
is the hash grid and the list kernel. Both variants on scenes/droplet.toml (or the scene given),
stepped in alternating blocks in one process; also the share of steps that rebuilt.
Run: .venv/bin/python -m benchmarks.bench_list_reuse [blocks] [steps_per_block] [scene] [KEY=VALUE ...]
"""

from __future__ import annotations

import meniscus.simulation as simulation
from benchmarks.alternating import alternate, command_line
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def with_slack(scene: Scene, slack: float) -> Simulation:
    default = simulation.LIST_SLACK
    simulation.LIST_SLACK = slack
    try:
        return Simulation(scene)
    finally:
        simulation.LIST_SLACK = default


def main(blocks: int = 10, steps: int = 17, scene_file: str = "scenes/droplet.toml",
         settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load(scene_file, ['simulation.device="cpu"', *settings])
    sims = {"kept": Simulation(scene), "every_step": with_slack(scene, 0.0)}
    result = alternate(sims, blocks, steps)
    result["kept"]["builds_per_step"] = round(sims["kept"].neighbors.builds / ((blocks + 1) * steps), 2)
    result["speedup"] = round(result["every_step"]["ms_per_step"] / result["kept"]["ms_per_step"], 2)
    return result


if __name__ == "__main__":
    command_line(main)
