"""meniscus against SPlisHSPlasH 2.19 on the droplet, each run as its documentation and defaults suggest.

SPlisHSPlasH (pysplishsplash, a comparison tool and never a dependency of meniscus) runs in its own
interpreter: MENISCUS_SPLISHSPLASH_PYTHON or --splishsplash-python names it (default: this one),
e.g. a separate venv made with `python3 -m venv /opt/sphenv && /opt/sphenv/bin/pip install
pysplishsplash numpy`. Its import segfaults without libGLdispatch preloaded
(MENISCUS_GL_DISPATCH names another copy than /lib/x86_64-linux-gnu/libGLdispatch.so.0).

The drop is meniscus/scenes/droplet.toml's: 2196 particles of d0 = 5 mm, rest density 1000,
gravity [0, 0, -1], over the 0.3 m square plane of 2 triangles, 1 s simulated, 2 threads each.
SPlisHSPlasH's scene (documented_scene) names only what the drop needs and leaves the rest at
SPlisHSPlasH's own defaults, as read back from pysplishsplash 2.19 and as its doc/file_format.md
documents: DFSPH (simulationMethod 4), the CFL step left free (cflMethod 1, cflFactor 0.5, at
most cflMaxTimeStepSize 0.005 s, starting at timeStepSize 0.001), the standard viscosity at its
coefficient 0.01 (viscosityMethod 1, SPlisHSPlasH's default method, the one of its example
scenes), Akinci et al. 2013 surface tension at its coefficients 0.05 (surfaceTension) and 0.01
(surfaceTensionBoundary). Its default surfaceTensionMethod is 0 (none), which would drop the
cohesion and adhesion the droplet is about; of its models, Akinci 2013 is the one with a term for
the boundary (surfaceTensionBoundary). The plane is sampled into Akinci 2012 boundary particles
(boundaryHandlingMethod 0) at its default samplingMode (2.19 samples the plane into the 6,709
particles of regular triangle sampling, samplingMode 1; the docs give 0, Poisson disk, 8,960 here):
its default boundary handling, volume maps (2), takes the signed distance of a closed mesh, which
a plane is not. At these defaults SPlisHSPlasH does not keep the drop: by 0.1 s particles fly
off it, by 0.3 s some have passed through the plane, and by 1 s the fluid is NaN or scattered up
to 2 m (the stepping run reports the fluid's extent at the end, and whether it stayed finite). SPlisHSPlasH
fills a sphere of the drop's volume and place with its own particles, so the counts differ (both
are reported, and every ratio is also given per particle). Exports are off (their default).

Two ratios, meniscus over SPlisHSPlasH, from runs alternated round by round (A B, B A, ...):
- whole process: `python -m meniscus run droplet --out DIR --frames 60 --set simulation.threads=2`
  (frames, checkpoints and summary written, as a user gets them) against SPlisHSPlasH's own
  command-line simulator, `splash --no-gui --stopAt 1 SCENE`, each timed from launch to exit after
  one untimed launch each (warm kernel cache, warm boundary-sample cache), wall and CPU time;
- stepping only: each tool's time to advance the 1 s after its set-up, in a fresh process
  (meniscus: `Simulation.advance(60)` once a first Simulation has loaded the kernels; SPlisHSPlasH:
  `runSimulation()` after `initSimulation()`).

Run: .venv/bin/python -m benchmarks.vs_splishsplash [--rounds N] [--seconds S]
     [--splishsplash-python PATH] [--legacy] [--out FILE]
--legacy adds a secondary stepping-only line at the configuration this script used before (steps
held at 1 ms, surface tension 3, viscosity 0.001, no boundary adhesion): chosen to keep the drop a
cap, not SPlisHSPlasH's defaults, so not the figure to quote.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.processes import timed

ROOT = Path(__file__).resolve().parents[1]
# its import segfaults without this preloaded (DESIGN.md); MENISCUS_GL_DISPATCH names another copy
GL_DISPATCH = os.environ.get("MENISCUS_GL_DISPATCH", "/lib/x86_64-linux-gnu/libGLdispatch.so.0")
PLANE_OBJ = "v -0.15 -0.15 0\nv 0.15 -0.15 0\nv 0.15 0.15 0\nv -0.15 0.15 0\nf 1 2 3\nf 1 3 4\n"


def splishsplash_python() -> str:
    """The interpreter that has pysplishsplash: MENISCUS_SPLISHSPLASH_PYTHON, else this one."""
    return os.environ.get("MENISCUS_SPLISHSPLASH_PYTHON", sys.executable)


def splishsplash_env(threads: int) -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": str(threads), "LD_PRELOAD": GL_DISPATCH}


def drop_sphere(folder: Path, x: np.ndarray, spacing: float) -> Path:
    """A closed sphere of the drop's volume and centre (drop.obj), which SPlisHSPlasH fills itself."""
    import trimesh

    radius = (3.0 * len(x) / (4.0 * np.pi)) ** (1.0 / 3.0) * spacing
    path = folder / "drop.obj"
    trimesh.creation.icosphere(4, radius).apply_translation(x.mean(axis=0)).export(path)
    return path


