"""One case of `meniscus bench`'s wavy plane in a process of its own, as a JSON line: the droplet over
the plane of TRIANGLES triangles with solver.boundary_update UPDATE ("default": the scene's), its
set-up time, the triangles it simulates and its ms per step (5 steps after 17, every core). One case
per process, so that two checkouts can be run alternately, case by case:

    for d in /tmp/base .; do (cd $d && PYTHONPATH=$d .venv/bin/python -m benchmarks.wavy_plane 1000000 when_moved); done
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

from meniscus.bench import droplet_over_plane, time_steps
from meniscus.simulation import Simulation


def main(triangles: int, update: str = "default") -> dict:
    settings = ['simulation.device="cpu"'] + ([] if update == "default" else [f'solver.boundary_update="{update}"'])
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fine-mesh hint
        t0 = time.perf_counter()
        sim = Simulation(droplet_over_plane(triangles, "wavy", settings, Path(folder)))
        setup = time.perf_counter() - t0
    row = time_steps(sim, 5, warmup=17)
    return {"triangles": triangles, "update": update, "setup_s": round(setup, 2), "simulated_triangles": row["device_triangles"],
            "ms_per_step": row["ms_per_step"], "iterations_per_step": row["iterations_per_step"], "peak_rss_mib": row["peak_rss_mib"]}


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]), *sys.argv[2:3])))
