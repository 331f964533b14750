"""Neighbour lists in three bands (within h, within Psi's support, skin) against two (within reach, skin).

With Psi's support wider than h, the pair loops test every entry of the first band against h; in
two bands that test goes either way at random and the CPU mispredicts it. Both variants on
scenes/droplet.toml (or the scene given), stepped in alternating blocks in one process.
Run: .venv/bin/python -m benchmarks.bench_bands [blocks] [steps_per_block] [scene] [KEY=VALUE ...]
"""

from __future__ import annotations

from benchmarks.alternating import alternate, command_line
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 10, steps: int = 17, scene_file: str = "scenes/droplet.toml",
         settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load(scene_file, ['simulation.device="cpu"', *settings])
    three, two = Simulation(scene), Simulation(scene)
    two.neighbors.inner_support = two.neighbors.support  # no split of the first band
    result = alternate({"three_bands": three, "two_bands": two}, blocks, steps)
    result["speedup"] = round(result["two_bands"]["ms_per_step"] / result["three_bands"]["ms_per_step"], 2)
    return result


if __name__ == "__main__":
    command_line(main)