def documented_scene(folder: Path, x: np.ndarray, scene, seconds: float) -> Path:
    """SPlisHSPlasH's scene for the droplet at its defaults (the module's docstring says which): only
    the drop, the plane, the gravity, the density, the methods and the exports are named."""
    drop = drop_sphere(folder, x, scene.spacing)
    (folder / "plane.obj").write_text(PLANE_OBJ)
    sim = scene.model.simulation
    config = {
        "Configuration": {
            "particleRadius": scene.spacing / 2, "simulationMethod": 4, "gravitation": list(sim.gravity),
            "stopAt": seconds, "boundaryHandlingMethod": 0, "enablePartioExport": False,
            "enableVTKExport": False, "enableRigidBodyExport": False, "enableStateExport": False,
        },
        "Materials": [{"id": "Fluid", "density0": sim.rest_density, "surfaceTensionMethod": 2, "viscosityMethod": 1}],
        "FluidModels": [{"id": "Fluid", "particleFile": str(drop)}],
        "RigidBodies": [{"geometryFile": str(folder / "plane.obj"), "isDynamic": False, "isWall": False}],
    }
    path = folder / "droplet_defaults.json"
    path.write_text(json.dumps(config, indent=1))
    return path


def splishsplash_scene(folder: Path, x: np.ndarray, scene, seconds: float, surface_tension: float = 0.2,
                       adhesion: float = 0.2, viscosity: float = 0.01, max_step: float = 0.005,
                       boundary: int = 0, plane=None, sampling: int = 1) -> Path:
    """A SPlisHSPlasH scene for the droplet with its coefficients chosen (the validation study's and the
    triangle benchmark's; not SPlisHSPlasH's defaults: documented_scene has those). boundary: its
    boundaryHandlingMethod, 0 Akinci 2012 boundary particles, 2 Bender 2019 volume maps; plane: the
    solid's mesh, by default the 0.3 m square of 2 triangles; sampling: its samplingMode for boundary
    particles, 1 regular triangle sampling, 0 Poisson disk; cflFactor 0.5, steps of at most max_step."""
    drop = drop_sphere(folder, x, scene.spacing)
    if plane is None:
        (folder / "plane.obj").write_text(PLANE_OBJ)
    else:
        plane.export(folder / "plane.obj")
    sim = scene.model.simulation
    config = {
        "Configuration": {
            "particleRadius": scene.spacing / 2, "simulationMethod": 4, "timeStepSize": 0.001, "cflMethod": 1,
            "cflFactor": 0.5, "cflMaxTimeStepSize": max_step, "gravitation": list(sim.gravity), "stopAt": seconds,
            "boundaryHandlingMethod": boundary, "enablePartioExport": False, "enableVTKExport": False,
            "enableRigidBodyExport": False, "enableStateExport": False, "dataExportFPS": 60,
        },
        "Materials": [{"id": "Fluid", "density0": sim.rest_density, "surfaceTensionMethod": 2,
                       "surfaceTension": surface_tension, "surfaceTensionBoundary": adhesion,
                       "viscosityMethod": 1, "viscosity": viscosity}],
        "FluidModels": [{"id": "Fluid", "particleFile": str(drop)}],
        "RigidBodies": [{"geometryFile": str(folder / "plane.obj"), "isDynamic": False, "isWall": False,
                         "samplingMode": sampling, "translation": [0, 0, 0], "rotationAxis": [1, 0, 0],
                         "rotationAngle": 0, "scale": [1, 1, 1]}],
    }
    path = folder / "droplet.json"
    path.write_text(json.dumps(config, indent=1))
    return path


