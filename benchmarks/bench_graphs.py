"""Steps replayed from captured graphs against eager steps, in one process: two simulations of a
scene stepped in alternating blocks (on more threads, a replay shares its launches natively).

Run: .venv/bin/python -m benchmarks.bench_graphs [SCENE] [blocks] [steps_per_block] [warm_frames] [threads]
(defaults: scenes/droplet.toml, 6 blocks of 17 steps after 5 frames, one thread)
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import alternate
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def main(scene_file: str = "scenes/droplet.toml", blocks: int = 6, steps: int = 17, warm: int = 5, threads: int = 1) -> dict:
    sims = {graph: Simulation(Scene.load(scene_file, ['simulation.device="cpu"', f'simulation.graph="{graph}"']),
                              threads=threads) for graph in ("on", "off")}
    for sim in sims.values():
        sim.advance(warm)
    result = alternate(sims, blocks, steps)
    result["speedup"] = round(result["off"]["ms_per_step"] / result["on"]["ms_per_step"], 3)
    result["replays"] = sims["on"].graphs.replays
    return result


if __name__ == "__main__":
    args = sys.argv[1:]
    print(json.dumps(main(*args[:1], *(int(a) for a in args[1:5]))))
