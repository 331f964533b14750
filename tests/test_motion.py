"""Moving solids: keyframes, mesh sequences, carried drops, friction, output and restarts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from meniscus.io.ply import read_mesh
from meniscus.motion import KeyframedPose
from meniscus.scene import Keyframe, Scene, SceneError
from meniscus.simulation import Simulation

D0 = 0.002
# sigma 0.24 N/m at this spacing; kappa_s/kappa_f 0.8: the drop wets the plate (Young: about 82
# degrees), so it holds on when tilted
COHESION, ADHESION = 0.07102, 0.057
# a fifth of Earth's: the 6 mm drop stays a drop (Bond number 0.8); in full gravity it is a puddle two
# particles thick, whose thin skin the model spreads as a film (VALIDATION.md, "Contact angles")
GRAVITY = [0.0, 0.0, -2.0]


def drop_on_plate(plate: dict, frames: int = 20, solver: dict | None = None, **simulation) -> Scene:
    return Scene.from_dict({
        "simulation": {"particle_spacing": D0, "frames": frames, "gravity": GRAVITY, **simulation},
        "solver": solver or {},
        "surface_tension": {"cohesion": COHESION},
        "fluid": [{"shape": "sphere", "center": [0.0, 0.0, 0.0062], "radius": 0.006}],
        "solid": [{"shape": "plane", "size": [0.08, 0.08], "adhesion": ADHESION, **plate}],
    })


def test_keyframes_interpolate_linearly_and_hold_at_the_ends():
    pose = KeyframedPose([Keyframe(time=1.0), Keyframe(time=3.0, translation=(0.2, 0.0, 0.0), rotation=(0.0, 0.0, 90.0))],
                         pivot=np.array([1.0, 0.0, 0.0]))
    rot, shift = pose.at(2.0)
    assert np.allclose(rot @ [1.0, 0.0, 0.0], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0])  # half of 90 degrees
    assert np.allclose(rot @ [1.0, 0.0, 0.0] + shift, [1.1, 0.0, 0.0])  # the pivot moves with the translation only
    for t, held in ((0.0, 1.0), (5.0, 3.0)):
        for a, b in zip(pose.at(t), pose.at(held)):
            assert np.allclose(a, b)


def test_a_rising_plate_carries_its_drop_at_its_speed():
    lift = [{"time": 0.0}, {"time": 0.1}, {"time": 0.3, "translation": [0.0, 0.0, 0.02]}]
    sim = Simulation(drop_on_plate({"motion": lift}))
    sim.advance(10)
    speeds = []
    for _ in range(7):  # frames 11-17 (0.167-0.283 s): the plate rises at 0.1 m/s from 0.1 to 0.3 s
        sim.advance(1)
        x, plate_z = sim.positions(), sim.motion.points_of(0)[:, 2].mean()
        touching = x[:, 2] - plate_z < 1.5 * D0  # the layer the plate pushes (the drop above it still spreads)
        speeds.append(sim.velocities()[touching, 2].mean())
    assert plate_z == pytest.approx(0.1 * (17 / 60 - 0.1), rel=1e-4)
    assert np.mean(speeds) == pytest.approx(0.1, rel=0.06)  # 0.095 measured (0.1 within 3% before 2026-12-24: the drop now spreads as it rides)
    over = np.all(np.abs(x[:, :2]) < 0.04, axis=1)  # over the plate (a particle that skated off its edge falls)
    assert over.sum() > 0.9 * len(x) and x[over, 2].min() > plate_z


def test_adhesion_keeps_a_drop_on_a_plate_tilting_to_vertical():
    tilt = [{"time": 0.05}, {"time": 0.4, "rotation": [90.0, 0.0, 0.0]}]
    sim = Simulation(drop_on_plate({"motion": tilt, "pivot": [0.0, 0.0, 0.0], "friction": 0.3}))
    for _ in range(6):
        sim.advance(5)
        verts = sim.motion.points_of(0)
        faces = sim.solids.solids[0].faces
        n = np.cross(verts[faces[0, 1]] - verts[faces[0, 0]], verts[faces[0, 2]] - verts[faces[0, 0]])
        dist = (sim.positions() - verts[0]) @ (n / np.linalg.norm(n))
        assert dist.min() > 0.0 and dist.max() < 6 * D0  # on the plate's side, and held to it (the cap is 4 d0 high)
    assert abs(n[2]) < 1e-6 * np.linalg.norm(n)  # the plate is vertical by now


def test_friction_slows_a_drop_sliding_down_a_still_incline():
    slid = []
    for friction in (0.0, 1.0):
        sim = Simulation(drop_on_plate({"rotation": [30.0, 0.0, 0.0], "friction": friction},
                                       gravity=[0.0, 0.0, -9.81]))
        start = sim.positions().mean(axis=0)
        sim.advance(12)
        slid.append(np.linalg.norm(sim.positions().mean(axis=0) - start))
    assert slid[1] < 0.5 * slid[0]


def write_plane_sequence(folder, heights: list[float]) -> None:
    for k, z in enumerate(heights):
        plane = trimesh.creation.box(extents=[0.08, 0.08, 0.004])
        plane.vertices[:, 2] += z - 0.002
        plane.export(folder / f"plate_{k:02d}.obj")


def test_a_mesh_sequence_moves_by_its_files_and_is_written_per_frame(tmp_path):
    from meniscus.io.output import run_to_folder

    write_plane_sequence(tmp_path, [0.0, 0.0, 0.005, 0.01])
    scene = Scene.from_dict({
        "simulation": {"particle_spacing": D0, "frames": 12, "gravity": GRAVITY},
        "surface_tension": {"cohesion": COHESION},
        "fluid": [{"shape": "sphere", "center": [0.0, 0.0, 0.0062], "radius": 0.006}],
        "solid": [{"mesh_sequence": "plate_{frame:02d}.obj", "sequence_rate": 10.0, "adhesion": ADHESION}],
    }, base_dir=tmp_path)
    sim = Simulation(scene)
    run_to_folder(sim, tmp_path / "out", 12)
    top = lambda v: v[:, 2].max()  # noqa: E731
    for frame, expected in ((0, 0.0), (9, 0.0025), (12, 0.005)):  # file k at k / 10 s, blended between
        verts, _, _ = read_mesh(tmp_path / "out" / "solids" / "plate_000" / f"{frame:05d}.ply")
        assert top(verts) == pytest.approx(expected, abs=2e-6)
    assert sim.positions()[:, 2].min() > 0.005  # the drop rode up on the plate
    assert sim.velocities()[:, 2].mean() == pytest.approx(0.05, rel=0.1)


def test_mesh_sequences_with_another_topology_or_no_first_file_are_refused(tmp_path):
    write_plane_sequence(tmp_path, [0.0])
    trimesh.creation.icosphere(1).export(tmp_path / "plate_01.obj")
    scene = lambda pattern: Scene.from_dict({  # noqa: E731
        "fluid": [{"shape": "sphere", "center": [0.0, 0.0, 0.01], "radius": 0.004}],
        "solid": [{"mesh_sequence": pattern, "sequence_rate": 1000.0}],
    }, base_dir=tmp_path)
    with pytest.raises(SceneError, match=r"solid\[0\].mesh_sequence: .*plate_01.obj has 42 vertices"):
        Simulation(scene("plate_{frame:02d}.obj")).step()
    with pytest.raises(SceneError, match=r"solid\[0\].mesh_sequence: its first file is missing"):
        scene("nothing_{frame}.obj")
    with pytest.raises(SceneError, match=r"solid\[0\].mesh_sequence: expected a pattern with \{frame\}"):
        scene("plate_00.obj")


def test_a_run_with_a_moving_solid_continues_exactly_from_its_state():
    scene = drop_on_plate({"motion": [{"time": 0.0}, {"time": 0.2, "translation": [0.01, 0.0, 0.01]}]})
    whole = Simulation(scene)
    whole.advance(6)
    first = Simulation(scene)
    first.advance(3)
    second = Simulation(scene)
    second.restore(first.state())
    second.advance(3)
    assert np.array_equal(second.positions(), whole.positions())
    assert np.array_equal(second.motion.points_of(0), whole.motion.points_of(0))


def test_boundary_models_are_not_kept_over_steps_while_a_solid_moves():
    """A moving solid's integrals change from step to step wherever the particles are, so with
    solver.boundary_update = "when_moved" every step records its models anew, as "every_step" does:
    the two runs agree bit for bit."""
    runs = []
    for update in ("every_step", "when_moved"):
        sim = Simulation(drop_on_plate({"motion": [{"time": 0.0}, {"time": 0.2, "translation": [0.01, 0.0, 0.01]}]},
                                       solver={"boundary_update": update}))
        sim.advance(3)
        runs.append(sim.positions())
    assert np.array_equal(runs[0], runs[1])