# argv: scene file, output folder, then the simulated times at which to save the fluid's positions
# (positions_<time>.npy in the output folder; a time at or past stopAt saves the final state).
# Without a GUI, SPlisHSPlasH 2.19 leaves the surface tension's and the viscosity's coefficients at
# their defaults whatever the scene file says: the ones the scene names are set here.
SPLISHSPLASH_RUN = """
import json, sys, time
t_launch = time.perf_counter()
import numpy as np
import pysplishsplash as sph
base = sph.Exec.SimulatorBase()
t0 = time.perf_counter()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[2])
base.initSimulation()
sim = sph.Simulation.getCurrent()
fluid = sim.getFluidModel(0)
material = json.load(open(sys.argv[1]))["Materials"][0]
tension, viscosity = fluid.getSurfaceTensionBase(), fluid.getViscosityBase()
for model, key, value in ((tension, "SURFACE_TENSION", "surfaceTension"),
                          (tension, "SURFACE_TENSION_BOUNDARY", "surfaceTensionBoundary"),
                          (viscosity, "VISCOSITY_COEFFICIENT", "viscosity")):
    if value in material:
        model.setValueFloat(getattr(model, key), material[value])
used = {"surfaceTension": tension.getValueFloat(tension.SURFACE_TENSION) if tension else None,
        "surfaceTensionBoundary": tension.getValueFloat(tension.SURFACE_TENSION_BOUNDARY) if tension else None,
        "viscosity": viscosity.getValueFloat(viscosity.VISCOSITY_COEFFICIENT) if viscosity else None,
        "cflMethod": sim.getValueInt(sim.CFL_METHOD), "cflFactor": sim.getValueFloat(sim.CFL_FACTOR),
        "cflMaxTimeStepSize": sim.getValueFloat(sim.CFL_MAX_TIMESTEPSIZE),
        "simulationMethod": sim.getValueInt(sim.SIMULATION_METHOD),
        "boundaryHandlingMethod": sim.getValueInt(sim.BOUNDARY_HANDLING_METHOD)}
clock = sph.TimeManager.getCurrent()
pending = sorted(float(t) for t in sys.argv[3:])
saved = {}
step_ends = []
largest_step = [0.0]
def save_positions(final=False):
    if not final:
        step_ends.append(time.perf_counter())
        largest_step[0] = max(largest_step[0], clock.getTimeStepSize())
    while pending and (final or clock.getTime() >= pending[0]):
        x = np.array([fluid.getPosition(i) for i in range(fluid.numActiveParticles())])
        np.save(f"{sys.argv[2]}/positions_{pending[0]:g}.npy", x)
        saved[f"{pending.pop(0):g}"] = clock.getTime()
base.setTimeStepCB(save_positions)
t1 = time.perf_counter()
base.runSimulation()
t2 = time.perf_counter()
save_positions(final=True)
x = np.array([fluid.getPosition(i) for i in range(fluid.numActiveParticles())])
boundary = sim.getBoundaryModel(0)  # volume maps have no boundary particles
steps = np.diff(step_ends[2:])  # a step's wall time, from the third on
print(json.dumps({"import_s": t0 - t_launch, "setup_s": t1 - t0, "run_s": t2 - t1,
                  "particles": fluid.numActiveParticles(),
                  "first_step_s": step_ends[0] - t1 if step_ends else None, "steps": len(step_ends),
                  "ms_per_step": float(np.median(steps)) * 1e3 if len(steps) else None,
                  "largest_step_s": largest_step[0],
                  "boundary_particles": getattr(boundary, "numberOfParticles", lambda: 0)(),
                  "time": clock.getTime(), "saved": saved, "used": used,
                  "finite": bool(np.isfinite(x).all()), "z_range": [float(x[:, 2].min()), float(x[:, 2].max())],
                  "xy_radius": float(np.linalg.norm(x[:, :2] - x[:, :2].mean(axis=0), axis=1).max())}))
"""


