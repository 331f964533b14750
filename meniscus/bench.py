"""`meniscus bench`: how fast a step is, and how its cost grows with particles and with triangles.

Three groups of cases, each timed over a few steps after warm-up steps (kernel loading and the
first neighbour lists excluded):
  - droplet: scenes/droplet.toml as shipped (2196 particles, a 2-triangle plane);
  - teardrops: scenes/teardrops.toml's face (67,280 triangles) with about 5,000 particles on it
    as drops resting against the cheeks, nose, chin and eyes (instead of its emitters, which start
    from none), with solver.boundary_update exact ("every_iteration"), every 4 iterations,
    "every_step" and "when_moved" (the scene's);
  - particles: a block of water resting in a 12-triangle tank, 1k to 1M particles;
  - triangles: the droplet's 2196 particles over a plane of 1k to 1M triangles: flat (simulated as
    the 2 triangles of its outline, meniscus.flat_patches), jittered by 1e-4 d0 out of plane (no
    two triangles coplanar, yet flat to within the default solid.flat_tolerance of 1e-3 d0, so
    also simulated as 2), and wavy: z = d0 sin(2 pi x / 20 d0) sin(2 pi y / 20 d0), curved
    everywhere (radius of curvature down to 10 d0), so that only patches of a few triangles are
    flat to within the tolerance and the finer meshes are simplified to what the tolerance allows
    (meniscus.simplification: 1M triangles simulated as 127,589): the cost of a finely meshed curved
    surface; and the wavy plane again with solver.boundary_update = "when_moved" (boundary models
    kept while particles stay near).
Each case reports ms per step and per 1/60 s frame, particle-steps per second, descent iterations
and the process's peak resident memory so far (cases run from small to large, so it is the
largest case's). The paper's claim is the triangles group: a boundary integral over the mesh, not
particles sampled on it, so the cost barely grows with the triangle count.
"""

from __future__ import annotations

import json
import resource
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import trimesh

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from meniscus.solids import grid_plane

SCENES = Path(__file__).resolve().parents[1] / "scenes"
PARTICLE_COUNTS = (1_000, 10_000, 100_000, 1_000_000)
TRIANGLE_COUNTS = (1_000, 10_000, 100_000, 1_000_000)


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


def time_steps(sim: Simulation, steps: int, warmup: int) -> dict:
    for _ in range(warmup):
        sim.step()
    before = sim.descent_report()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    sim.x.numpy()  # waits for a GPU to finish
    seconds = (time.perf_counter() - t0) / steps
    after = sim.descent_report()
    return {
        "particles": sim.count, "triangles": sim.solids.triangle_count,
        "device_triangles": sim.solids.device_triangles, "device": sim.device,
        "threads": sim.launch.threads, "steps": steps,
        "ms_per_step": round(seconds * 1e3, 2), "ms_per_frame": round(seconds * 1e3 * sim.steps_per_frame, 1),
        "particle_steps_per_second": round(sim.count / seconds),
        "iterations_per_step": round((after["iterations"] - before["iterations"]) / steps, 2),
        "peak_rss_mib": round(peak_rss_mib(), 1),
        "graphs": sim.graphs.report(),  # whether the timed steps were replayed graphs
    }


def resting_block(particles: int, settings: list[str]) -> Scene:
    """About `particles` particles as a cube of water at rest in a closed tank of 12 triangles."""
    d0 = 0.005
    side = round(particles ** (1.0 / 3.0)) * d0
    return Scene.from_dict({
        "simulation": {"gravity": [0.0, 0.0, -9.81]},
        "fluid": [{"shape": "box", "center": [0.0, 0.0, side / 2], "size": [side, side, side]}],
        "solid": [{"shape": "box", "size": [side + 2 * d0, side + 2 * d0, 2 * side], "translation": [0.0, 0.0, side],
                   "container": True}],
    }, overrides=settings)


SURFACES = ("flat", "jittered", "wavy")


