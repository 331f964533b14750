"""Property-based fuzzing of scene files: every broken scene ends in one line, exit code 2, nothing written.

Each generated scene is a valid base scene with one defect that makes it invalid for certain:
a value of the wrong type, out of range, NaN or infinite; an unknown key; a missing key; a bad
mesh path or an unreadable mesh; broken TOML. The CLI runs in-process (typer's CliRunner).
"""

from __future__ import annotations

import copy
import string
import tempfile
from pathlib import Path

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from meniscus.cli import app

BASE = {
    "simulation": {"particle_spacing": 0.005, "smoothing_ratio": 2.4, "rest_density": 1000.0,
                   "gravity": [0.0, 0.0, -9.81], "frame_rate": 60.0, "frames": 1, "time_step": 0.001, "device": "cpu",
                   "deterministic": True},
    "solver": {"max_iterations": 40, "tolerance": 1e-4, "bulk_stiffness": 2e5, "viscosity": 0.02,
               "expansion_stiffness": 0.0},
    "surface_tension": {"cohesion": 0.05},
    "health": {"max_motion_per_step": 1.0, "max_compression": 1.0},
    "output": {"checkpoint_every": 10},
    "fluid": [{"shape": "box", "center": [0.0, 0.0, 0.01], "size": [0.01, 0.01, 0.01], "velocity": [0.0, 0.0, 0.0]}],
    "solid": [{"name": "floor", "shape": "plane", "size": [0.1, 0.1], "adhesion": 0.05, "translation": [0.0, 0.0, 0.0],
               "rotation": [0.0, 0.0, 0.0], "scale": 1.0, "segments": 1, "container": False}],
}

# every leaf of BASE with the kind of value it takes
LEAVES = {
    ("simulation", "particle_spacing"): "positive", ("simulation", "smoothing_ratio"): ("range", 1.5, 4.0),
    ("simulation", "rest_density"): "positive", ("simulation", "gravity"): "vec3", ("simulation", "frame_rate"): "positive",
    ("simulation", "frames"): ("int", 0, None), ("simulation", "time_step"): "positive", ("simulation", "device"): "device",
    ("simulation", "deterministic"): "bool",
    ("solver", "max_iterations"): ("int", 1, 1000), ("solver", "tolerance"): "positive",
    ("solver", "bulk_stiffness"): "positive", ("solver", "viscosity"): ("range", 0.0, 1.0),
    ("solver", "expansion_stiffness"): ("range", 0.0, None),
    ("surface_tension", "cohesion"): ("range", 0.0, None),
    ("health", "max_motion_per_step"): "positive", ("health", "max_compression"): "positive",
    ("output", "checkpoint_every"): ("int", 0, None),
    ("fluid", 0, "shape"): "fluid_shape", ("fluid", 0, "center"): "vec3", ("fluid", 0, "size"): "positive3",
    ("fluid", 0, "velocity"): "vec3",
    ("solid", 0, "name"): "name", ("solid", 0, "shape"): "solid_shape", ("solid", 0, "size"): "positive2",
    ("solid", 0, "adhesion"): ("range", 0.0, None), ("solid", 0, "translation"): "vec3",
    ("solid", 0, "rotation"): "vec3", ("solid", 0, "scale"): "scale", ("solid", 0, "segments"): ("int", 1, 2000),
    ("solid", 0, "container"): "bool",
}
TABLES = {("simulation",): BASE["simulation"], ("solver",): BASE["solver"], ("surface_tension",): {"sigma": 0},
          ("health",): BASE["health"], ("output",): BASE["output"], ("fluid", 0): {**BASE["fluid"][0], "radius": 0,
          "mesh": 0, "particles": 0}, ("solid", 0): {**BASE["solid"][0], "mesh": 0, "radius": 0, "height": 0,
          "contact_angle": 0}, (): BASE}

words = st.text(string.ascii_letters, min_size=1, max_size=8)
not_finite = st.sampled_from([float("nan"), float("inf"), float("-inf")])
not_a_number = st.one_of(words, st.booleans(), st.lists(st.integers(), max_size=2), st.just({"a": 1}))


def location(path: tuple) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else p) for i, p in enumerate(path))


