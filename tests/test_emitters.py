"""Emitters, sinks and wet traces: rates, budgets, overlap, removal, drying, restarts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from meniscus.emitters import OVERLAP, disc_lattice
from meniscus.io.ply import read_mesh
from meniscus.scene import Scene, SceneError
from meniscus.objective.evaluate import FAR
from meniscus.simulation import Simulation

D0 = 0.002


def scene(emitter: dict | None = None, **extra) -> Scene:
    data = {
        "simulation": {"particle_spacing": D0, "frames": 30, "gravity": [0.0, 0.0, -9.81]},
        "surface_tension": {"cohesion": 0.05},
        "emitter": [{"center": [0.0, 0.0, 0.05], "direction": [0.0, 0.0, -1.0], "radius": 0.003, "speed": 0.2,
                     **(emitter or {})}],
        **extra,
    }
    return Scene.from_dict(data)


def test_disc_lattice_is_the_square_lattice_inside_the_disc():
    pts = disc_lattice(0.0101, 0.002)
    assert np.all(np.hypot(pts[:, 0], pts[:, 1]) <= 0.0101)
    assert len(pts) == sum(1 for i in range(-5, 6) for j in range(-5, 6) if (i * i + j * j) * 4e-6 <= 0.0101**2)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts))
    assert d.min() == pytest.approx(0.002)


def test_rate_is_one_layer_per_spacing_travelled():
    # without cohesion, so that the layers leave at the nozzle's speed: surface tension pulls the
    # column's head back, and points of a new layer within OVERLAP of it are left out (tested below)
    sim = Simulation(scene({"start": 0.01}, surface_tension={"cohesion": 0.0}))
    per_layer = len(disc_lattice(0.003, D0))
    period = D0 / 0.2
    counts = []
    for _ in range(3):
        sim.advance(1)
        counts.append(sim.count)
    for frame, count in enumerate(counts, start=1):
        t_last = (frame * sim.steps_per_frame - 1) * sim.dt  # the last step of the frame started then
        layers = math.floor((t_last - 0.01) / period + 1e-9) + 1
        assert count == per_layer * layers
    # the inflow: speed x nozzle area at rest density, as closely as a lattice of the disc allows
    assert per_layer * D0**3 / period == pytest.approx(0.2 * math.pi * 0.003**2, rel=0.35)


def test_nothing_before_start_nothing_after_stop_and_the_budget_holds():
    sim = Simulation(scene({"start": 0.05, "stop": 0.08}))
    sim.advance(2)
    assert sim.count == 0
    sim.advance(4)
    per_layer = len(disc_lattice(0.003, D0))
    assert sim.count == per_layer * math.ceil((0.08 - 0.05) / (D0 / 0.2) - 1e-9)
    capped = Simulation(scene({"particles": 20}))
    capped.advance(3)
    assert capped.count == 20 and capped.capacity == 20


def test_emitted_particles_start_at_the_nozzle_with_its_velocity():
    sim = Simulation(scene({"direction": [1.0, 0.0, 0.0], "center": [0.0, 0.0, 0.0], "radius": 0.001},
                           simulation={"particle_spacing": D0, "gravity": [0.0, 0.0, 0.0]}))
    sim.step()
    x, v = sim.positions(), sim.velocities()
    assert len(x) == 1
    assert np.allclose(v, [[0.2, 0.0, 0.0]], atol=1e-3)  # moved one step with the nozzle's speed
    assert np.allclose(x, [[0.2 * sim.dt, 0.0, 0.0]], atol=1e-5)


def test_layer_points_and_the_overlap_test_match_brute_force():
    """The device makes the layer points from the nozzle's lattice and tests them for liquid nearby
    by rounding each particle into the lattice; against every point-particle distance."""
    import warp as wp

    from meniscus.emitters import layer_points, mark_taken

    sim = Simulation(scene({"direction": [0.3, -0.2, -1.0], "radius": 0.005, "speed": 0.02}))
    sources, nozzle = sim.sources, sim.sources.nozzles[0]
    time, first = 0.31, 2  # layers 2 and 3 (the speed gives one layer per 0.1 s)
    k = 2 * len(nozzle.offsets) - 3  # the second layer cut short, as by a budget
    rng = np.random.default_rng(3)
    layer = first + np.arange(k) // len(nozzle.offsets)
    expected_points = (nozzle.center + ((time - nozzle.start - nozzle.period * layer) * nozzle.speed)[:, None] * nozzle.normal
                       + nozzle.offsets[np.arange(k) % len(nozzle.offsets)])
    x = expected_points[rng.integers(0, k, 25)] + rng.normal(0.0, 0.6 * D0, (25, 3))
    points, free = wp.zeros(k, dtype=wp.vec3, device="cpu"), wp.zeros(k, dtype=wp.int32, device="cpu")
    wp.launch(layer_points, k, [sources.on_device[0], time, first, points, free], device="cpu")
    xs = wp.array(x.astype(np.float32), dtype=wp.vec3, device="cpu")
    wp.launch(mark_taken, len(x), [xs, sources.on_device[0], time, first, k, sources.min_dist, points, free], device="cpu")
    np.testing.assert_allclose(points.numpy(), expected_points, atol=1e-7)
    near = (np.linalg.norm(x[:, None] - points.numpy()[None], axis=2) < sources.min_dist).any(axis=0)
    assert 0 < near.sum() < k  # some points taken, some free
    np.testing.assert_array_equal(free.numpy(), (~near).astype(np.int32))


def test_a_nozzle_inside_liquid_lets_nothing_in():
    s = scene({"speed": 0.01}, fluid=[{"shape": "sphere", "center": [0.0, 0.0, 0.05], "radius": 0.01}],
              simulation={"particle_spacing": D0, "gravity": [0.0, 0.0, 0.0]})
    sim = Simulation(s)
    before = sim.count
    sim.advance(2)
    assert sim.count == before
    x = sim.positions()
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x))
    assert d.min() > 0.5 * OVERLAP * D0


def test_sinks_remove_what_leaves_the_region_and_keep_the_order():
    box = {"shape": "box", "center": [0.0, 0.0, 0.04], "size": [0.05, 0.05, 0.03]}  # kept: z in [0.025, 0.055]
    sim = Simulation(scene({"speed": 0.5}, sink=[box]))
    sim.advance(6)
    x = sim.positions()
    assert sim.count < sim.sources.nozzles[0].emitted  # some have left through the bottom
    assert np.all(x[:, 2] >= 0.025 - 1e-6)
    assert np.all(np.diff(x[:, 2]) >= -2 * D0)  # emitted in order: the oldest (lowest) first
    plane = Simulation(scene({"speed": 0.5}, sink=[{"shape": "plane", "center": [0.0, 0.0, 0.03]}]))
    plane.advance(6)
    assert plane.count and np.all(plane.positions()[:, 2] >= 0.03)
    drain = Simulation(scene({"speed": 0.5}, sink=[{**box, "remove": "inside"}]))
    drain.advance(6)
    assert not np.any(np.all(np.abs(drain.positions() - [0.0, 0.0, 0.04]) <= [0.025, 0.025, 0.015], axis=1))


def test_a_run_with_emitters_continues_exactly_from_its_state():
    s = scene({"speed": 0.5}, sink=[{"shape": "plane", "center": [0.0, 0.0, 0.035]}])
    whole = Simulation(s)
    whole.advance(6)
    first = Simulation(s)
    first.advance(3)
    state = first.state()
    second = Simulation(s)
    second.restore(state)
    second.advance(3)
    assert second.count == whole.count
    assert np.array_equal(second.positions(), whole.positions())


def test_boundary_models_kept_over_steps_stay_each_particles_own():
    """With boundary models kept over steps (solver.boundary_update = "when_moved"), a particle let in
    by an emitter has no model until its first step records one, and a sink's packing of the
    survivors into other slots makes every model be recorded anew. So each particle's model lies
    within MODEL_REACH of the trust radius of its step's start, and so within that plus the trust
    region both ways of where the particle ends the step; particles far from the plane (time_step.predict's
    solid_far) have no boundary terms and record none."""
    plane = {"shape": "plane", "size": [0.04, 0.04], "translation": [0.0, 0.0, 0.03], "contact_angle": 90.0}
    strip = {"shape": "box", "center": [0.005, 0.0, 0.03], "size": [0.006, 0.1, 0.02], "remove": "inside"}
    sim = Simulation(scene({"speed": 0.5}, solid=[plane], sink=[strip],
                           solver={"boundary_update": "when_moved"}))
    trust, reach = sim.params.trust, sim.model.solid_params.model_reach
    drains = 0
    seen = np.zeros(2, int)  # particles near the plane, and far
    for _ in range(8):
        removed = sim.sources.nozzles[0].emitted - sim.count
        sim.advance(1)
        records = sim.solver.objective.model_x.numpy()[: sim.count]
        if sim.sources.nozzles[0].emitted - sim.count > removed:  # the frame ended with the sink packing
            drains += 1
            assert np.all(records == FAR)
            sim.step()
            records = sim.solver.objective.model_x.numpy()[: sim.count]
        near = sim.solver.objective.solid_far.numpy()[: sim.count] == 0  # the others have no boundary terms: nothing recorded
        seen += near.sum(), (~near).sum()
        records = records[near]
        assert np.all(records != FAR)
        assert np.all(np.linalg.norm(records - sim.positions()[near], axis=1) <= reach + 2.0 * trust + 1e-7)
    assert drains >= 2 and sim.count > 50 and np.all(seen > 50)


WET = {"shape": "plane", "size": [0.04, 0.04], "segments": 20, "contact_angle": 90.0, "wetness": True,
       "drying_time": 0.05}


def test_wetness_rises_under_the_liquid_and_dries_at_its_rate():
    s = scene({"center": [0.0, 0.0, 0.006], "speed": 0.3, "stop": 0.02}, solid=[WET])
    sim = Simulation(s)
    reach = 0.0  # how far from the axis any particle has come
    for _ in range(3):
        sim.advance(1)
        reach = max(reach, float(np.hypot(*sim.positions()[:, :2].T).max()))
    wet = sim.wet.per_solid()["plane0"]
    solid = sim.wet.solids[0]
    verts = solid.vertices
    x = sim.positions()
    x = x[x[:, 2] < 0.75 * D0]  # in contact with the plane (within the wetting reach d0)
    # the triangle under a contact has a corner of barycentric weight >= 1/3, wetted this step to >= 2/3
    corners = verts[solid.faces][:, :, :2]  # (F, 3, 2)
    edge1, edge2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    rel = x[:, None, :2] - corners[None, :, 0]
    det = edge1[:, 0] * edge2[:, 1] - edge1[:, 1] * edge2[:, 0]
    u = (rel[..., 0] * edge2[:, 1] - rel[..., 1] * edge2[:, 0]) / det
    v = (edge1[:, 0] * rel[..., 1] - edge1[:, 1] * rel[..., 0]) / det
    under = ((u >= -1e-9) & (v >= -1e-9) & (u + v <= 1.0 + 1e-9)).argmax(axis=1)  # (particles,)
    assert len(x) >= 5 and wet[solid.faces[under]].max(axis=1).min() > 0.66
    far = np.linalg.norm(verts[:, :2], axis=1) > reach + 0.004  # beyond every particle by two triangles (2 mm each)
    assert far.sum() > 0.2 * len(verts) and wet[far].max() == 0.0
    # lift the liquid away: what was wet dries by exp(-t / drying_time)
    before = wet.copy()
    sim.x.assign(sim.x.numpy() + np.array([0.0, 0.0, 0.1], np.float32))
    sim.advance(1)
    after = sim.wet.per_solid()["plane0"]
    expected = before * math.exp(-sim.steps_per_frame * sim.dt / 0.05)
    assert np.allclose(after, expected, rtol=1e-4, atol=1e-7)


def test_wet_solids_are_written_per_frame_with_their_wetness(tmp_path):
    from meniscus.io.output import run_to_folder

    s = scene({"center": [0.0, 0.0, 0.006], "speed": 0.3, "stop": 0.02}, solid=[WET])
    run_to_folder(Simulation(s), tmp_path, 2)
    static, faces, _ = read_mesh(tmp_path / "solids" / "plane0.ply")
    for frame in range(3):
        verts, f, fields = read_mesh(tmp_path / "solids" / "plane0" / f"{frame:05d}.ply")
        assert np.array_equal(f, faces) and np.allclose(verts, static)
        assert fields["wetness"].shape == (len(verts),)
    assert fields["wetness"].max() > 0.9


@pytest.mark.parametrize("emitter, sink, key", [
    ({"stop": 0.1, "start": 0.2}, None, "emitter[0].stop"),
    ({"direction": [0.0, 0.0, 0.0]}, None, "emitter[0].direction"),
    ({"radius": -1.0}, None, "emitter[0].radius"),
    ({}, {"shape": "box"}, "sink[0].size"),
    ({}, {"shape": "plane", "normal": [0.0, 0.0, 0.0]}, "sink[0].normal"),
])
def test_bad_emitters_and_sinks_name_their_key(emitter, sink, key):
    with pytest.raises(SceneError, match=key.replace("[", r"\[").replace("]", r"\]")):
        scene(emitter, **({"sink": [sink]} if sink else {}))
