"""Scenes nobody tuned: fast liquid, liquid placed inside a solid, drops that have not settled."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from meniscus.analysis.contact_angle import settling
from meniscus.io.output import run_to_folder
from meniscus.scene import Scene, SceneError, SceneWarning
from meniscus.simulation import Simulation
from tests.helpers import meniscus
from validation.checks.stress import random_scene, through_solid

BALL_AT_SHELL = {
    "simulation": {"particle_spacing": 0.004, "frames": 10, "device": "cpu"},
    "surface_tension": {"sigma": 0.072},
    "fluid": [{"shape": "sphere", "radius": 0.02, "center": [0.0, 0.0, 0.1], "velocity": [0.0, 0.0, -10.0]}],
    "solid": [{"name": "shell", "shape": "plane", "size": [0.3, 0.3]}],
}


def test_a_ball_at_10_m_per_s_at_a_two_triangle_shell_runs_to_the_end_and_none_crosses(tmp_path: Path):
    """At the longest step, 1/1020 s, such a ball moves a kernel support per step: the step adapts,
    the run completes, and no particle ends a frame on the far side of the shell over it."""
    summary = run_to_folder(Simulation(Scene.from_dict(BALL_AT_SHELL)), tmp_path / "ball", 10)
    assert summary["status"] == "completed"
    assert summary["shortest_time_step"] <= summary["time_step"] / 4
    bad_frames, through = through_solid(BALL_AT_SHELL, tmp_path / "ball")
    assert bad_frames == 0 and through == 0


@pytest.mark.parametrize("seed", [2, 3, 4, 5], ids=["ball 12 m/s", "plate 12 m/s, emitter", "shell 15 m/s",
                                                     "container 8 m/s"])
def test_random_fast_scenes_complete_and_nothing_passes_through_a_solid(seed: int, tmp_path: Path):
    """The stress check's scenes (validation/checks/stress.py), a few of the fast ones."""
    scene = random_scene(seed)
    assert np.linalg.norm(scene["fluid"][0]["velocity"]) > 8.0
    summary = run_to_folder(Simulation(Scene.from_dict(scene)), tmp_path / "run", 12)
    assert summary["status"] == "completed", summary.get("message")
    assert through_solid(scene, tmp_path / "run") == (0, 0)


INSIDE_A_BOX = """
[simulation]
frames = 1
device = "cpu"
[[fluid]]
shape = "box"
center = [0.0, 0.0, 0.03]
size = [%s, %s, 0.04]
[[solid]]
name = "box"
shape = "box"
size = [0.1, 0.1, 0.1]
translation = [0.0, 0.0, 0.05]
"""


def test_liquid_placed_inside_a_closed_solid_is_refused_with_one_line(tmp_path: Path):
    path = tmp_path / "inside.toml"
    path.write_text(INSIDE_A_BOX % (0.04, 0.04))
    res = meniscus("run", str(path), "--out", str(tmp_path / "out"))
    assert res.returncode == 2 and res.stderr.count("\n") == 1
    assert "fluid[0]" in res.stderr and "solid[0] ('box')" in res.stderr and "container = true" in res.stderr


def test_a_block_overlapping_a_closed_solid_keeps_only_what_lies_outside_it(tmp_path: Path):
    """A block that sticks out of the box: the part inside (which the solid's triangles, felt
    within a kernel support of them only, would not push out) is left out."""
    path = tmp_path / "overlap.toml"
    path.write_text(INSIDE_A_BOX % (0.2, 0.04))
    sim = Simulation(Scene.load(path))
    x = sim.positions()
    assert len(x) > 0 and np.all(np.abs(x[:, 0]) > 0.05)


