"""Non-penetration (METHOD.md section 5): no tunnelling through thin shells, nothing leaves a box."""

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation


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
