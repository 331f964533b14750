"""Launches shared between the threads only where that is faster (meniscus.parallel.ShareChoice)
against every launch shared, in one process: two simulations of a scene stepped in alternating blocks.

Run: .venv/bin/python -m benchmarks.bench_share_choice [SCENE] [blocks] [steps_per_block] [warm_frames]
(defaults: scenes/droplet.toml, 6 blocks of 17 steps after 5 frames; every core)
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import against
from meniscus.simulation import Simulation


def main(scene_file: str = "scenes/droplet.toml", blocks: int = 6, steps: int = 17, warm: int = 5) -> dict:
    def share_always(sim: Simulation) -> None:
        sim.launch.choose = False

    return against(scene_file, share_always, ("chosen", "always shared"), blocks, steps, warm)


if __name__ == "__main__":
    args = sys.argv[1:]
    print(json.dumps(main(*args[:1], *(int(a) for a in args[1:4]))))
