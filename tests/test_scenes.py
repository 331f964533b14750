"""The shipped scenes: each loads as it is; the teardrops scene's tears start on the face."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import warp as wp

from meniscus.scene import BUILT_IN_SCENES, Scene, built_in_scenes
from meniscus.seeding import inside_closed_mesh
from meniscus.simulation import Simulation, _distance_to_mesh
from tests.helpers import SMALL_SCENE

SCENES = sorted(BUILT_IN_SCENES.glob("*.toml"))


def test_the_required_scenes_are_shipped():
    assert {"droplet", "teardrops", "cube_to_sphere"} <= {p.stem for p in SCENES}


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_shipped_scene_loads(path):
    Scene.load(path)


def test_teardrops_emits_at_the_eyes_outside_the_skin_and_the_tears_stay_out_of_the_head():
    sim = Simulation(Scene.load(BUILT_IN_SCENES / "teardrops.toml"))
    face = sim.solids.solids[0]
    assert len(face.faces) >= 60_000 and face.closed
    centres = np.array([n.center for n in sim.sources.nozzles])
    gaps = wp.zeros(len(centres), dtype=float)
    wp.launch(_distance_to_mesh, len(centres), [wp.array(centres, dtype=wp.vec3), sim.solids.mesh.id, 0.1, gaps])
    assert np.all((gaps.numpy() > 1.5e-3) & (gaps.numpy() < 3e-3))
    assert not inside_closed_mesh(face.vertices, face.faces, centres).any()
    assert all(n.normal[2] < -0.9 for n in sim.sources.nozzles)  # pointing down the face
    sim.advance(3)
    x = sim.positions()
    assert len(x) > 0 and not inside_closed_mesh(face.vertices, face.faces, x).any()
    assert sim.wet.per_solid()["face"].max() > 0.0  # the first tears touch the skin


# --- built-in scenes by name ------------------------------------------------------------------


def _command(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    """The command line in a fresh process started in `cwd`, far from any checkout's scenes."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "meniscus", *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd, env=env)


def test_a_built_in_scene_runs_by_name_from_any_folder(tmp_path: Path):
    res = _command(tmp_path, "run", "droplet", "--out", "d", "--frames", "1", "--device", "cpu",
                   "--set", "fluid[0].particles=100")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("wrote 1 frame of ") and (tmp_path / "d" / "particles" / "00001.ply").is_file()
    resolved = tomllib.loads((tmp_path / "d" / "scene.toml").read_text())
    shipped = tomllib.loads((BUILT_IN_SCENES / "droplet.toml").read_text())
    assert resolved["solid"][0]["adhesion"] == shipped["solid"][0]["adhesion"]  # the droplet, not some other scene


def test_a_file_that_exists_wins_over_a_name(tmp_path: Path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "droplet").write_text(SMALL_SCENE)
    scene = Scene.load("droplet")
    assert scene.source == "droplet" and scene.model.fluid[0].shape == "box"
    assert Scene.load("dam_break").source == str(BUILT_IN_SCENES / "dam_break.toml")
    (tmp_path / "teardrops").mkdir()  # e.g. the output folder of an earlier `meniscus run teardrops --out teardrops`
    assert Scene.load("teardrops", check_files=False).source == str(BUILT_IN_SCENES / "teardrops.toml")


def test_scenes_lists_every_built_in_scene_with_its_description(tmp_path: Path):
    res = _command(tmp_path, "scenes")
    assert res.returncode == 0, res.stderr
    rows = [line.split(None, 1) for line in res.stdout.splitlines()]
    assert [name for name, _ in rows] == sorted(built_in_scenes()) == sorted(p.stem for p in SCENES)
    described = dict(rows)
    assert described["droplet"] == "Paper Fig. 2 set-up: a droplet of 2196 particles settles on a plane made of 2 triangles."
    assert all(text.endswith(".") and len(text) > 30 for text in described.values())
    res = _command(tmp_path, "scenes", "teardrops")
    assert res.returncode == 0 and res.stdout == (BUILT_IN_SCENES / "teardrops.toml").read_text()


@pytest.mark.parametrize("args", [("run", "dropplet", "--out", "o"), ("scenes", "dropplet")])
def test_an_unknown_name_is_one_line_listing_the_names(tmp_path: Path, args):
    res = _command(tmp_path, *args)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: dropplet: ") and "did you mean 'droplet'?" in lines[0]
    assert all(name in lines[0] for name in built_in_scenes())
    assert not (tmp_path / "o").exists()


def test_the_wheel_ships_the_scenes():
    """package-data names every scene file (a wheel holds only what it names)."""
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["meniscus"]
    package = BUILT_IN_SCENES.parent
    shipped = {p for pattern in patterns for p in package.glob(pattern)}
    assert SCENES and set(SCENES) <= shipped
