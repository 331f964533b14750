"""`meniscus bench`: the benchmark suite, how fast a step is and how its cost grows with particles
and with triangles; with `--against TREE`, the same cases in another checkout, alternated in one run.

The cases, each timed over a few steps after warm-up steps (kernel loading and the first
neighbour lists excluded):
  - droplet: the built-in droplet scene as shipped (2196 particles, a 2-triangle plane);
  - teardrops: the built-in teardrops scene's face (67,280 triangles) with about 5,400 particles on it as
    six drops of 6 mm radius resting 1 mm off the eyes, cheeks, chin and nose (instead of its
    emitters, which start from none), with solver.boundary_update exact ("every_iteration"),
    every 4 iterations, "every_step" and "when_moved" (the scene's own);
  - particles: a block of water resting in a 12-triangle tank, 1k to 1M particles;
  - triangles: the droplet's 2196 particles over a 0.3 m plane of 1k to 1M triangles: flat,
    jittered by 1e-4 d0 out of plane (no two triangles coplanar, yet flat within the default
    solid.flat_tolerance of 1e-3 d0, so simulated as the plane's outline), and wavy,
    z = d0 sin(2 pi x / 20 d0) sin(2 pi y / 20 d0), curved everywhere (radius of curvature down to
    10 d0, so the finer meshes are simplified only as far as the tolerance allows); and the wavy
    plane again with solver.boundary_update = "when_moved".
Each case reports ms per step and per 1/60 s frame, particle-steps per second, descent iterations
per step and the process's peak resident memory so far (cases run from small to large, so it is
the largest case's).

The cases use the public API only (Scene.load with `--set` overrides, Simulation(scene, device=,
threads=), step, positions, count, descent_report), so that `--against` can run this file's cases
in a checkout of another commit: each tree gets a worker process (PYTHONPATH set to the tree, its
own scenes: meniscus/scenes/, or scenes/ in a checkout from before they were package data), and
the two step the same case in alternating blocks, in the order A B B A A B ..., so that a machine
whose speed drifts slows both alike. The ratio is the other tree's total time over this tree's.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

THIS_TREE = Path(__file__).resolve().parents[1]  # the folder holding this meniscus package (a checkout, site-packages)
SCENES = THIS_TREE / "meniscus" / "scenes"  # the built-in scenes (meniscus.scene.BUILT_IN_SCENES)
PARTICLE_COUNTS = (1_000, 10_000, 100_000, 1_000_000)
TRIANGLE_COUNTS = (1_000, 10_000, 100_000, 1_000_000)
SURFACES = ("flat", "jittered", "wavy")
TEARDROPS_UPDATES = ("every_iteration", 4, "every_step", "when_moved")
FACE_TRIANGLES = 67_280  # the built-in head, shape = "face"
D0 = 0.005  # the droplet's and the resting block's particle spacing
# meniscus.face.head_landmarks: a point on the skin and its outward normal, where the teardrops
# case rests its drops (fixed here so that the case stays the same across commits)
FACE_LANDMARKS = (
    ((0.01699999999999999, -0.0746661279787296, -0.008500000000000008),
     (0.25972991622475206, -0.9608643659727818, 0.09633296850822816)),
    ((-0.01699999999999999, -0.0746661279787296, -0.008500000000000008),
     (-0.25972991622475206, -0.9608643659727818, 0.09633296850822816)),
    ((0.042, -0.07814088904191875, -0.036), (0.5271208652066454, -0.8244122193712095, 0.20612638359810814)),
    ((-0.042, -0.07814088904191875, -0.036), (-0.5271208652066454, -0.8244122193712095, 0.20612638359810814)),
    ((0.0, -0.080799587238356, -0.10299999999945263), (-0.0, -0.9770868700414264, -0.21284089924788624)),
    ((0.0, -0.11081738569863879, -0.05047), (-0.0, -0.9999919890983288, -0.004002716473584362)),
)


def default_threads() -> int:
    """One thread per usable core, as a scene's simulation.threads = 0 means."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


