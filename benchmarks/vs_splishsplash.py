"""Wall time per simulated second: meniscus against SPlisHSPlasH 2.19 on the same droplet, same machine.

SPlisHSPlasH (pysplishsplash, a comparison tool, never a dependency of meniscus) runs DFSPH with
Akinci et al. 2013 surface tension and adhesion on Akinci 2012 boundary particles sampled on the
same 2-triangle plane; its drop is a sphere of the same volume and place as meniscus's 2196
initial particles of scenes/droplet.toml, filled by SPlisHSPlasH with particles of radius d0/2, with
the same gravity and 2 OpenMP threads. meniscus runs the scene as
shipped on 2 threads. Each is timed over the same simulated time after its set-up.
Run: .venv/bin/python benchmarks/vs_splishsplash.py [seconds]   (needs `pip install pysplishsplash`)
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
GL_DISPATCH = "/lib/x86_64-linux-gnu/libGLdispatch.so.0"  # its import segfaults without it (DESIGN.md)


def splishsplash_scene(folder: Path, x: np.ndarray, scene: Scene, seconds: float) -> Path:
    """SPlisHSPlasH's scene file for the droplet, with its particle and plane files."""
    # a closed sphere of the drop's volume, which SPlisHSPlasH fills with its own lattice
    centre = x.mean(axis=0)
    radius = (3.0 * len(x) / (4.0 * np.pi)) ** (1.0 / 3.0) * scene.spacing
    trimesh.creation.icosphere(4, radius).apply_translation(centre).export(folder / "drop.obj")
    (folder / "plane.obj").write_text("v -0.15 -0.15 0\nv 0.15 -0.15 0\nv 0.15 0.15 0\nv -0.15 0.15 0\nf 1 2 3\nf 1 3 4\n")
    sim = scene.model.simulation
    config = {
        "Configuration": {
            "particleRadius": scene.spacing / 2, "simulationMethod": 4, "timeStepSize": 0.001, "cflMethod": 1,
            "cflFactor": 0.5, "cflMaxTimeStepSize": 0.005, "gravitation": list(sim.gravity), "stopAt": seconds,
            "boundaryHandlingMethod": 0, "enablePartioExport": False, "enableVTKExport": False,
            "enableRigidBodyExport": False, "enableStateExport": False, "dataExportFPS": 60,
        },
        "Materials": [{"id": "Fluid", "density0": sim.rest_density, "surfaceTensionMethod": 2, "surfaceTension": 0.2,
                       "surfaceTensionBoundary": 0.2, "viscosityMethod": 1, "viscosity": 0.01}],
        "FluidModels": [{"id": "Fluid", "particleFile": str(folder / "drop.obj")}],
        "RigidBodies": [{"geometryFile": str(folder / "plane.obj"), "isDynamic": False, "isWall": False,
                         "translation": [0, 0, 0], "rotationAxis": [1, 0, 0], "rotationAngle": 0, "scale": [1, 1, 1]}],
    }
    path = folder / "droplet.json"
    path.write_text(json.dumps(config, indent=1))
    return path


SPLISHSPLASH_RUN = """
import json, sys, time
import pysplishsplash as sph
base = sph.Exec.SimulatorBase()
t0 = time.perf_counter()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[2])
base.initSimulation()
t1 = time.perf_counter()
base.runSimulation()
t2 = time.perf_counter()
sim = sph.Simulation.getCurrent()
fluid = sim.getFluidModel(0)
boundary = sim.getBoundaryModel(0)
print(json.dumps({"setup_s": t1 - t0, "run_s": t2 - t1, "particles": fluid.numActiveParticles(),
                  "boundary_particles": boundary.numberOfParticles(),
                  "time": sph.TimeManager.getCurrent().getTime()}))
"""


def run_splishsplash(scene_file: Path, folder: Path) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "2", "LD_PRELOAD": GL_DISPATCH}
    res = subprocess.run([sys.executable, "-c", SPLISHSPLASH_RUN, str(scene_file), str(folder / "out")],
                         capture_output=True, text=True, env=env, timeout=3600)
    lines = [line for line in res.stdout.splitlines() if line.startswith("{")]
    if res.returncode != 0 or not lines:
        raise RuntimeError(f"SPlisHSPlasH failed (exit {res.returncode}): {res.stderr[-2000:]}")
    return json.loads(lines[-1])


def main(seconds: float = 0.5) -> dict:
    scene = Scene.load(ROOT / "scenes" / "droplet.toml", ['simulation.device="cpu"', "simulation.threads=2"])
    t0 = time.perf_counter()
    sim = Simulation(scene)
    setup = time.perf_counter() - t0
    frames = round(seconds * scene.model.simulation.frame_rate)
    with tempfile.TemporaryDirectory() as tmp:
        theirs = run_splishsplash(splishsplash_scene(Path(tmp), sim.positions(), scene, seconds), Path(tmp))
    t0 = time.perf_counter()
    sim.advance(frames)
    ours = {"setup_s": setup, "run_s": time.perf_counter() - t0, "particles": sim.count, "time": sim.time,
            "triangles": sim.solids.triangle_count}
    return {"simulated_seconds": seconds, "meniscus": ours, "splishsplash": theirs,
            "wall_per_simulated_second": {"meniscus": ours["run_s"] / ours["time"],
                                          "splishsplash": theirs["run_s"] / theirs["time"]},
            "ratio_meniscus_to_splishsplash": (ours["run_s"] / ours["time"]) / (theirs["run_s"] / theirs["time"])}


if __name__ == "__main__":
    print(json.dumps(main(*(float(a) for a in sys.argv[1:2])), indent=1))
