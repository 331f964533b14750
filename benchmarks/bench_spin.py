"""Helper threads that wait by spinning (meniscus.parallel.Crew, the default where there are no more
threads than cores) against helpers that sleep until they are woken, in one process: two
simulations of a scene stepped in alternating blocks.

Run: .venv/bin/python -m benchmarks.bench_spin [SCENE] [blocks] [steps_per_block] [warm_frames]
(defaults: scenes/droplet.toml, 6 blocks of 17 steps after 5 frames; every core)
"""

from __future__ import annotations

import json
import sys

from benchmarks.alternating import against


def main(scene_file: str = "scenes/droplet.toml", blocks: int = 6, steps: int = 17, warm: int = 5) -> dict:
    return against(scene_file, lambda sim: sim.launch.spin(False), ("spinning", "sleeping"), blocks, steps, warm)


if __name__ == "__main__":
    args = sys.argv[1:]
    print(json.dumps(main(*args[:1], *(int(a) for a in args[1:4]))))
