"""Non-penetration (METHOD.md section 5): no tunnelling through thin shells, nothing leaves a box."""

import numpy as np
import warp as wp

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from meniscus.collision import constrained_move
from meniscus.params import SolidParams


def test_fast_particles_stay_on_their_side_of_a_two_triangle_shell():
    # Two blobs fired at 10 m/s at a single 2-triangle sheet in z = 0, one from each side.
    scene = Scene.from_dict({
        "simulation": {"gravity": [0.0, 0.0, 0.0]},
        "fluid": [
            {"shape": "box", "center": [0.0, 0.0, 0.02], "size": [0.03, 0.03, 0.02], "velocity": [0.0, 0.0, -10.0]},
            {"shape": "box", "center": [0.0, 0.0, -0.02], "size": [0.03, 0.03, 0.02], "velocity": [1.0, 0.0, 10.0]},
        ],
        "solid": [{"shape": "plane", "size": [0.1, 0.1]}],
    })
    sim = Simulation(scene)
    side = np.sign(sim.positions()[:, 2])
    for _ in range(40):
        sim.step()
        x = sim.positions()
        over_sheet = (np.abs(x[:, 0]) < 0.05) & (np.abs(x[:, 1]) < 0.05)
        assert np.all(np.sign(x[over_sheet, 2]) == side[over_sheet])
    assert np.all(np.isfinite(sim.positions()))


def test_block_dropped_into_closed_box_never_leaves():
    scene = Scene.from_dict({
        "fluid": [{"shape": "box", "center": [0.0, 0.0, 0.06], "size": [0.03, 0.03, 0.03], "velocity": [3.0, -2.0, -6.0]}],
        "solid": [{"shape": "box", "size": [0.05, 0.05, 0.1], "translation": [0.0, 0.0, 0.05], "container": True}],
    })
    sim = Simulation(scene)
    for _ in range(6):
        sim.advance(1)
        x = sim.positions()
        assert np.all(np.abs(x[:, :2]) < 0.025) and np.all(x[:, 2] > 0.0) and np.all(x[:, 2] < 0.1)
    assert sim.min_distance_to_solids() > 0.0


