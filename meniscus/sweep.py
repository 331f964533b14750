"""Parameter sweeps: a grid of runs of one scene, in local processes or on a Dask cluster.

Each run is an ordinary `meniscus run` output folder (DIR/run_NNN); the table DIR/sweep.csv
(and sweep.json) has one row per run: the varied values, the run's status and timing, and the
drop's contact angle where the run holds a drop on a flat solid.
"""

from __future__ import annotations

import csv
import itertools
import json
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from meniscus.extras import require
from meniscus.backend.parallel import default_threads
from meniscus.scene import Scene, SceneError, parse_override


class SweepError(ValueError):
    """A malformed --vary option."""


def split_values(text: str) -> list[str]:
    """Split 'a,b,[1,2],c' on the commas that are not inside brackets."""
    out, depth, cur = [], 0, ""
    for ch in text:
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return [v for v in out if v]


def expand_grid(vary: list[str]) -> list[dict[str, str]]:
    axes = []
    for item in vary:
        if "=" not in item:
            raise SweepError(f"--vary {item!r}: expected key.path=v1,v2,...")
        key, values = item.split("=", 1)
        vals = split_values(values)
        if not vals:
            raise SweepError(f"--vary {item!r}: no values")
        axes.append([(key.strip(), v) for v in vals])
    return [dict(combo) for combo in itertools.product(*axes)]


def run_one(scene_path: str, overrides: list[str], folder: str, frames: int | None) -> dict:
    """One run of the grid (in a worker): simulate, write the folder, measure what can be measured."""
    from meniscus.analysis.contact_angle import measure_run
    from meniscus.io.output import run_to_folder
    from meniscus.simulation import Simulation

    try:
        scene = Scene.load(scene_path, [*overrides, *([f"simulation.frames={frames}"] if frames is not None else [])])
        sim = Simulation(scene)
        summary = run_to_folder(sim, folder, scene.model.simulation.frames)
    except SceneError as exc:
        return {"status": "error", "message": str(exc)}
    row = {"status": summary["status"], "particles": summary["particles"],
           "mean_seconds_per_frame": sum(summary["seconds_per_frame"]) / max(len(summary["seconds_per_frame"]), 1)}
    if scene.model.solid:
        try:
            angle = measure_run(folder)
            spread = (angle["spherical_cap"] or angle["height_base"])["std"]
            row.update(contact_angle=angle["contact_angle"], contact_angle_std=spread,
                       contact_angle_height_base=angle["height_base"]["mean"],
                       contact_angle_gravity_corrected=angle["gravity_corrected"], settled=angle["settled"])
            Path(folder, "contact_angle.json").write_text(json.dumps(angle, indent=2))
        except ValueError:
            pass  # not a resting drop on a flat solid
    return row


def run_sweep(scene: str | Path, vary: list[str], out: str | Path, frames: int | None = None,
              overrides: list[str] | None = None, jobs: int = 0, scheduler: str | None = None) -> list[dict]:
    if scheduler:
        require("dask", needed_for="--scheduler")
    grid = expand_grid(vary)
    overrides = list(overrides or [])
    for combo in grid:  # validate every combination before running any
        Scene.load(scene, overrides + [f"{k}={v}" for k, v in combo.items()])
        for k, v in combo.items():
            parse_override(f"{k}={v}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tasks = [(str(scene), overrides + [f"{k}={v}" for k, v in combo.items()], str(out / f"run_{n:03d}"), frames)
             for n, combo in enumerate(grid)]
    if scheduler:
        from dask.distributed import Client

        with Client(scheduler) as client:
            results = client.gather([client.submit(run_one, *t, pure=False) for t in tasks])
    else:
        workers = min(jobs or default_threads(), len(tasks))
        # the cores shared out between the processes (the bits do not depend on it, meniscus.backend.parallel):
        # more threads than cores would take turns, and spinning helper threads would take cores from them
        share = f"simulation.threads={max(1, default_threads() // workers)}"
        tasks = [(path, [share, *settings], folder, count) for path, settings, folder, count in tasks]
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            results = list(pool.map(run_one, *zip(*tasks)))
    rows = []
    for n, (combo, result) in enumerate(zip(grid, results)):
        rows.append({"run": f"run_{n:03d}", **combo, **result, "varied": list(combo)})
    write_table(out, rows)
    return rows


def write_table(out: Path, rows: list[dict]) -> None:
    (out / "sweep.json").write_text(json.dumps(rows, indent=2))
    keys = [k for k in dict.fromkeys(k for r in rows for k in r) if k != "varied"]
    with open(out / "sweep.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
