"""Wall time per simulated second: meniscus against SPlisHSPlasH 2.19 on the same droplet, same machine.

SPlisHSPlasH (pysplishsplash, a comparison tool, never a dependency of meniscus) runs DFSPH with
Akinci et al. 2013 surface tension (no boundary adhesion: with it, its boundary particles end in
NaN) on Akinci 2012 boundary particles sampled on the same 2-triangle plane; its drop is a sphere of the same volume and place as meniscus's 2196
initial particles of scenes/droplet.toml, filled by SPlisHSPlasH with particles of radius d0/2, with
the same gravity and 2 OpenMP threads. meniscus runs the scene as
shipped on 2 threads. Each is timed over the same simulated time after its set-up.
Run: .venv/bin/python benchmarks/vs_splishsplash.py [seconds] [KEY=VALUE ...]   (needs `pip install pysplishsplash`;
KEY=VALUE as `meniscus run --set`, for meniscus's side)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from meniscus.scene import Scene
from meniscus.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
# its import segfaults without this preloaded (DESIGN.md); MENISCUS_GL_DISPATCH names another copy
GL_DISPATCH = os.environ.get("MENISCUS_GL_DISPATCH", "/lib/x86_64-linux-gnu/libGLdispatch.so.0")


def splishsplash_scene(folder: Path, x: np.ndarray, scene: Scene, seconds: float, surface_tension: float = 0.2,
                       adhesion: float = 0.2, viscosity: float = 0.01, max_step: float = 0.005,
                       boundary: int = 0, plane: trimesh.Trimesh | None = None, sampling: int = 1) -> Path:
    """SPlisHSPlasH's scene file for the droplet, with its particle and plane files (boundary: its
    boundaryHandlingMethod, 0 Akinci 2012 boundary particles, 2 Bender 2019 volume maps; plane: the
    solid's mesh, by default the 0.3 m square of 2 triangles; sampling: its samplingMode for boundary
    particles, 1 regular triangle sampling (its default), 0 Poisson disk)."""
    # a closed sphere of the drop's volume, which SPlisHSPlasH fills with its own lattice
    centre = x.mean(axis=0)
    radius = (3.0 * len(x) / (4.0 * np.pi)) ** (1.0 / 3.0) * scene.spacing
    trimesh.creation.icosphere(4, radius).apply_translation(centre).export(folder / "drop.obj")
    if plane is None:
        (folder / "plane.obj").write_text("v -0.15 -0.15 0\nv 0.15 -0.15 0\nv 0.15 0.15 0\nv -0.15 0.15 0\nf 1 2 3\nf 1 3 4\n")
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
        "FluidModels": [{"id": "Fluid", "particleFile": str(folder / "drop.obj")}],
        "RigidBodies": [{"geometryFile": str(folder / "plane.obj"), "isDynamic": False, "isWall": False,
                         "samplingMode": sampling, "translation": [0, 0, 0], "rotationAxis": [1, 0, 0],
                         "rotationAngle": 0, "scale": [1, 1, 1]}],
    }
    path = folder / "droplet.json"
    path.write_text(json.dumps(config, indent=1))
    return path


# argv: scene file, output folder, then the simulated times at which to save the fluid's positions
# (positions_<time>.npy in the output folder; a time at or past stopAt saves the final state)
SPLISHSPLASH_RUN = """
import json, sys, time
import numpy as np
import pysplishsplash as sph
base = sph.Exec.SimulatorBase()
t0 = time.perf_counter()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[2])
base.initSimulation()
sim = sph.Simulation.getCurrent()
fluid = sim.getFluidModel(0)
# without a GUI, SPlisHSPlasH leaves surface tension and viscosity at their defaults: set the scene's
material = json.load(open(sys.argv[1]))["Materials"][0]
tension, viscosity = fluid.getSurfaceTensionBase(), fluid.getViscosityBase()
tension.setValueFloat(tension.SURFACE_TENSION, material["surfaceTension"])
tension.setValueFloat(tension.SURFACE_TENSION_BOUNDARY, material["surfaceTensionBoundary"])
viscosity.setValueFloat(viscosity.VISCOSITY_COEFFICIENT, material["viscosity"])
clock = sph.TimeManager.getCurrent()
pending = sorted(float(t) for t in sys.argv[3:])
saved = {}
step_ends = []
def save_positions(final=False):
    if not final:
        step_ends.append(time.perf_counter())
    while pending and (final or clock.getTime() >= pending[0]):
        x = np.array([fluid.getPosition(i) for i in range(fluid.numActiveParticles())])
        np.save(f"{sys.argv[2]}/positions_{pending[0]:g}.npy", x)
        saved[f"{pending.pop(0):g}"] = clock.getTime()
