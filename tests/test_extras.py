"""A command whose extra is not installed says so in one line, names the extra, and exits with 2.

The extra's package is made unimportable by a None in sys.modules, as Python does for a module
that is absent; nothing is uninstalled."""

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from meniscus.cli import app
from meniscus.extras import EXTRAS, MissingExtra, require
from tests.helpers import SMALL_SCENE


def _invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def _one_line(result, extra: str, asked: str) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.output
    assert lines[0].startswith(f"error: meniscus {asked}: needs the {extra} extra (")
    assert lines[0].endswith(f" is not installed): pip install 'meniscus[{extra}]'")
    return lines[0]


@pytest.fixture()
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(SMALL_SCENE)
    return path


def test_render_without_mitsuba(monkeypatch, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "mitsuba", None)
    line = _one_line(_invoke("render", str(tmp_path)), "render", "render")
    assert "(mitsuba is not installed)" in line


def test_render_without_the_surface_reconstruction(monkeypatch, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "pysplashsurf", None)
    assert "(pysplashsurf is not installed)" in _one_line(_invoke("render", str(tmp_path)), "render", "render")


def test_usd_format_is_refused_before_the_run(monkeypatch, scene: Path, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "pxr", None)
    out = tmp_path / "out"
    line = _one_line(_invoke("run", str(scene), "--out", str(out), "--format", "vtk", "--format", "usd"),
                     "usd", "run --format usd")
    assert "(pxr is not installed)" in line
    assert not out.exists()  # nothing simulated, nothing written
    _one_line(_invoke("export", str(tmp_path), "--format", "usd"), "usd", "export --format usd")


def test_export_without_the_usd_extra_writes_vtk_and_says_so(monkeypatch, scene: Path, tmp_path: Path):
    out = tmp_path / "out"
    assert _invoke("run", str(scene), "--out", str(out), "--frames", "1").exit_code == 0
    monkeypatch.setitem(sys.modules, "pxr", None)
    result = _invoke("export", str(out))
    assert result.exit_code == 0, result.output
    assert result.stderr == ("warning: only vtk written: usd needs the usd extra (pxr is not installed): "
                             "pip install 'meniscus[usd]'\n")
    assert f"wrote {out / 'vtk' / 'particles.pvd'}" in result.stdout.splitlines()
    assert not (out / "meniscus.usdc").exists()


def test_surfaces_need_the_render_extra(monkeypatch, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "pysplashsurf", None)
    _one_line(_invoke("export", str(tmp_path), "--format", "vtk", "--surfaces"), "render", "export --surfaces")


def test_sweep_on_a_scheduler_without_dask(monkeypatch, scene: Path, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    out = tmp_path / "sweep"
    line = _one_line(_invoke("sweep", str(scene), "--vary", "solver.viscosity=0.01,0.02", "--out", str(out),
                             "--scheduler", "tcp://127.0.0.1:8786"), "dask", "sweep --scheduler")
    assert "(dask.distributed is not installed)" in line and not out.exists()


def test_view_without_viser(monkeypatch, scene: Path, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "viser", None)
    assert "(viser is not installed)" in _one_line(_invoke("view", str(tmp_path)), "view", "view")
    out = tmp_path / "out"
    _one_line(_invoke("run", str(scene), "--out", str(out), "--view"), "view", "run --view")
    assert not out.exists()  # refused before the run


def test_snapshot_without_matplotlib(monkeypatch, tmp_path: Path):
    from meniscus.analysis.snapshot import snapshot

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtra) as caught:
        snapshot(tmp_path, tmp_path / "x.png")
    assert caught.value.extra == "render" and "pip install 'meniscus[render]'" in str(caught.value)
    # as a script: the same line, exit code 2 (a fresh process whose matplotlib cannot be imported)
    code = ("import sys, runpy; sys.modules['matplotlib'] = None; sys.argv = ['snapshot', sys.argv[1], 'x.png']; "
            "runpy.run_module('meniscus.analysis.snapshot', run_name='__main__')")
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith("error: python -m meniscus.analysis.snapshot: needs the render extra")


def test_require_imports_what_is_installed_and_knows_every_extra_of_pyproject():
    import tomllib

    require("dask")  # installed with the test extra: no error
    extras = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert set(EXTRAS) == set(extras) - {"all", "test"}
    assert extras["all"] == [f"meniscus[{','.join(EXTRAS)}]"]
    with pytest.raises(ValueError):
        require("nonsense")
