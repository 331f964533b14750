"""The CLI contract: outputs of `run`, overrides, and one-line errors with exit code 2 on bad input."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from meniscus.io.ply import read_particles
from tests.helpers import SMALL_SCENE, meniscus

@pytest.fixture()
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(SMALL_SCENE)
    return path


def test_run_writes_the_contracted_outputs(scene: Path, tmp_path: Path):
    out = tmp_path / "out"
    res = meniscus("run", str(scene), "--out", str(out), "--set", "simulation.frames=3", "--set", "solver.viscosity=0.05")
    assert res.returncode == 0, res.stderr
    assert "Warp" not in res.stdout + res.stderr  # no library banner or module-load lines
    frames = sorted((out / "particles").glob("*.ply"))
    assert [f.name for f in frames] == ["00000.ply", "00001.ply", "00002.ply", "00003.ply"]
    data = read_particles(frames[-1])
    assert list(data) == ["x", "y", "z", "vx", "vy", "vz", "density"]
    assert len(data["x"]) == 64 and np.all(np.isfinite(data["density"]))
    summary = json.loads((out / "summary.json").read_text())
    for key in ("particles", "frames", "frame_dt", "steps", "device", "version", "seconds_per_frame",
                "max_density_error", "min_distance_to_solids", "neighbor_overflow"):
        assert key in summary
    assert summary["frames"] == 3 and len(summary["seconds_per_frame"]) == 3 and summary["device"] == "cpu"
    assert summary["graphs"]["replays"] > 0 and summary["graphs"]["failure"] is None  # 64 particles: one thread anyway
    floor = trimesh.load(out / "solids" / "floor.ply")
    assert len(floor.faces) == 2
    resolved = (out / "scene.toml").read_text()
    assert "viscosity = 0.05" in resolved and "particle_spacing = 0.005" in resolved


BAD_SCENES = {
    "missing key": (SMALL_SCENE.replace('size = [0.02, 0.02, 0.02]\n', ''), "fluid[0]", "size"),
    "misspelt key": (SMALL_SCENE.replace("frames = 2", "frame = 2"), "simulation.frame", "did you mean 'frames'"),
    "wrong type": (SMALL_SCENE.replace("frames = 2", 'frames = "two"'), "simulation.frames", "integer"),
    "negative spacing": (SMALL_SCENE.replace("[simulation]", "[simulation]\nparticle_spacing = -0.005"),
                         "simulation.particle_spacing", "greater than 0"),
    "unknown device": (SMALL_SCENE.replace('device = "cpu"', 'device = "tpu"'), "simulation.device", "expected"),
    "broken toml": (SMALL_SCENE.replace("frames = 2", "frames = = 2"), "not valid TOML", "line"),
    "missing mesh file": (SMALL_SCENE.replace('shape = "plane"', 'mesh = "nothere.obj"'), "solid[0].mesh", "not found"),
    "contact angle without cohesion": (SMALL_SCENE + "contact_angle = 90.0\n", "solid[0].contact_angle", "cohesion"),
    "contact angle out of range": (SMALL_SCENE + "contact_angle = 180.0\n", "solid[0].contact_angle", "less than 180"),
    "adhesion and contact angle": (SMALL_SCENE + "adhesion = 0.1\ncontact_angle = 90.0\n", "solid[0]", "not both"),
    "flat tolerance too large": (SMALL_SCENE + "flat_tolerance = 0.5\n", "solid[0].flat_tolerance", "less than or equal to 0.1"),
}


@pytest.mark.parametrize("case", list(BAD_SCENES))
def test_bad_scene_is_one_line_exit_2_and_output_untouched(case: str, tmp_path: Path):
    text, where, what = BAD_SCENES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    (out / "particles").mkdir(parents=True)
    (out / "particles" / "00000.ply").write_bytes(b"precious")
    res = meniscus("run", str(path), "--out", str(out))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert str(path) in lines[0] and where in lines[0] and what in lines[0], lines[0]
    assert "Traceback" not in res.stderr
    assert (out / "particles" / "00000.ply").read_bytes() == b"precious"
    assert sorted(p.name for p in out.rglob("*")) == ["00000.ply", "particles"]


def _write_obj(path: Path, vertices, faces) -> None:
    lines = [f"v {a} {b} {c}" for a, b, c in vertices] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("case", ["nan vertex", "huge coordinates", "garbage file"])
def test_bad_mesh_is_refused(case: str, scene: Path, tmp_path: Path):
    mesh = tmp_path / "bad.obj"
    if case == "nan vertex":
        _write_obj(mesh, [(0, 0, 0), (1, 0, 0), ("nan", 1, 0)], [(0, 1, 2)])
    elif case == "huge coordinates":
        _write_obj(mesh, [(0, 0, 0), (1e6, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    else:
        mesh = tmp_path / "bad.stl"
        mesh.write_bytes(b"\x00\x01garbage" * 3)
    scene.write_text(SMALL_SCENE.replace('shape = "plane"\nsize = [0.1, 0.1]', f'mesh = "{mesh.name}"'))
    res = meniscus("run", str(scene), "--out", str(tmp_path / "o"))
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "solid[0]" in res.stderr, res.stderr
    assert not (tmp_path / "o").exists()


def test_a_repaired_mesh_warns_in_one_line_and_runs(scene: Path, tmp_path: Path):
    mesh = tmp_path / "plate.obj"  # a plate of two triangles, one of them given twice, plus a zero-area one
    _write_obj(mesh, [(-0.1, -0.1, 0), (0.1, -0.1, 0), (0.1, 0.1, 0), (-0.1, 0.1, 0), (0.0, -0.1, 0)],
               [(0, 1, 2), (0, 2, 3), (2, 0, 1), (0, 4, 1)])
    scene.write_text(SMALL_SCENE.replace('shape = "plane"\nsize = [0.1, 0.1]', f'mesh = "{mesh.name}"'))
    res = meniscus("run", str(scene), "--out", str(tmp_path / "o"), "--frames", "1")
    assert res.returncode == 0, res.stderr
    warnings = [line for line in res.stderr.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 2 and "zero-area" in warnings[0] and "duplicate" in warnings[1]
    assert "Traceback" not in res.stderr and "mesh_repair.py" not in res.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["warnings"] == [w[len("warning: "):] for w in warnings] and summary["triangles"] == 2


def test_unknown_device_option(scene: Path, tmp_path: Path):
    res = meniscus("run", str(scene), "--out", str(tmp_path / "o"), "--device", "cuda")
    assert res.returncode == 2 and "cuda" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_help_lists_commands():
    res = meniscus("--help")
    assert res.returncode == 0 and "run" in res.stdout


def test_bench_reports_each_case(tmp_path: Path):
    out = tmp_path / "bench.json"
    res = meniscus("bench", "--only", "particles", "--max-particles", "1000", "--steps", "1", "--graph", "on",
                   "--out", str(out))
    assert res.returncode == 0, res.stderr
    rows = json.loads(out.read_text())
    assert [r["case"] for r in rows] == ["particles 1000"] and "ms/step" in res.stdout
    for key in ("ms_per_step", "ms_per_frame", "particle_steps_per_second", "peak_rss_mib", "iterations_per_step"):
        assert rows[0][key] > 0
    assert rows[0]["particles"] == 1000 and rows[0]["triangles"] == 12


def test_version_and_python_dash_m():
    import subprocess
    import sys

    from meniscus import __version__

    res = subprocess.run([sys.executable, "-m", "meniscus", "--version"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout == f"meniscus {__version__}\n"
    assert meniscus("--version").stdout == f"meniscus {__version__}\n"


def test_progress_goes_to_stderr_and_stdout_holds_the_result(scene: Path, tmp_path: Path):
    res = meniscus("run", str(scene), "--out", str(tmp_path / "out"), "--frames", "1")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("wrote 1 frame of 64 particles to ") and res.stdout.count("\n") == 1
    assert "frame 1/1" in res.stderr


def test_option_errors_name_the_option_not_the_scene(scene: Path, tmp_path: Path):
    res = meniscus("run", str(scene), "--out", str(tmp_path / "out"), "--device", "gpu")
    assert res.returncode == 2 and res.stderr == "error: --device: expected 'cpu', 'cuda', 'cuda:N' or 'auto', got 'gpu'\n"
    assert meniscus("run", str(scene), "--out", str(tmp_path / "out"), "--frames", "1").returncode == 0
    res = meniscus("render", str(tmp_path / "out"), "--set", "fovv=3")
    assert res.returncode == 2 and res.stderr == "error: --set fovv: the [render] table has no key 'fovv' (did you mean 'fov'?)\n"
    assert "[render]" in meniscus("render", "--help").stdout


@pytest.mark.parametrize("override, message", [
    ("simulation.frames=-1", "--set simulation.frames: Input should be greater than or equal to 0 (got -1)"),
    ("simulation.framez=3", "--set simulation.framez: unknown key (did you mean 'frames'?)"),
    ("simulation.gravity=[0.0, -9.8]", "--set simulation.gravity: expected 3 numbers (got [0.0, -9.8])"),
    ("render.liquid_color=[1.0, 1.0, 1.0, 1.0]", "--set render.liquid_color: expected 3 numbers (got [1.0, 1.0, 1.0, 1.0])"),
])
def test_a_bad_set_value_is_blamed_on_the_option_not_the_scene_file(scene: Path, override: str, message: str):
    from meniscus.scene import Scene, SceneError

    with pytest.raises(SceneError) as caught:
        Scene.load(scene, [override])
    assert str(caught.value) == message


def test_a_list_of_the_wrong_length_in_the_file_is_blamed_on_the_file(scene: Path, tmp_path: Path):
    from meniscus.scene import Scene, SceneError

    scene.write_text(SMALL_SCENE.replace("[simulation]\n", "[simulation]\ngravity = [0.0, -9.8]\n"))
    with pytest.raises(SceneError) as caught:
        Scene.load(scene, ["simulation.frames=1"])  # another key's --set does not take the blame
    assert str(caught.value) == f"{scene}: simulation.gravity: expected 3 numbers (got [0.0, -9.8])"
    res = meniscus("run", str(scene), "--out", str(tmp_path / "out"))
    assert res.returncode == 2 and res.stderr == f"error: {scene}: simulation.gravity: expected 3 numbers (got [0.0, -9.8])\n"


def test_bench_device_error_names_the_option():
    res = meniscus("bench", "--device", "gpu", "--only", "droplet")
    assert res.returncode == 2 and res.stderr == "error: --device: expected 'cpu', 'cuda', 'cuda:N' or 'auto', got 'gpu'\n"