def toml_value(value: object) -> str:
    """A number, string, list or inline table as TOML, for `--set` overrides and scene files."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML form for {value!r}")


# --- the scenes of the cases: Scene.load with overrides, as `meniscus run --set` ------------------

def droplet(scenes: Path, settings: list[str]):
    from meniscus.scene import Scene

    return Scene.load(scenes / "droplet.toml", settings)


def drops_on_face(scenes: Path, settings: list[str], update: str | int):
    """The teardrops scene with 6 drops of 6 mm radius (about 5,400 particles) 1 mm off the skin."""
    from meniscus.scene import Scene

    radius = 0.006
    drops = [{"shape": "sphere", "radius": radius,
              "center": [float(c) for c in np.array(p) + (radius + 0.001) * np.array(n)]} for p, n in FACE_LANDMARKS]
    return Scene.load(scenes / "teardrops.toml", [*settings, f"solver.boundary_update={toml_value(update)}",
                                                   f"fluid={toml_value(drops)}", "emitter=[]"])


def resting_block(particles: int, settings: list[str], folder: Path):
    """About `particles` particles as a cube of water at rest in a closed tank of 12 triangles."""
    from meniscus.scene import Scene

    side = round(particles ** (1.0 / 3.0)) * D0
    path = folder / f"block_{particles}.toml"
    path.write_text(
        "[simulation]\ngravity = [0.0, 0.0, -9.81]\n\n"
        f"[[fluid]]\nshape = \"box\"\ncenter = {toml_value([0.0, 0.0, side / 2])}\nsize = {toml_value([side] * 3)}\n\n"
        f"[[solid]]\nshape = \"box\"\nsize = {toml_value([side + 2 * D0, side + 2 * D0, 2 * side])}\n"
        f"translation = {toml_value([0.0, 0.0, side])}\ncontainer = true\n")
    return Scene.load(path, settings)


def plane_segments(triangles: int) -> int:
    """Quads along each side of the plane of about `triangles` triangles (two per quad)."""
    return max(1, round((triangles / 2) ** 0.5))


def plane_mesh(triangles: int, surface: str) -> tuple[np.ndarray, np.ndarray]:
    """The 0.3 m square in z = 0 cut into about `triangles` triangles, `surface` one of SURFACES."""
    segments = plane_segments(triangles)
    xs = np.linspace(-0.15, 0.15, segments + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    vertices = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    i, j = np.meshgrid(np.arange(segments), np.arange(segments), indexing="ij")
    v00 = (i * (segments + 1) + j).ravel()
    v10, v01, v11 = v00 + segments + 1, v00 + 1, v00 + segments + 2
    faces = np.concatenate([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
    if surface == "jittered":
        rng = np.random.default_rng(0)
        vertices[:, 2] += rng.uniform(-1e-4 * D0, 1e-4 * D0, len(vertices))
    elif surface == "wavy":
        x, y = vertices[:, 0], vertices[:, 1]
        vertices[:, 2] += D0 * np.sin(2 * np.pi * x / (20 * D0)) * np.sin(2 * np.pi * y / (20 * D0))
    elif surface != "flat":
        raise ValueError(f"surface: expected one of {SURFACES}, got {surface!r}")
    return vertices, faces


def droplet_over_plane(triangles: int, surface: str, settings: list[str], folder: Path, scenes: Path = SCENES):
    """The droplet scene over `plane_mesh(triangles, surface)`, written as a mesh file in `folder`."""
    import trimesh

    from meniscus.scene import Scene

    vertices, faces = plane_mesh(triangles, surface)
    path = folder / f"plane_{len(faces)}_{surface}.ply"
    if not path.exists():
        trimesh.Trimesh(vertices, faces, process=False).export(path)
    adhesion = tomllib.loads((scenes / "droplet.toml").read_text())["solid"][0]["adhesion"]
    solid = [{"name": "plane", "mesh": str(path), "adhesion": adhesion}]
    return Scene.load(scenes / "droplet.toml", [*settings, f"solid={toml_value(solid)}"])


@dataclass
class Case:
    name: str
    scene: Callable[[Path, list[str], Path], object]  # (scenes folder, settings, scratch folder) -> Scene
    triangles: int  # of the solids as given
    warmup: int  # steps before the timed ones


def cases(max_particles: int = 1_000_000, max_triangles: int = 1_000_000) -> Iterator[Case]:
    """Every case, smallest first within each group."""
    yield Case("droplet", lambda s, st, f: droplet(s, st), 2, 17)
    for update in TEARDROPS_UPDATES:
        yield Case(f"teardrops {update}", lambda s, st, f, u=update: drops_on_face(s, st, u), FACE_TRIANGLES, 5)
    for n in (c for c in PARTICLE_COUNTS if c <= max_particles):
        yield Case(f"particles {n}", lambda s, st, f, n=n: resting_block(n, st, f), 12, 2)
    kept = ['solver.boundary_update="when_moved"']
    for surface, extra, label in [*((s, [], s) for s in SURFACES), ("wavy", kept, "wavy when_moved")]:
        for t in (c for c in TRIANGLE_COUNTS if c <= max_triangles):
            yield Case(f"triangles {t} {label}", lambda s, st, f, t=t, sf=surface, e=extra: droplet_over_plane(
                t, sf, [*st, *e], f, s), 2 * plane_segments(t) ** 2, 17)


def select(all_cases: Iterator[Case], only: str | None) -> list[Case]:
    """The cases whose name starts with one of `only`'s comma-separated prefixes (every case if None)."""
    prefixes = None if only is None else [p.strip() for p in only.split(",") if p.strip()]
    return [c for c in all_cases if prefixes is None or any(c.name.startswith(p) for p in prefixes)]