def bad_value(kind) -> st.SearchStrategy:
    """Values that `kind` must refuse."""
    if kind in ("positive", "scale"):
        return st.one_of(not_a_number, not_finite, st.floats(max_value=0.0, allow_nan=False), st.integers(max_value=0))
    if isinstance(kind, tuple) and kind[0] == "range":
        lo, hi = kind[1], kind[2]
        outside = st.floats(max_value=lo, exclude_max=True, allow_nan=False, allow_infinity=False)
        if hi is not None:
            outside = st.one_of(outside, st.floats(min_value=hi, exclude_min=True, allow_nan=False))
        return st.one_of(not_a_number, not_finite, outside)
    if isinstance(kind, tuple) and kind[0] == "int":
        lo, hi = kind[1], kind[2]
        outside = st.integers(max_value=lo - 1)
        if hi is not None:
            outside = st.one_of(outside, st.integers(min_value=hi + 1, max_value=2**40))
        fractional = st.floats(allow_nan=False, allow_infinity=False).filter(lambda v: v != int(v))
        return st.one_of(words, st.booleans(), fractional, outside)
    if kind == "vec3":
        return st.one_of(words, st.floats(allow_nan=False), st.lists(st.floats(-1, 1), min_size=0, max_size=2),
                         st.lists(st.floats(-1, 1), min_size=4, max_size=5), st.tuples(st.floats(-1, 1), words, st.floats(-1, 1)),
                         st.tuples(st.floats(-1, 1), not_finite, st.floats(-1, 1)))
    if kind.startswith("positive") and kind[-1].isdigit():
        n = int(kind[-1])
        return st.one_of(words, st.floats(0.01, 1.0), st.lists(st.floats(0.01, 1.0), min_size=n + 1, max_size=n + 2),
                         st.lists(st.floats(max_value=0.0, allow_nan=False), min_size=n, max_size=n))
    if kind == "device":
        return st.one_of(st.integers(), st.booleans(), words.filter(lambda w: w not in ("cpu", "cuda", "auto")))
    if kind in ("fluid_shape", "solid_shape"):
        allowed = {"fluid_shape": ("sphere", "box", "mesh"), "solid_shape": ("plane", "box", "sphere", "cylinder")}[kind]
        return st.one_of(st.integers(), st.lists(words, max_size=2), words.filter(lambda w: w not in allowed))
    if kind == "name":
        return st.one_of(st.integers(), st.sampled_from(["../escape", "a b", ".hidden", "", "x/y", "z" * 101]))
    if kind == "bool":
        return st.one_of(st.integers(), words, st.floats(allow_nan=False))
    raise AssertionError(kind)


def set_at(data: dict, path: tuple, value) -> None:
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


@st.composite
def wrong_value(draw):
    path = draw(st.sampled_from(sorted(LEAVES, key=str)))
    data = copy.deepcopy(BASE)
    set_at(data, path, draw(bad_value(LEAVES[path])))
    return tomli_w.dumps(data), [location(path)], {}


@st.composite
def unknown_key(draw):
    table = draw(st.sampled_from(sorted(TABLES, key=str)))
    key = draw(st.text(string.ascii_lowercase + "_", min_size=1, max_size=12).filter(lambda k: k not in TABLES[table]))
    data = copy.deepcopy(BASE)
    node = data
    for part in table:
        node = node[part]
    node[key] = 1
    return tomli_w.dumps(data), ["unknown key", location((*table, key))], {}


@st.composite
def missing_key(draw):
    data = copy.deepcopy(BASE)
    case = draw(st.sampled_from(["fluid", "fluid shape", "box size", "solid source", "sphere radius"]))
    expect = {"fluid": "[[fluid]]", "fluid shape": "fluid[0].shape", "box size": "'size'",
              "solid source": "exactly one of", "sphere radius": "'radius'"}[case]
    if case == "fluid":
        del data["fluid"]
    elif case == "fluid shape":
        del data["fluid"][0]["shape"]
    elif case == "box size":
        del data["fluid"][0]["size"]
    elif case == "solid source":
        del data["solid"][0]["shape"]
    else:
        data["fluid"][0] = {"shape": "sphere", "center": [0.0, 0.0, 0.02]}
    return tomli_w.dumps(data), [expect], {}


@st.composite
def bad_mesh(draw):
    data = copy.deepcopy(BASE)
    name = draw(st.text(string.ascii_lowercase, min_size=1, max_size=8)) + draw(st.sampled_from([".obj", ".stl", ".ply", ".off"]))
    case = draw(st.sampled_from(["missing", "folder", "garbage"]))
    files = {}
    if case == "garbage":  # shorter than a binary STL header: never a mesh by accident
        files[name] = draw(st.binary(min_size=0, max_size=60))
    elif case == "folder":
        files[name] = None
    which = draw(st.sampled_from(["solid", "fluid"]))
    if which == "solid":
        del data["solid"][0]["shape"], data["solid"][0]["size"]
        data["solid"][0]["mesh"] = name
    else:
        data["fluid"][0] = {"shape": "mesh", "mesh": name}
    return tomli_w.dumps(data), [f"{which}[0]"], files


@st.composite
def broken_toml(draw):
    lines = tomli_w.dumps(BASE).splitlines()
    where = draw(st.integers(0, len(lines)))
    junk = draw(st.sampled_from(["= 1", "[[", "frames = = 3", 'x = "open', "[simulation]", "a = [1, 2", "b = 1 2",
                                 "c = tru", "[solver", "d = 0x"]))
    return "\n".join(lines[:where] + [junk] + lines[where:]) + "\n", ["not valid TOML", "line"], {}


def check(text: str, expected: list[str], files: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, payload in files.items():
            (folder / name).mkdir() if payload is None else (folder / name).write_bytes(payload)
        scene = folder / "scene.toml"
        scene.write_text(text)
        out = folder / "out"
        result = CliRunner().invoke(app, ["run", str(scene), "--out", str(out)])
        assert result.exit_code == 2, (result.exit_code, result.exception, text)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: {scene}: "), (result.stderr, text)
        for part in expected:
            assert part in lines[0], (part, lines[0], text)
        assert not out.exists()


@settings(max_examples=1000, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(wrong_value(), unknown_key(), missing_key(), bad_mesh(), broken_toml()))
def test_every_broken_scene_is_one_line_exit_2_and_writes_nothing(case):
    check(*case)