base.setTimeStepCB(save_positions)
t1 = time.perf_counter()
base.runSimulation()
t2 = time.perf_counter()
save_positions(final=True)
boundary = sim.getBoundaryModel(0)  # volume maps have no boundary particles
steps = np.diff(step_ends[2:])  # a step's wall time, from the third on
print(json.dumps({"setup_s": t1 - t0, "run_s": t2 - t1, "particles": fluid.numActiveParticles(),
                  "first_step_s": step_ends[0] - t1 if step_ends else None, "steps": len(step_ends),
                  "ms_per_step": float(np.median(steps)) * 1e3 if len(steps) else None,
                  "boundary_particles": getattr(boundary, "numberOfParticles", lambda: 0)(),
                  "time": clock.getTime(), "saved": saved}))
"""


def run_splishsplash(scene_file: Path, folder: Path, threads: int = 2, save_at: tuple[float, ...] = ()) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "LD_PRELOAD": GL_DISPATCH}
    res = subprocess.run([sys.executable, "-c", SPLISHSPLASH_RUN, str(scene_file), str(folder / "out"),
                          *(f"{t:g}" for t in save_at)],
                         capture_output=True, text=True, env=env, timeout=3600)
    lines = [line for line in res.stdout.splitlines() if line.startswith("{")]
    if res.returncode != 0 or not lines:
        raise RuntimeError(f"SPlisHSPlasH failed (exit {res.returncode}): {res.stderr[-2000:]}")
    return json.loads(lines[-1])


def main(seconds: float = 0.5, settings: tuple[str, ...] = ()) -> dict:
    scene = Scene.load(ROOT / "scenes" / "droplet.toml", ['simulation.device="cpu"', "simulation.threads=2", *settings])
    Simulation(scene).step()  # loads (or compiles) the kernels, which SPlisHSPlasH's set-up also leaves out
    t0 = time.perf_counter()
    sim = Simulation(scene)
    setup = time.perf_counter() - t0
    frames = round(seconds * scene.model.simulation.frame_rate)
    with tempfile.TemporaryDirectory() as tmp:
        # the stable set-up of validation/vs_splishsplash_angles.py: a drop that stays a cap (tension 3),
        # no boundary adhesion (with Akinci boundary particles any adhesion > 0 ended in NaN), 1 ms steps
        setup_file = splishsplash_scene(Path(tmp), sim.positions(), scene, seconds, surface_tension=3.0, adhesion=0.0,
                                        viscosity=0.001, max_step=0.001)
        theirs = run_splishsplash(setup_file, Path(tmp))
    t0 = time.perf_counter()
    sim.advance(frames)
    ours = {"setup_s": setup, "run_s": time.perf_counter() - t0, "particles": sim.count, "time": sim.time,
            "triangles": sim.solids.triangle_count}
    return {"simulated_seconds": seconds, "settings": list(settings), "meniscus": ours, "splishsplash": theirs,
            "wall_per_simulated_second": {"meniscus": ours["run_s"] / ours["time"],
                                          "splishsplash": theirs["run_s"] / theirs["time"]},
            "ratio_meniscus_to_splishsplash": (ours["run_s"] / ours["time"]) / (theirs["run_s"] / theirs["time"])}


if __name__ == "__main__":
    numbers = [float(a) for a in sys.argv[1:] if "=" not in a]
    print(json.dumps(main(*numbers[:1], settings=tuple(a for a in sys.argv[1:] if "=" in a)), indent=1))