def time_steps(sim, steps: int, warmup: int, steps_per_frame: int | None = None) -> dict:
    """ms per step over `steps` steps after `warmup` steps, and what goes with it."""
    for _ in range(warmup):
        sim.step()
    sim.positions()  # waits for a GPU to finish the warm-up
    before = sim.descent_report()["iterations"]
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    sim.positions()  # waits for a GPU to finish
    seconds = (time.perf_counter() - t0) / steps
    row = {"particles": sim.count, "steps": steps, "ms_per_step": round(seconds * 1e3, 2)}
    if steps_per_frame is not None:
        row["ms_per_frame"] = round(seconds * 1e3 * steps_per_frame, 1)
    row.update(particle_steps_per_second=round(sim.count / seconds),
               iterations_per_step=round((sim.descent_report()["iterations"] - before) / steps, 2),
               peak_rss_mib=round(peak_rss_mib(), 1))
    return row


def scene_settings(graph: str, settings: Sequence[str]) -> list[str]:
    return [f'simulation.graph="{graph}"', *settings]


def run(device: str = "cpu", max_particles: int = 100_000, max_triangles: int = 1_000_000, steps: int = 5,
        only: str | None = None, report: Callable[[dict], None] = print, graph: str = "auto",
        settings: tuple[str, ...] = (), threads: int | None = None) -> list[dict]:
    """Every case (or those `select` picks by `only`), with `settings` (KEY=VALUE as `meniscus run
    --set`) applied to every scene after the graph mode; each row is also passed to `report`."""
    from meniscus.simulation import Simulation

    threads = threads or default_threads()
    rows = []
    with tempfile.TemporaryDirectory(prefix="meniscus-bench-") as folder:
        for case in select(cases(max_particles, max_triangles), only):
            scene = case.scene(SCENES, scene_settings(graph, settings), Path(folder))
            sim = Simulation(scene, device=device, threads=threads)
            row = {"case": case.name, "device": device, "threads": threads, "triangles": case.triangles,
                   **time_steps(sim, steps, case.warmup, scene.substeps)}
            report(row)
            rows.append(row)
            del sim
    return rows


# --- two trees alternated in one run ------------------------------------------------------------

MARK = "@bench "  # starts the worker's protocol lines; anything else on its stdout (Warp's banner) is passed over


def worker(spec: dict) -> None:
    """One case in this process, stepped in blocks on request: reads "STEPS" lines from stdin and
    answers each with a MARK line {"seconds", "iterations"}; first a MARK line describing the case."""
    from meniscus.simulation import Simulation

    case = next(c for c in cases() if c.name == spec["case"])
    with tempfile.TemporaryDirectory(prefix="meniscus-bench-") as folder:
        scene = case.scene(Path(spec["scenes"]), scene_settings(spec["graph"], spec["settings"]), Path(folder))
        sim = Simulation(scene, device=spec["device"], threads=spec["threads"])
        for _ in range(case.warmup):
            sim.step()
        sim.positions()
        print(MARK + json.dumps({"particles": sim.count, "steps_per_frame": scene.substeps}), flush=True)
        for line in sys.stdin:
            steps = int(line)
            before = sim.descent_report()["iterations"]
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            sim.positions()
            seconds = time.perf_counter() - t0
            print(MARK + json.dumps({"seconds": seconds, "iterations": sim.descent_report()["iterations"] - before}),
                  flush=True)


# Runs `worker` from this file (not from the tree's own meniscus/bench.py, which an older commit may
# lack), with `meniscus` imported from the tree that PYTHONPATH names.
BOOT = ("import importlib.util, json, sys; spec = importlib.util.spec_from_file_location('meniscus_bench_suite', "
        "sys.argv[1]); m = importlib.util.module_from_spec(spec); sys.modules[spec.name] = m; "
        "spec.loader.exec_module(m); m.worker(json.loads(sys.argv[2]))")


class BenchError(RuntimeError):
    """A tree could not run a case (its message is one line)."""


