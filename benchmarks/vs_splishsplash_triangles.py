"""The droplet over a plane of 2 to 1M triangles: boundary particles against a boundary integral.

The paper's claim against ghost particles, measured on the meshes of `meniscus bench`'s triangle
cases (the same 0.3 m plane cut into n triangles): SPlisHSPlasH 2.19 (Akinci 2012 boundary
particles, 2 OpenMP threads; a comparison tool, never a dependency) samples the mesh with boundary
particles, in its default regular triangle sampling and in Poisson disk sampling, and reports how
many it made, its set-up with the first step, and its wall time per step; meniscus (2 threads)
reports its set-up and its time per step over the flat mesh, the same mesh jittered by 1e-4 d0
out of plane (within the default flat tolerance: merged as the flat one) and a wavy one, curved
everywhere (what a finely meshed curved surface costs; meniscus.bench). Both drops fall freely over the plane for the steps timed, so any cost that
grows with the mesh is the boundary's alone.
The last row is the teardrops face (67,280 triangles, 1 mm particles) with one drop of 6 mm
radius resting 1 mm off the cheek, as scenes/teardrops.toml's solver runs it.
Run: .venv/bin/python -m benchmarks.vs_splishsplash_triangles [max_triangles] [steps]
(defaults 1000000 and 20; needs `pip install pysplishsplash`)
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import trimesh

from benchmarks.vs_splishsplash import ROOT, run_splishsplash, splishsplash_scene
from meniscus.bench import SURFACES, TRIANGLE_COUNTS, droplet_over_plane, time_steps
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from meniscus.solids import grid_plane


def splishsplash_over(mesh: trimesh.Trimesh, sampling: int, steps: int, scene: Scene, x0, folder: Path) -> dict:
    """SPlisHSPlasH's boundary particles, set-up and ms per step for the drop at x0 over `mesh`."""
    file = splishsplash_scene(folder, x0, scene, steps * 1e-3, surface_tension=3.0, adhesion=0.0,
                              viscosity=0.001, max_step=0.001, plane=mesh, sampling=sampling)
    info = run_splishsplash(file, folder)
    return {"boundary_particles": info["boundary_particles"], "steps": info["steps"],
            "setup_and_first_step_s": round(info["setup_s"] + info["first_step_s"], 3),
            "ms_per_step": round(info["ms_per_step"], 2)}


def meniscus_over(triangles: int, surface: str, steps: int, folder: Path) -> dict:
    """meniscus's set-up and ms per step for the droplet over the bench's plane of `triangles`."""
    t0 = time.perf_counter()
    sim = Simulation(droplet_over_plane(triangles, surface, ['simulation.device="cpu"'], folder))
    setup = time.perf_counter() - t0
    row = time_steps(sim, steps, warmup=3)
    return {"setup_s": round(setup, 3), "ms_per_step": row["ms_per_step"],
            "simulated_triangles": sim.solids.device_triangles}


def drop_on_cheek() -> Scene:
    """scenes/teardrops.toml with one drop of 6 mm radius 1 mm off the left cheek, no emitters."""
    from meniscus.face import head_landmarks

    scene = Scene.load(ROOT / "scenes" / "teardrops.toml", ['simulation.device="cpu"', "simulation.threads=2"])
    data = scene.resolved_dict()
    p, n = head_landmarks()["left_cheek"]
    data["fluid"] = [{"shape": "sphere", "radius": 0.006, "center": [float(c) for c in p + 0.007 * n]}]
    data["emitter"] = []
    return Scene.from_dict(data)


def face_row(steps: int) -> dict:
    """Both tools with one drop on the teardrops face."""
    from meniscus.face import procedural_head

    scene = drop_on_cheek()
    Simulation(scene)  # loads (or compiles) the kernels first, outside the set-up's time
    t0 = time.perf_counter()
    sim = Simulation(scene)
    setup = time.perf_counter() - t0
    x0 = sim.positions()
    row: dict = {"triangles": sim.solids.triangle_count, "mesh": "teardrops face", "fluid_particles": sim.count}
    for sampling, name in ((1, "regular"), (0, "poisson")):
        with tempfile.TemporaryDirectory() as tmp:
            row[f"splishsplash_{name}"] = splishsplash_over(procedural_head(), sampling, steps, scene, x0, Path(tmp))
    row["meniscus"] = {"setup_s": round(setup, 3), **{k: v for k, v in time_steps(sim, steps, warmup=3).items()
                                                       if k in ("ms_per_step", "iterations_per_step")}}
    return row


def main(max_triangles: int = 1_000_000, steps: int = 20) -> list[dict]:
    scene = Scene.load(ROOT / "scenes" / "droplet.toml", ['simulation.device="cpu"', "simulation.threads=2"])
    x0 = Simulation(scene).positions()  # also loads the kernels, outside every timing below
    rows = []
    for n in (2, *(c for c in TRIANGLE_COUNTS if c <= max_triangles)):
        segments = max(1, round((n / 2) ** 0.5))
        plane = grid_plane(0.3, 0.3, segments)
        row: dict = {"triangles": len(plane.faces)}
        for sampling, name in ((1, "regular"), (0, "poisson")):
            with tempfile.TemporaryDirectory() as tmp:
                row[f"splishsplash_{name}"] = splishsplash_over(plane, sampling, steps, scene, x0, Path(tmp))
        with tempfile.TemporaryDirectory() as tmp:
            for surface in SURFACES:
                row[f"meniscus_{surface}"] = meniscus_over(n, surface, steps, Path(tmp))
        print(json.dumps(row), flush=True)
        rows.append(row)
    rows.append(face_row(steps))
    print(json.dumps(rows[-1]), flush=True)
    return rows


if __name__ == "__main__":
    main(*map(int, sys.argv[1:3]))
