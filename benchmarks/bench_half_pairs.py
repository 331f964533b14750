"""Each pair listed once, both of its particles summed (the CPU's lists), against full lists gathered.

Full lists hold every pair twice, once under each particle, and the pair passes evaluate W, grad W
and Psi at both; half lists hold each pair under its lower index and the passes add its mirror to
the other particle's row (meniscus.solver). Both variants on scenes/droplet.toml (or the scene
given), stepped in alternating blocks in one process.
Run: .venv/bin/python -m benchmarks.bench_half_pairs [blocks] [steps_per_block] [scene] [KEY=VALUE ...]
"""

from __future__ import annotations

from benchmarks.alternating import alternate, command_line
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(blocks: int = 10, steps: int = 17, scene_file: str = "scenes/droplet.toml",
         settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load(scene_file, ['simulation.device="cpu"', *settings])
    half, full = Simulation(scene), Simulation(scene)
    full.neighbors.half = False  # before the first launch: the parameters are packed once
    full.params.half_pairs = 0
    result = alternate({"half_lists": half, "full_lists": full}, blocks, steps)
    result["speedup"] = round(result["full_lists"]["ms_per_step"] / result["half_lists"]["ms_per_step"], 2)
    # the same physics, other rounding: particles part (the landing amplifies any difference), the drop does not
    result["centroid_difference_d0"] = float(abs(half.positions().mean(0) - full.positions().mean(0)).max() / scene.spacing)
    return result


if __name__ == "__main__":
    command_line(main)