class Worker:
    """A case stepped in a process of its own, with `meniscus` from `tree`."""

    def __init__(self, tree: Path, spec: dict) -> None:
        self.tree = tree
        self.case = spec["case"]
        env = {**os.environ, "PYTHONPATH": str(tree)}
        self.errors = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen(
            [sys.executable, "-c", BOOT, str(Path(__file__).resolve()), json.dumps({**spec, "scenes": str(scenes_of(tree))})],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.errors, text=True, cwd=tree, env=env)
        self.info = self._answer()

    def _answer(self) -> dict:
        for line in self.process.stdout:
            if line.startswith(MARK):
                return json.loads(line[len(MARK):])
        self.process.wait()
        self.errors.seek(0)
        lines = [x for x in self.errors.read().splitlines() if x.strip()]
        raise BenchError(f"{self.tree}: case {self.case!r} failed there ({lines[-1].strip() if lines else 'no message'})")

    def run(self, steps: int) -> tuple[float, int]:
        """Seconds and descent iterations of `steps` more steps."""
        try:
            self.process.stdin.write(f"{steps}\n")
            self.process.stdin.flush()
        except BrokenPipeError:
            pass  # the answer reports why
        answer = self._answer()
        return answer["seconds"], answer["iterations"]

    def close(self) -> None:
        if self.process.stdin and not self.process.stdin.closed:
            try:
                self.process.stdin.close()
            except BrokenPipeError:
                pass
        try:
            self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.errors.close()


def alternate(workers: dict[str, Worker], rounds: int, steps: int) -> dict[str, list[tuple[float, int]]]:
    """Each round runs `steps` steps in every worker, in the order given on even rounds and reversed
    on odd ones (A B, B A, A B, ...: a speed that drifts linearly over two rounds costs both alike)."""
    names = list(workers)
    blocks: dict[str, list[tuple[float, int]]] = {name: [] for name in names}
    for r in range(rounds):
        for name in (names if r % 2 == 0 else names[::-1]):
            blocks[name].append(workers[name].run(steps))
    return blocks


def ratio_summary(this: list[tuple[float, int]], other: list[tuple[float, int]], steps: int) -> dict:
    """Two trees' blocks (seconds, iterations) compared: each one's ms and iterations per step, the
    ratio other / this of their total times, and the least and largest ratio of one round's blocks."""
    if not this or len(this) != len(other):
        raise ValueError("expected the same number (at least one) of blocks from both trees")
    per_round = [o[0] / t[0] for t, o in zip(this, other)]
    n = len(this) * steps
    return {
        "rounds": len(this), "steps_per_round": steps,
        "this_ms_per_step": round(sum(t[0] for t in this) / n * 1e3, 3),
        "other_ms_per_step": round(sum(o[0] for o in other) / n * 1e3, 3),
        "this_iterations_per_step": round(sum(t[1] for t in this) / n, 2),
        "other_iterations_per_step": round(sum(o[1] for o in other) / n, 2),
        "ratio": round(sum(o[0] for o in other) / sum(t[0] for t in this), 4),
        "round_ratio_min": round(min(per_round), 4), "round_ratio_max": round(max(per_round), 4),
    }


def compare(other: Path, device: str = "cpu", max_particles: int = 100_000, max_triangles: int = 1_000_000,
            steps: int = 5, only: str | None = None, report: Callable[[dict], None] = print, graph: str = "auto",
            settings: tuple[str, ...] = (), threads: int | None = None, rounds: int = 6,
            this: Path = THIS_TREE) -> list[dict]:
    """Every selected case in this tree and in `other`, alternated in blocks of `steps` steps over
    `rounds` rounds (ratio_summary's fields, per case)."""
    threads = threads or default_threads()
    rows = []
    for case in select(cases(max_particles, max_triangles), only):
        spec = {"case": case.name, "device": device, "threads": threads, "graph": graph, "settings": list(settings)}
        workers: dict[str, Worker] = {}
        try:
            for name, tree in (("this", this), ("other", other)):  # one after the other: both may compile kernels
                workers[name] = Worker(tree, spec)
            blocks = alternate(workers, rounds, steps)
        finally:
            for w in workers.values():
                w.close()
        row = {"case": case.name, "this": str(this), "other": str(other), "device": device, "threads": threads,
               "particles": workers["this"].info["particles"], "other_particles": workers["other"].info["particles"],
               **ratio_summary(blocks["this"], blocks["other"], steps)}
        report(row)
        rows.append(row)
    return rows


def scenes_of(tree: Path) -> Path:
    """A checkout's scene folder: meniscus/scenes/ (package data), or scenes/ in older commits."""
    return tree / "meniscus" / "scenes" if (tree / "meniscus" / "scenes").is_dir() else tree / "scenes"


def check_tree(path: Path) -> Path:
    """`path` resolved, if it holds a meniscus package and its scenes (else BenchError)."""
    tree = path.expanduser().resolve()
    if not (tree / "meniscus" / "__init__.py").is_file() or not scenes_of(tree).is_dir():
        raise BenchError(f"--against {path}: expected a checkout of meniscus (meniscus/__init__.py and "
                         "meniscus/scenes/ or scenes/)")
    return tree