def test_settling_tells_a_drop_still_spreading_from_one_at_rest():
    """Fixed cases: the angle's and the base radius's drift between the halves of the frames read,
    and the angle's spread over them."""
    at_rest = settling([95.0, 95.4, 94.8, 95.2, 95.1, 94.9], [0.010, 0.0101, 0.0100, 0.0101, 0.0100, 0.0101])
    assert at_rest["settled"] is True and abs(at_rest["angle_drift"]) < 0.2
    spreading = settling([60.0, 55.0, 51.0, 48.0, 46.0, 44.0], [0.010, 0.011, 0.012, 0.0125, 0.013, 0.0133])
    assert spreading["settled"] is False
    assert spreading["angle_drift"] == pytest.approx(np.mean([48.0, 46.0, 44.0]) - np.mean([60.0, 55.0, 51.0]))
    creeping_base = settling([90.0] * 6, [0.010, 0.010, 0.010, 0.0103, 0.0103, 0.0103])  # 3% wider, same angle
    assert creeping_base["settled"] is False
    ringing = settling([84.0, 90.0, 96.0, 90.0, 84.0, 90.0, 96.0, 90.0], [0.010] * 8)  # the same mean in both halves
    assert ringing["angle_drift"] == pytest.approx(0.0)
    assert ringing["angle_spread"] == pytest.approx(np.std([84.0, 90.0, 96.0, 90.0]))
    assert ringing["settled"] is False
    assert settling([90.0, 91.0, 90.0], [0.01] * 3)["settled"] is None  # too few frames to tell


def test_contact_angle_warns_about_a_drop_that_has_not_settled(tmp_path: Path):
    """A drop just landed and still spreading: the command says so, and gives no true angle."""
    scene = {"simulation": {"frames": 8, "device": "cpu", "gravity": [0.0, 0.0, -1.0]},
             "surface_tension": {"cohesion": 0.07102},
             "fluid": [{"shape": "sphere", "particles": 600, "center": [0.0, 0.0, 0.03], "velocity": [0.0, 0.0, -1.0]}],
             "solid": [{"shape": "plane", "size": [0.2, 0.2], "adhesion": 0.06}]}
    run_to_folder(Simulation(Scene.from_dict(scene)), tmp_path / "run", 8)
    res = meniscus("contact-angle", str(tmp_path / "run"), "--from", "1")
    assert res.returncode == 0, res.stderr
    assert "has not settled" in res.stderr
    result = json.loads((tmp_path / "run" / "contact_angle.json").read_text())
    assert result["settled"] is False and result["gravity_corrected"] is None


def test_a_key_kept_for_old_scenes_warns_that_it_no_longer_has_an_effect():
    data = {"fluid": [{"shape": "sphere", "particles": 10}], "health": {"max_motion_per_step": 0.5}}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Scene.from_dict(data).warn_about_unused_keys()
    assert any(issubclass(w.category, SceneWarning) and "max_motion_per_step" in str(w.message) for w in caught)


def test_the_smallest_step_may_not_exceed_the_largest():
    with pytest.raises(SceneError, match="solver.min_time_step: expected at most simulation.time_step"):
        Scene.from_dict({"fluid": [{"shape": "sphere", "particles": 10}], "solver": {"min_time_step": 0.01}})


def test_friction_takes_the_same_share_of_the_slip_per_second_on_shorter_steps():
    """A step 1/2^k as long as the longest removes 1 - (1 - friction)^(1/2^k) of the slip: over a
    frame, the same share whatever the step (checked on the arrays the moving solids' kernel reads)."""
    sim = Simulation(Scene.from_dict({"fluid": [{"shape": "sphere", "particles": 50, "center": [0.0, 0.0, 0.02]}],
                                      "simulation": {"device": "cpu"},
                                      "solid": [{"shape": "plane", "size": [0.1, 0.1], "friction": 0.3},
                                                {"shape": "plane", "size": [0.1, 0.1], "translation": [0.0, 0.0, -0.05],
                                                 "friction": 0.05}]}))
    longest = sim.model.solid_params.friction.numpy().astype(np.float64)
    assert sorted(set(np.round(longest, 6))) == [0.05, 0.3]
    for level in (1, 3):
        sim.solver.use_level(level)
        shorter = sim.solver.length.solids.friction.numpy().astype(np.float64)
        np.testing.assert_allclose((1.0 - shorter) ** (2**level), 1.0 - longest, rtol=1e-6)
    sim.solver.use_level(0)
    assert sim.solver.length.solids is sim.model.solid_params