def run_splishsplash(scene_file: Path, folder: Path, threads: int = 2, save_at: tuple[float, ...] = ()) -> dict:
    """SPlisHSPlasH's set-up and run of scene_file in a fresh process of splishsplash_python()."""
    res = subprocess.run([splishsplash_python(), "-c", SPLISHSPLASH_RUN, str(scene_file), str(folder / "out"),
                          *(f"{t:g}" for t in save_at)],
                         capture_output=True, text=True, env=splishsplash_env(threads), timeout=3600)
    lines = [line for line in res.stdout.splitlines() if line.startswith("{")]
    if res.returncode != 0 or not lines:
        raise RuntimeError(f"SPlisHSPlasH failed (exit {res.returncode}): {res.stderr[-2000:]}")
    return json.loads(lines[-1])


# meniscus's stepping-only run, in a fresh process: a first Simulation loads the kernels (from the
# cache), a second one is set up and timed over `frames` frames. argv: threads, frames.
MENISCUS_STEP = """
import json, sys, time
from meniscus.scene import Scene
from meniscus.simulation import Simulation
threads, frames = int(sys.argv[1]), int(sys.argv[2])
scene = Scene.load("droplet", ['simulation.device="cpu"', f"simulation.threads={threads}"])
Simulation(scene).step()
t0 = time.perf_counter()
sim = Simulation(scene)
t1 = time.perf_counter()
sim.advance(frames)
t2 = time.perf_counter()
d = sim.descent_report()
print(json.dumps({"setup_s": t1 - t0, "run_s": t2 - t1, "particles": sim.count, "time": sim.time,
                  "steps": d["steps"], "mean_iterations": d["mean_iterations"]}))
"""


def splash_command(scene_file: Path, out: Path, seconds: float) -> list[str]:
    """SPlisHSPlasH's own command-line simulator, headless: `splash` beside its interpreter."""
    python = Path(splishsplash_python())
    splash = python.parent / "splash"
    head = [str(splash)] if splash.exists() else [str(python), "-m", "pySPlisHSPlasH.scripts.simulator"]
    return [*head, "--no-gui", "--no-initial-pause", "--stopAt", f"{seconds:g}", "--output-dir", str(out), str(scene_file)]


def meniscus_command(out: Path, frames: int, threads: int) -> list[str]:
    return [sys.executable, "-m", "meniscus", "run", "droplet", "--out", str(out), "--frames", str(frames),
            "--set", f"simulation.threads={threads}"]


def meniscus_env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def spread(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "rounds": [round(v, 4) for v in values]}