@wp.kernel
def _moves_in_corner(solids: SolidParams, starts: wp.array(dtype=wp.vec3), ends: wp.array(dtype=wp.vec3), gap: float,
                     out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    out[i] = constrained_move(starts[i], ends[i], solids, gap)


def test_moves_into_a_box_corner_stay_inside():
    """Particles within the gap of a box's floor and just inside its wall, moved into the corner
    from many directions: none ends outside (a stop pushed off the floor along its normal once
    landed on the wall, and the next ray, starting on the wall, let the particle through)."""
    scene = Scene.from_dict({
        "fluid": [{"shape": "box", "center": [0.0, 0.0, 0.05], "size": [0.02, 0.02, 0.02]}],
        "solid": [{"shape": "box", "size": [0.05, 0.05, 0.1], "translation": [0.0, 0.0, 0.05], "container": True}],
    })
    sim = Simulation(scene, threads=1)
    gap = sim.model.gap
    rng = np.random.default_rng(3)
    n = 20000
    starts = np.column_stack([-0.025 + rng.uniform(1e-8, 2 * gap, n), rng.uniform(-0.02, 0.02, n),
                              rng.uniform(1e-8, 2 * gap, n)]).astype(np.float32)
    ends = starts + rng.normal(0.0, 2 * gap, (n, 3)).astype(np.float32) - [gap, 0.0, gap]
    # the move that escaped in a run: it hits the floor exactly on the edge with the wall
    starts[0], ends[0] = [-2.4999782e-02, 1.7010424e-02, 4.9999999e-06], [-2.4999965e-02, 1.7010411e-02, 8.1030794e-07]
    out = wp.zeros(n, dtype=wp.vec3, device="cpu")
    wp.launch(_moves_in_corner, n, [sim.model.solid_params, wp.array(starts, dtype=wp.vec3, device="cpu"),
                                    wp.array(ends, dtype=wp.vec3, device="cpu"), gap, out], device="cpu")
    x = out.numpy()
    assert np.all(x[:, 0] > -0.025) and np.all(x[:, 2] > 0.0), (x[:, 0].min(), x[:, 2].min())


@wp.kernel
def _grazing_walk(solids: SolidParams, starts: wp.array(dtype=wp.vec3), steps: wp.array2d(dtype=wp.vec3), gap: float,
                  lowest: wp.array(dtype=float), out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    x = starts[i]
    low = x[2]
    for k in range(steps.shape[1]):
        x = constrained_move(x, x + steps[i, k], solids, gap)
        low = wp.min(low, x[2])
    lowest[i] = low
    out[i] = x


def test_grazing_moves_keep_the_gap_and_a_steep_one_then_stays_out():
    """Moves along a plane that sink a little each time (which the ray test, extended by the gap
    along the move, lets through) once crept to 1e-9 m of a 2-triangle plane, and the next move went
    through it (a drop at rest, run for 47 frames). They now end at least the gap above it."""
    scene = Scene.from_dict({"fluid": [{"shape": "sphere", "center": [0.0, 0.0, 0.02], "radius": 0.005}],
                             "solid": [{"shape": "plane", "size": [0.3, 0.3]}]})
    sim = Simulation(scene, threads=1)
    gap = sim.model.gap
    rng = np.random.default_rng(5)
    n, m = 200, 1000
    starts = np.column_stack([rng.uniform(-0.05, 0.05, (n, 2)), np.full(n, 2 * gap)]).astype(np.float32)
    angle = rng.uniform(0.0, 2 * np.pi, (n, m))
    steps = np.stack([1e-5 * np.cos(angle), 1e-5 * np.sin(angle), np.full((n, m), -2e-8)], axis=-1)
    steps[:, -1] = [0.0, 0.0, -1e-6]  # then straight down by 0.2 gap
    lowest, out = wp.zeros(n, dtype=float, device="cpu"), wp.zeros(n, dtype=wp.vec3, device="cpu")
    wp.launch(_grazing_walk, n, [sim.model.solid_params, wp.array(starts, dtype=wp.vec3, device="cpu"),
                                 wp.array(steps.astype(np.float32), dtype=wp.vec3, device="cpu"), gap, lowest, out],
              device="cpu")
    assert lowest.numpy().min() > 0.99 * gap, lowest.numpy().min() / gap
    assert out.numpy()[:, 2].min() > 0.99 * gap


@wp.kernel
def _predict_by_collision_tests(solids: SolidParams, x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
                                correction: wp.array(dtype=wp.vec3), dt: float, gap: float, trust: float,
                                reach: float, x_pred: wp.array(dtype=wp.vec3), x_out: wp.array(dtype=wp.vec3),
                                clear: wp.array(dtype=wp.int32)):
    """What time_step.predict gives with every move tested (no gravity, nothing carried)."""
    i = wp.tid()
    xp = constrained_move(x[i], x[i] + dt * v[i], solids, gap)
    x_pred[i] = xp
    clear[i] = wp.where(wp.mesh_query_point_no_sign(solids.mesh, xp, reach).result, 0, 1)
    c = correction[i]
    if wp.length(c) > trust:
        c = c * (trust / wp.length(c))
    x_out[i] = constrained_move(xp, xp + c, solids, gap)


def test_prediction_skips_collision_tests_only_where_they_find_nothing():
    """time_step.predict takes a particle's moves untested where one query finds no triangle within
    their reach: the same bits as testing them, for particles from inside the gap of a sphere's
    surface to four trust radii off it, moving towards it, away and along, with corrections up to twice the
    trust radius."""
    from meniscus import time_step

    scene = Scene.from_dict({
        "fluid": [{"shape": "box", "center": [0.0, 0.0, 0.08], "size": [0.01, 0.01, 0.01]}],
        "solid": [{"shape": "sphere", "radius": 0.03}],
    })
    sim = Simulation(scene, threads=1)
    gap, trust = sim.model.gap, sim.params.trust
    rng = np.random.default_rng(5)
    n = 4096
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    reach = trust + gap
    x = direction * (0.03 + np.where(rng.uniform(size=(n, 1)) < 0.2, rng.uniform(0.5, 4.0, (n, 1)) * gap,
                                     rng.uniform(0.0, 4.0, (n, 1)) * reach))
    v = rng.normal(0.0, 1.0, (n, 3)) * rng.uniform(0.0, 1.0, (n, 1))
    correction = rng.normal(size=(n, 3)) * rng.uniform(0.0, 2.0, (n, 1)) ** 2 * trust / np.sqrt(3.0)
    correction[::50] = 0.0  # particles without a previous step
    arrays = {name: wp.array(a.astype(np.float32), dtype=wp.vec3, device="cpu")
              for name, a in (("x", x), ("v", v), ("correction", correction))}
    x_pred, x_out = (wp.zeros(n, dtype=wp.vec3, device="cpu") for _ in range(2))
    clear = wp.zeros(n, dtype=wp.int32, device="cpu")
    wp.launch(_predict_by_collision_tests, n, [sim.model.solid_params, arrays["x"], arrays["v"], arrays["correction"], sim.dt,
                                               gap, trust, reach, x_pred, x_out, clear], device="cpu")
    x_in = wp.clone(arrays["x"])
    got_pred, got_clear = wp.zeros_like(x_pred), wp.zeros_like(clear)
    radii = wp.zeros(n, dtype=float, device="cpu")
    wp.launch(time_step.predict, n, [x_in, arrays["v"], wp.zeros_like(x_pred), got_pred, wp.vec3(0.0, 0.0, 0.0), sim.dt,
                             sim.model.solid_params, gap, arrays["correction"], trust, trust / 4.0, wp.zeros_like(x_pred),
                             reach, got_clear, radii, 0.0, wp.zeros_like(got_clear), 1, 0], device="cpu")
    untested = np.linalg.norm(x, axis=1) - 0.03 > 1.01 * (sim.dt * np.linalg.norm(v, axis=1) + reach) + 1e-6
    assert 0.2 < untested.mean() < 0.9  # both ways taken
    assert 0.0 < clear.numpy().mean() < 1.0
    np.testing.assert_array_equal(got_pred.numpy(), x_pred.numpy())
    np.testing.assert_array_equal(x_in.numpy(), x_out.numpy())
    np.testing.assert_array_equal(got_clear.numpy(), clear.numpy())
    # each trust radius: 4 |c| within [trust / 4, trust], the whole of it without a previous step (c = 0)
    size = np.linalg.norm(arrays["correction"].numpy().astype(np.float64), axis=1)
    expected = np.where(size > 0.0, np.clip(4.0 * size, trust / 4.0, trust), trust)
    np.testing.assert_allclose(radii.numpy(), expected, rtol=1e-6)
    assert (size == 0.0).sum() > 0 and 0.1 < (expected == trust).mean() < 0.9 and (expected == trust / 4.0).any()
