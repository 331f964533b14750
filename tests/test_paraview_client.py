"""ParaView as a client of the VTK export: ParaView's own Python (pvpython) opens the .pvd series and
the .vtp files as File > Open does, and what it reads is checked against the PLY frames.

pvpython comes with ParaView (Debian: apt-get install python3-paraview, about 1.3 GB), not from PyPI,
so it is not a dependency: the test finds it in MENISCUS_PVPYTHON or on the PATH and is skipped,
saying so, when it is absent. tests/test_export.py reads the same files with vtk's XML readers,
the ones ParaView's PVD reader uses for each piece."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from meniscus.io.export import export_run
from meniscus.io.ply import columns, read_mesh, read_particles
from tests.helpers import SMALL_SCENE, meniscus
from tests.test_export import COUNTS, RATE, run_dir  # noqa: F401  (run_dir: a fixture)

PROBE = Path(__file__).resolve().parent / "clients" / "paraview_read.py"


def _pvpython() -> str:
    given = os.environ.get("MENISCUS_PVPYTHON")
    if given:
        if not Path(given).is_file():
            pytest.fail(f"MENISCUS_PVPYTHON={given}: no such file")
        return given
    found = shutil.which("pvpython")
    if found is None:
        pytest.skip("no ParaView: pvpython is not on the PATH (apt-get install python3-paraview, or MENISCUS_PVPYTHON=...)")
    return found


def _paraview(folder: Path, files: list[Path]) -> dict:
    """What ParaView reads from each file, keyed by the file's path relative to `folder`."""
    out = folder / "paraview.json"
    res = subprocess.run([_pvpython(), "--force-offscreen-rendering", str(PROBE), str(out), *map(str, files)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "ERROR" not in res.stdout + res.stderr, res.stdout + res.stderr  # ParaView's readers log their complaints
    return {str(Path(path).relative_to(folder)): read for path, read in json.loads(out.read_text()).items()}


def _check_particles(read: dict, run: Path, frames: list[int]):
    assert read["reader"] == "PVDReader"
    assert read["times"] == pytest.approx([f / RATE for f in frames])  # ParaView's time axis: seconds
    for frame, step in zip(frames, read["steps"]):
        data = read_particles(run / "particles" / f"{frame:05d}.ply")
        assert len(step["points"]) == len(data["x"])  # the count of each frame, also when it changes or is 0
        if len(data["x"]):
            np.testing.assert_array_equal(np.array(step["points"], np.float32), columns(data))
        assert sorted(step["arrays"]) == ["density", "velocity"]
        np.testing.assert_array_equal(np.array(step["arrays"]["density"], np.float32), data["density"])
        np.testing.assert_array_equal(np.array(step["arrays"]["velocity"], np.float32).reshape(-1, 3),
                                      columns(data, ("vx", "vy", "vz")))


def _check_solid(step: dict, ply: Path):
    vertices, faces, fields = read_mesh(ply)
    np.testing.assert_array_equal(np.array(step["points"], np.float32), vertices)
    np.testing.assert_array_equal(np.array(step["triangles"]), faces)
    assert sorted(step["arrays"]) == sorted(fields)
    for name, values in fields.items():
        np.testing.assert_array_equal(np.array(step["arrays"][name], np.float32), values)


def test_paraview_reads_changing_counts_and_a_moving_wet_solid(run_dir: Path):  # noqa: F811
    """27, 5 and 0 particles over three frames; a static floor; a cup that moves and gets wet."""
    export_run(run_dir, ["vtk"])
    vtk = run_dir / "vtk"
    read = _paraview(vtk, [vtk / "particles.pvd", vtk / "solids" / "cup.pvd", vtk / "solids" / "floor.vtp"])
    _check_particles(read["particles.pvd"], run_dir, list(range(len(COUNTS))))
    cup = read["solids/cup.pvd"]
    assert cup["reader"] == "PVDReader" and cup["times"] == pytest.approx([f / RATE for f in range(len(COUNTS))])
    for frame, step in enumerate(cup["steps"]):
        _check_solid(step, run_dir / "solids" / "cup" / f"{frame:05d}.ply")
    floor = read["solids/floor.vtp"]
    assert floor["reader"] == "XMLPolyDataReader" and len(floor["steps"]) == 1
    _check_solid(floor["steps"][0], run_dir / "solids" / "floor.ply")


def test_paraview_reads_a_run(tmp_path: Path):
    """`meniscus run --format vtk` on a cube of liquid falling onto a floor that tracks its wetness."""
    _pvpython()  # skipped before the run when there is no ParaView
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL_SCENE + "wetness = true\n")
    run = tmp_path / "run"
    res = meniscus("run", str(scene), "--out", str(run), "--format", "vtk", "--set", f"simulation.frame_rate={RATE}")
    assert res.returncode == 0, res.stderr
    vtk = run / "vtk"
    read = _paraview(vtk, [vtk / "particles.pvd", vtk / "solids" / "floor.pvd"])
    _check_particles(read["particles.pvd"], run, [0, 1, 2])
    floor = read["solids/floor.pvd"]
    assert len(floor["steps"]) == 3 and max(floor["steps"][2]["arrays"]["wetness"]) > 0.0
    for frame, step in enumerate(floor["steps"]):
        _check_solid(step, run / "solids" / "floor" / f"{frame:05d}.ply")
