"""What particle order costs on the CPU: meniscus bench's block of resting particles as seeded
(neighbours close in memory) against the same block with its particles shuffled (what long mixing
would leave), in one process, stepped in alternating blocks. Shuffling changes the summation order,
so the descents differ a little: compare ms per iteration as well.

Run: .venv/bin/python -m benchmarks.bench_particle_order [particles] [blocks] [steps_per_block]
(defaults: 100000 particles, 3 blocks of 2 steps; every core)
"""

from __future__ import annotations

import json
import sys

import numpy as np

from benchmarks.alternating import alternate
from meniscus.bench import resting_block
from meniscus.simulation import Simulation


def main(particles: int = 100_000, blocks: int = 3, steps: int = 2) -> dict:
    settings = ['simulation.device="cpu"']
    sims = {"as seeded": Simulation(resting_block(particles, settings)),
            "shuffled": Simulation(resting_block(particles, settings))}
    shuffled = sims["shuffled"]
    order = np.random.default_rng(0).permutation(shuffled.count)
    for field in (shuffled.x, shuffled.v):
        values = field.numpy()
        values[: shuffled.count] = values[: shuffled.count][order]
    shuffled.neighbors.invalidate()
    result = alternate(sims, blocks, steps)
    for row in result.values():
        row["ms_per_iteration"] = round(row["ms_per_step"] / row["iterations_per_step"], 1)
    result["cost_of_disorder_per_iteration"] = round(result["shuffled"]["ms_per_iteration"]
                                                     / result["as seeded"]["ms_per_iteration"], 2)
    return result


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:4]))))