def main(rounds: int = 3, seconds: float = 1.0, threads: int = 2, legacy: bool = False) -> dict:
    from meniscus.scene import Scene
    from meniscus.simulation import Simulation

    scene = Scene.load("droplet", ['simulation.device="cpu"'])
    frames = round(seconds * scene.model.simulation.frame_rate)
    x0 = Simulation(scene).positions()
    rows: dict[str, list] = {"whole": [], "step": [], "legacy": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "sph").mkdir()
        scene_file = documented_scene(tmp / "sph", x0, scene, seconds)
        if legacy:
            (tmp / "legacy").mkdir()
            legacy_file = splishsplash_scene(tmp / "legacy", x0, scene, seconds, surface_tension=3.0, adhesion=0.0,
                                             viscosity=0.001, max_step=0.001)
        menv, senv = meniscus_env(), splishsplash_env(threads)
        # untimed: the kernel cache and SPlisHSPlasH's boundary-sample cache warm, the files in the page cache
        timed(meniscus_command(tmp / "m_warm", 1, threads), menv)
        timed(splash_command(scene_file, tmp / "s_out", 0.01), senv)
        for r in range(rounds):
            def whole_m():
                wall, cpu, _ = timed(meniscus_command(tmp / f"m{r}", frames, threads), menv)
                summary = json.loads((tmp / f"m{r}" / "summary.json").read_text())
                return {"wall_s": wall, "cpu_s": cpu, "particles": summary["particles"], "steps": summary["steps"]}

            def whole_s():
                wall, cpu, _ = timed(splash_command(scene_file, tmp / "s_out", seconds), senv)
                return {"wall_s": wall, "cpu_s": cpu}

            def step_m():
                _, _, out = timed([sys.executable, "-c", MENISCUS_STEP, str(threads), str(frames)], menv)
                return json.loads(out.strip().splitlines()[-1])

            def step_s(file=scene_file, folder="s_step"):
                (tmp / folder).mkdir(exist_ok=True)
                return run_splishsplash(file, tmp / folder, threads)

            pairs = [(whole_m, whole_s), (step_m, step_s)]
            done = {}
            for name, (a, b) in zip(("whole", "step"), pairs):
                order = (a, b) if r % 2 == 0 else (b, a)
                results = {f: f() for f in order}
                done[name] = (results[a], results[b])
            (wm, ws), (sm, ss) = done["whole"], done["step"]
            nm, ns = sm["particles"], ss["particles"]
            rows["whole"].append({"wall": wm["wall_s"] / ws["wall_s"], "cpu": wm["cpu_s"] / ws["cpu_s"],
                                  "wall_per_particle": (wm["wall_s"] / nm) / (ws["wall_s"] / ns),
                                  "meniscus": wm, "splishsplash": ws, "load_average": os.getloadavg()[0]})
            rows["step"].append({"wall": sm["run_s"] / ss["run_s"],
                                 "wall_per_particle": (sm["run_s"] / nm) / (ss["run_s"] / ns),
                                 "meniscus": sm, "splishsplash": ss})
            if legacy:
                if r % 2 == 0:
                    lm = step_m()
                    ls = step_s(legacy_file, "l_step")
                else:
                    ls = step_s(legacy_file, "l_step")
                    lm = step_m()
                rows["legacy"].append({"wall": lm["run_s"] / ls["run_s"],
                                       "wall_per_particle": (lm["run_s"] / lm["particles"]) / (ls["run_s"] / ls["particles"]),
                                       "meniscus": lm, "splishsplash": ls})
            print(f"round {r + 1}/{rounds}: whole process {rows['whole'][-1]['wall']:.3f} "
                  f"(per particle {rows['whole'][-1]['wall_per_particle']:.3f}), stepping "
                  f"{rows['step'][-1]['wall']:.3f} (per particle {rows['step'][-1]['wall_per_particle']:.3f})",
                  file=sys.stderr, flush=True)
    result = {"simulated_seconds": seconds, "threads": threads, "rounds": rounds,
              "particles": {"meniscus": rows["step"][0]["meniscus"]["particles"],
                            "splishsplash": rows["step"][0]["splishsplash"]["particles"],
                            "splishsplash_boundary": rows["step"][0]["splishsplash"]["boundary_particles"]},
              "splishsplash_settings": rows["step"][0]["splishsplash"]["used"],
              "ratios (meniscus / SPlisHSPlasH)": {
                  "whole process, wall": spread([row["wall"] for row in rows["whole"]]),
                  "whole process, wall per particle": spread([row["wall_per_particle"] for row in rows["whole"]]),
                  "whole process, CPU": spread([row["cpu"] for row in rows["whole"]]),
                  "stepping, wall": spread([row["wall"] for row in rows["step"]]),
                  "stepping, wall per particle": spread([row["wall_per_particle"] for row in rows["step"]])},
              "runs": rows}
    if legacy:
        result["ratios (meniscus / SPlisHSPlasH)"]["legacy configuration (1 ms steps, tension 3), stepping per particle"] = \
            spread([row["wall_per_particle"] for row in rows["legacy"]])
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated time (default 1)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--splishsplash-python", help="interpreter with pysplishsplash (MENISCUS_SPLISHSPLASH_PYTHON)")
    parser.add_argument("--legacy", action="store_true", help="also the old configuration, as a secondary line")
    parser.add_argument("--out", type=Path, help="also write the result as JSON here")
    args = parser.parse_args()
    if args.splishsplash_python:
        os.environ["MENISCUS_SPLISHSPLASH_PYTHON"] = args.splishsplash_python
    report = main(args.rounds, args.seconds, args.threads, args.legacy)
    text = json.dumps(report, indent=1)
    if args.out:
        args.out.write_text(text)
    print(json.dumps({k: v for k, v in report.items() if k != "runs"}, indent=1))
