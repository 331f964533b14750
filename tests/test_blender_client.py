"""Blender as a client of the USD export: a real run's meniscus.usdc imported by Blender itself,
headless (the `bpy` package, Blender as a Python module), and read back at two frames.

bpy is not a dependency: its wheels are built for one Python version each (bpy 4.5 for 3.11), weigh
about 800 MB and pin their own numpy, so it lives in a venv of its own. The test finds that venv's
python in MENISCUS_BPY_PYTHON, or at .venv-bpy/bin/python (`make blender` makes it), and is
skipped, saying so, when neither is there."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from meniscus.io.ply import columns, read_mesh, read_particles
from tests.helpers import SMALL_SCENE, meniscus

REPO = Path(__file__).resolve().parent.parent
PROBE = Path(__file__).resolve().parent / "clients" / "blender_import.py"
FRAMES = 3


def _bpy_python() -> str:
    given = os.environ.get("MENISCUS_BPY_PYTHON")
    python = Path(given) if given else REPO / ".venv-bpy" / "bin" / "python"
    if not python.is_file():
        if given:
            pytest.fail(f"MENISCUS_BPY_PYTHON={given}: no such file")
        pytest.skip(f"no Blender Python: {python} is not there (make blender, or MENISCUS_BPY_PYTHON=...)")
    if not given:  # a venv found by its path may be something else; one named by hand must work
        if subprocess.run([str(python), "-c", "import bpy"], capture_output=True, timeout=120).returncode:
            pytest.skip(f"{python} cannot import bpy")
    return str(python)


@pytest.fixture(scope="module")
def blender(tmp_path_factory) -> tuple[Path, dict]:
    """A cube of liquid falling onto a floor that tracks its wetness, exported to USD and imported
    into Blender; Blender's view of it at the first and last frames."""
    python = _bpy_python()
    folder = tmp_path_factory.mktemp("blender")
    scene = folder / "scene.toml"
    scene.write_text(SMALL_SCENE.replace("frames = 2", f"frames = {FRAMES}") + "wetness = true\n")
    out = folder / "run"
    res = meniscus("run", str(scene), "--out", str(out), "--format", "usd")
    assert res.returncode == 0, res.stderr
    report = folder / "blender.json"
    res = subprocess.run([python, str(PROBE), str(out / "meniscus.usdc"), str(report), "0", str(FRAMES)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return out, json.loads(report.read_text())


def test_blender_makes_a_point_cloud_and_a_mesh(blender):
    out, report = blender
    assert report["result"] == ["FINISHED"]
    particles, floor = report["objects"]["particles"], report["objects"]["floor"]
    assert particles["type"] == "POINTCLOUD" and floor["type"] == "MESH"
    # animated through a Mesh Sequence Cache modifier that reads the stage at each frame
    assert particles["modifiers"] == floor["modifiers"] == ["MESH_SEQUENCE_CACHE"]
    assert {"position", "velocity", "density", "radius"} <= set(particles["attributes"])
    assert {"position", "wetness"} <= set(floor["attributes"])
    assert report["frame_range"] == [0, FRAMES]  # set_frame_range: the stage's start and end time codes


@pytest.mark.parametrize("frame", [0, FRAMES])
def test_blender_frame_n_is_the_runs_frame_n(blender, frame):
    """Blender's frame N reads time code N: the particles and the floor's wetness of the run's frame N."""
    out, report = blender
    seen = report["frames"][str(frame)]
    data = read_particles(out / "particles" / f"{frame:05d}.ply")
    np.testing.assert_allclose(np.array(seen["particles"]["position"]), columns(data), atol=1e-7)
    np.testing.assert_allclose(np.array(seen["particles"]["density"]), data["density"], rtol=1e-6)
    np.testing.assert_allclose(np.array(seen["particles"]["radius"]), 0.5 * 0.005, rtol=1e-6)  # d0 / 2
    vertices, _, fields = read_mesh(out / "solids" / "floor" / f"{frame:05d}.ply")
    np.testing.assert_allclose(np.array(seen["floor"]["position"]), vertices, atol=1e-7)
    np.testing.assert_allclose(np.array(seen["floor"]["wetness"]), fields["wetness"], atol=1e-7)


def test_blender_sees_the_liquid_fall_and_the_floor_get_wet(blender):
    _, report = blender
    first, last = (report["frames"][str(f)] for f in (0, FRAMES))
    drop = np.array(first["particles"]["position"])[:, 2].mean() - np.array(last["particles"]["position"])[:, 2].mean()
    assert drop > 1e-4  # metres: the cube has fallen, so the points Blender shows move with the frames
    assert max(first["floor"]["wetness"]) == 0.0 < max(last["floor"]["wetness"])


def test_blender_plays_at_its_own_frame_rate(blender):
    """Blender's importer takes the frame range from the stage but not its framesPerSecond: the scene keeps
    Blender's default, 24 fps, whatever the file says (README: set Frame Rate to the run's)."""
    _, report = blender
    assert report["fps"] == 24.0
