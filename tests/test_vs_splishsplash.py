"""benchmarks/vs_splishsplash.py: the SPlisHSPlasH scene leaves SPlisHSPlasH's own defaults alone, and
the commands are the ones a user runs. SPlisHSPlasH is a comparison tool, not a dependency: the one
check that runs it is skipped where MENISCUS_SPLISHSPLASH_PYTHON (or this interpreter) lacks it."""

from __future__ import annotations

import json
import subprocess

import pytest

from benchmarks import vs_splishsplash as vs
from meniscus.scene import Scene
from meniscus.simulation import Simulation


@pytest.fixture(scope="module")
def droplet():
    scene = Scene.load("droplet", ['simulation.device="cpu"'])
    return scene, Simulation(scene).positions()


def test_scene_names_only_the_drop_and_the_methods(tmp_path, droplet):
    scene, x0 = droplet
    config = json.loads(vs.documented_scene(tmp_path, x0, scene, 1.0).read_text())
    conf, material = config["Configuration"], config["Materials"][0]
    # the time step, the CFL rule and the coefficients are SPlisHSPlasH's own
    for key in ("timeStepSize", "cflMethod", "cflFactor", "cflMaxTimeStepSize", "cflMinTimeStepSize"):
        assert key not in conf
    for key in ("surfaceTension", "surfaceTensionBoundary", "viscosity"):
        assert key not in material
    assert "samplingMode" not in config["RigidBodies"][0]
    assert conf["simulationMethod"] == 4 and material["surfaceTensionMethod"] == 2 and material["viscosityMethod"] == 1
    assert conf["gravitation"] == list(scene.model.simulation.gravity) and conf["stopAt"] == 1.0
    assert conf["particleRadius"] == scene.spacing / 2 and material["density0"] == scene.model.simulation.rest_density
    assert not any(conf[k] for k in ("enablePartioExport", "enableVTKExport", "enableRigidBodyExport", "enableStateExport"))
    assert (tmp_path / "plane.obj").read_text().count("\nf ") == 2


def test_commands(tmp_path, monkeypatch):
    monkeypatch.setenv("MENISCUS_SPLISHSPLASH_PYTHON", str(tmp_path / "bin" / "python"))
    (tmp_path / "bin").mkdir()
    assert vs.splash_command(tmp_path / "s.json", tmp_path, 1.0)[1:4] == ["-m", "pySPlisHSPlasH.scripts.simulator", "--no-gui"]
    (tmp_path / "bin" / "splash").touch()
    command = vs.splash_command(tmp_path / "s.json", tmp_path, 1.0)
    assert command[0] == str(tmp_path / "bin" / "splash") and command[command.index("--stopAt") + 1] == "1"
    command = vs.meniscus_command(tmp_path, 60, 2)
    assert command[1:5] == ["-m", "meniscus", "run", "droplet"] and "simulation.threads=2" in command
    assert command[command.index("--frames") + 1] == "60"


def has_splishsplash() -> bool:
    try:
        done = subprocess.run([vs.splishsplash_python(), "-c", "import pysplishsplash"], env=vs.splishsplash_env(1),
                              capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def test_splishsplash_runs_at_its_defaults(tmp_path, droplet):
    if not has_splishsplash():
        pytest.skip("pysplishsplash not found (set MENISCUS_SPLISHSPLASH_PYTHON)")
    scene, x0 = droplet
    info = vs.run_splishsplash(vs.documented_scene(tmp_path, x0, scene, 0.01), tmp_path, threads=1)
    used = info["used"]
    assert used["simulationMethod"] == 4 and used["cflMethod"] == 1 and used["boundaryHandlingMethod"] == 0
    assert used["surfaceTension"] == pytest.approx(0.05) and used["viscosity"] == pytest.approx(0.01)
    assert info["time"] >= 0.01 and info["particles"] > 2000 and info["boundary_particles"] > 0