def droplet_over_plane(triangles: int, surface: str, settings: list[str], folder: Path) -> Scene:
    """The droplet scene over a plane of about `triangles` triangles (a mesh file in `folder`),
    `surface` one of SURFACES (see the module's docstring)."""
    segments = max(1, round((triangles / 2) ** 0.5))
    plane = grid_plane(0.3, 0.3, segments)
    d0 = 0.005
    if surface == "jittered":
        rng = np.random.default_rng(0)
        plane.vertices[:, 2] += rng.uniform(-1e-4 * d0, 1e-4 * d0, len(plane.vertices))
    elif surface == "wavy":
        x, y = plane.vertices[:, 0], plane.vertices[:, 1]
        plane.vertices[:, 2] += d0 * np.sin(2 * np.pi * x / (20 * d0)) * np.sin(2 * np.pi * y / (20 * d0))
    path = folder / f"plane_{segments}_{surface}.ply"
    trimesh.Trimesh(plane.vertices, plane.faces, process=False).export(path)
    scene = Scene.load(SCENES / "droplet.toml", settings)
    data = scene.resolved_dict()
    data["solid"] = [{"name": "plane", "mesh": str(path), "adhesion": data["solid"][0]["adhesion"]}]
    return Scene.from_dict(data, base_dir=folder)


def drops_on_face(settings: list[str], update: str | int) -> Scene:
    """scenes/teardrops.toml with 6 drops of 6 mm radius (about 5,400 particles) 1 mm off the skin."""
    from meniscus.face import head_landmarks

    scene = Scene.load(SCENES / "teardrops.toml", [*settings, f"solver.boundary_update={json.dumps(update)}"])
    data = scene.resolved_dict()
    radius = 0.006
    data["fluid"] = [{"shape": "sphere", "radius": radius, "center": [float(c) for c in p + (radius + 0.001) * n]}
                     for p, n in head_landmarks().values()]
    data["emitter"] = []
    return Scene.from_dict(data)


def cases(settings: list[str], max_particles: int, max_triangles: int, steps: int) -> Iterator[tuple[str, Callable[[], dict]]]:
    """Every case, by name, with what measures it; `settings` (device, graphs) apply to every scene."""
    yield "droplet", lambda: time_steps(Simulation(Scene.load(SCENES / "droplet.toml", settings)), steps, warmup=17)
    for update in ("every_iteration", 4, "every_step", "when_moved"):
        yield f"teardrops {update}", lambda u=update: time_steps(Simulation(drops_on_face(settings, u)), steps, warmup=5)
    for n in (c for c in PARTICLE_COUNTS if c <= max_particles):
        yield f"particles {n}", lambda n=n: time_steps(Simulation(resting_block(n, settings)), steps, warmup=2)
    folder = Path(tempfile.mkdtemp(prefix="meniscus-bench-"))
    kept = [*settings, 'solver.boundary_update="when_moved"']
    for surface, extra, label in [*((s, settings, s) for s in SURFACES), ("wavy", kept, "wavy when_moved")]:
        for t in (c for c in TRIANGLE_COUNTS if c <= max_triangles):
            yield f"triangles {t} {label}", lambda t=t, s=surface, e=extra: time_steps(
                Simulation(droplet_over_plane(t, s, e, folder)), steps, warmup=17)


def run(device: str = "cpu", max_particles: int = 100_000, max_triangles: int = 1_000_000, steps: int = 5,
        only: str | None = None, report: Callable[[dict], None] = print, graph: str = "auto",
        settings: tuple[str, ...] = ()) -> list[dict]:
    """Every case (or those whose name starts with `only`), with `settings` (KEY=VALUE as `meniscus
    run --set`) applied to every scene after the device and graph mode."""
    rows = []
    settings = [f'simulation.device="{device}"', f'simulation.graph="{graph}"', *settings]
    for name, measure in cases(settings, max_particles, max_triangles, steps):
        if only is not None and not name.startswith(only):
            continue
        row = {"case": name, **measure()}
        report(row)
        rows.append(row)
    return rows
