"""Start-up: what a command imports before it works. `meniscus --help` must not wait for the
simulation's Warp code, and a scene of planes must start without trimesh and scipy (issue 33's
targets: --help under 0.3 s, the droplet's first frame under 1 s; BENCHMARKS.md has the figures).
Each check runs a fresh interpreter, since this test process has imported everything already."""

from __future__ import annotations

import itertools
import subprocess
import sys
import warnings

import numpy as np
import pytest

import meniscus.solids as solids
from meniscus.scene import Scene, SceneError, SceneWarning

HEAVY = ("warp", "scipy", "trimesh", "networkx", "pyfqmr", "numpy", "pydantic", "rich", "meniscus.scene",
         "meniscus.simulation")
MESH_LIBRARIES = ("trimesh", "scipy", "networkx", "pyfqmr")


def loaded_after(code: str, watched: tuple[str, ...]) -> list[str]:
    """The modules of `watched` that a fresh interpreter holds after running `code`."""
    probe = (f"{code}\nimport sys\n"
             f"print('loaded:', *(m for m in {watched!r} if m in sys.modules), file=sys.stderr)")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stderr.splitlines()[-1].split()[1:]


def test_import_meniscus_is_light():
    assert loaded_after("import meniscus", HEAVY) == []


def test_the_api_names_still_resolve():
    assert loaded_after("import meniscus\nassert meniscus.Scene.__name__ == 'Scene'\n"
                        "assert meniscus.SceneError.__module__ == 'meniscus.scene'", ("meniscus.simulation",)) == []
    assert loaded_after("from meniscus import Simulation", ("meniscus.simulation",)) == ["meniscus.simulation"]


def command(*args: str) -> str:
    """`python -m meniscus ARGS` as code for loaded_after."""
    return (f"import runpy, sys\nsys.argv = ['meniscus', *{args!r}]\n"
            "try:\n    runpy.run_module('meniscus', run_name='__main__')\nexcept SystemExit as e:\n    assert not e.code")


@pytest.mark.parametrize("code", ["import meniscus.cli", command("--help"), command("--version")])
def test_help_loads_no_simulation(code):
    assert loaded_after(code, HEAVY) == []


def test_a_commands_help_loads_no_simulation():
    """typer reads a command's parameters through pydantic: that one is allowed."""
    assert loaded_after(command("run", "--help"), tuple(m for m in HEAVY if m != "pydantic")) == []


def test_scenes_are_listed_without_warp():
    assert loaded_after(command("scenes"), ("warp", "scipy", "trimesh", "meniscus.simulation")) == []


def test_droplet_starts_without_mesh_libraries():
    """The droplet's solid is a plane: built in numpy (solids.clean_plane), its flat patches too few
    to merge, no keyframes: nothing needs trimesh or scipy before the first step."""
    code = "from meniscus import Scene, Simulation\nSimulation(Scene.load('droplet'), device='cpu')"
    assert loaded_after(code, MESH_LIBRARIES) == []


def _built(scene: Scene) -> tuple:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = solids.build_solid(scene, 0)
    return s, [str(w.message) for w in caught]


@pytest.mark.parametrize("size,segments,rotation,scale", list(itertools.product(
    [(0.3, 0.3), (1.0, 0.02)], [1, 4], [(0.0, 0.0, 0.0), (30.0, 45.0, 10.0)], [1.0, 2.5])))
def test_clean_plane_is_what_repair_gives(monkeypatch, size, segments, rotation, scale):
    """The numpy plane is the trimesh path's result to the bit: vertices, triangles, flags, warnings."""
    scene = Scene.from_dict({"fluid": [{"shape": "sphere", "radius": 0.01}],
                             "solid": [{"shape": "plane", "size": list(size), "segments": segments,
                                        "rotation": list(rotation), "scale": scale, "translation": [0.1, -3.0, 2.0],
                                        "adhesion": 0.03}]})
    assert solids.clean_plane(scene.model.solid[0], scene.spacing) is not None
    fast, fast_warnings = _built(scene)
    monkeypatch.setattr(solids, "clean_plane", lambda spec, spacing: None)
    general, general_warnings = _built(scene)
    for field in ("vertices", "faces"):
        a, b = getattr(fast, field), getattr(general, field)
        assert a.dtype == b.dtype and np.array_equal(a, b)
    for field in ("name", "closed", "adhesion", "friction", "deforms", "follows_given", "flat_tolerance"):
        assert getattr(fast, field) == getattr(general, field)
    assert fast_warnings == general_warnings


def test_a_plane_repair_would_change_takes_the_general_path():
    """Corners closer than trimesh's merge tolerance (1e-8 m): merged and refused, in repair's words."""
    scene = Scene.from_dict({"fluid": [{"shape": "sphere", "radius": 0.01}],
                             "solid": [{"shape": "plane", "size": [2e-9, 2e-9]}]})
    assert solids.clean_plane(scene.model.solid[0], scene.spacing) is None
    with pytest.raises(SceneError, match="no triangles with area"), pytest.warns(SceneWarning, match="zero-area"):
        solids.build_solid(scene, 0)
