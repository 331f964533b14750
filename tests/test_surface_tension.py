"""Surface tension and wetting as behaviour: a cube rounds, shells hold drops on both sides,
and a closed mesh's triangle orientation does not matter."""

import numpy as np
import pytest
import trimesh

from meniscus.scene import Scene
from meniscus.simulation import Simulation

SMALL_DROP = {"shape": "sphere", "particles": 250, "center": [0.0, 0.0, 0.0]}


def test_cube_rounds_without_shedding_particles():
    scene = Scene.from_dict({
        "simulation": {"gravity": [0.0, 0.0, 0.0]},
        "surface_tension": {"cohesion": 0.05},
        "fluid": [{"shape": "box", "size": [0.03, 0.03, 0.03]}],
    })
    sim = Simulation(scene)

    def corner_to_face() -> float:
        x = sim.positions() - sim.positions().mean(axis=0)
        return np.linalg.norm(x, axis=1).max() / np.abs(x).max()

    start = corner_to_face()  # sqrt(3) for a cube
    count = sim.count
    sim.advance(8)
    x = sim.positions()
    assert sim.count == count  # none removed for leaving the domain (a shed particle would be, unseen below)
    assert corner_to_face() < start - 0.3
    assert np.linalg.norm(x - x.mean(axis=0), axis=1).max() < 0.03  # nobody left the drop
    assert np.linalg.norm(sim.velocities(), axis=1).max() < 0.5


def hanging_drop(side: float, adhesion: float) -> float:
    """A drop touching a 2-triangle shell, with gravity pulling it away; returns its final gap."""
    scene = Scene.from_dict({
        "simulation": {"gravity": [0.0, 0.0, -2.0 * side]},
        "surface_tension": {"cohesion": 0.05},
        "fluid": [{**SMALL_DROP, "center": [0.0, 0.0, -side * 0.0225]}],
        "solid": [{"shape": "plane", "size": [0.1, 0.1], "adhesion": adhesion}],
    })
    sim = Simulation(scene)
    sim.advance(12)
    return float(np.abs(sim.positions()[:, 2]).min())


def test_open_shell_holds_a_drop_on_either_side():
    for side in (1.0, -1.0):  # 1: hanging below the shell; -1: resting "above" with gravity up
        held = hanging_drop(side, adhesion=0.1)
        free = hanging_drop(side, adhesion=0.0)
        assert held < 0.005, (side, held)
        assert free > held + 0.01, (side, free, held)


def test_closed_mesh_orientation_does_not_matter(tmp_path):
    """The loader re-orients a closed mesh stored inside-out, so both files give the same run. The
    integrals' own handling of either winding is tests/test_boundary.py's
    test_closed_mesh_integrals_follow_the_winding_they_are_given."""
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.02))
    box.export(tmp_path / "out.stl")
    box.invert()
    box.export(tmp_path / "in.stl")
    results = []
    for name in ("out.stl", "in.stl"):
        scene = Scene.from_dict({
            "simulation": {"gravity": [0.0, 0.0, -1.0]},
            "surface_tension": {"cohesion": 0.05},
            "fluid": [{**SMALL_DROP, "center": [0.0, 0.0, 0.0325]}],
            "solid": [{"mesh": name, "adhesion": 0.05}],
        }, base_dir=tmp_path)
        sim = Simulation(scene)
        sim.advance(4)
        results.append(sim.positions())
    assert np.array_equal(results[0], results[1])


def test_a_plane_of_2_triangles_and_one_of_3200_give_the_same_contact_angle(tmp_path):
    """The droplet on a plane of 3,200 triangles kept as given (not merged into 2, as a scene's
    plane would be) takes the angle it takes on 2 triangles, within 2 degrees (issue 3;
    validation/checks/plane_triangles.py holds 20,000 triangles to the same over 60 frames). The
    triangles, 7.5 mm across, are smaller than the kernel's support (12 mm; Psi's 15 mm): a
    particle near the plane integrates some 30 of them, interior triangles of a flat patch whose
    edge terms are skipped, by the foot point's sweep (boundary.triangle_integrals), while the 2
    large triangles take the whole turn. It fails with Psi's height taken as W's in the sweep. Over
    45 frames, the last 15 read: a smaller drop's line stops where its ringing leaves it, some
    degrees apart between two runs."""
    from validation.checks.plane_triangles import run_case

    coarse = run_case(tmp_path / "coarse", 1, merge=True, frames=45, threads=2)
    fine = run_case(tmp_path / "fine", 40, merge=False, frames=45, threads=2)
    assert (coarse["simulated_triangles"], fine["simulated_triangles"]) == (2, 3200)
    # the cap fits compared (both drops sag alike; over 45 frames a drop need not count as settled,
    # and an unsettled one gets no gravity-corrected angle)
    assert abs(fine["contact_angle"] - coarse["contact_angle"]) < 2.0, (coarse, fine)
    assert 90.0 < coarse["contact_angle"] < 115.0  # a drop standing at about 100 degrees, not a film


def test_the_boundary_model_departs_from_the_integrals_alike_on_2_and_on_20000_triangles():
    """The first-order model of the solid's terms (solver.boundary_update other than every_iteration)
    against the exact integrals, for a block of water resting on a plane of 2 triangles and on one
    of 20,000 kept as given: recorded at the particles' positions, evaluated displaced by 0.02 h,
    the densities' departure is second order in the displacement and the same on both meshes."""
    from unittest import mock

    import warp as wp

    from meniscus import solids
    from meniscus.objective.solid_terms import EXACT, MODEL, RECORD

    departures = []
    for segments, merge in ((1, True), (100, False)):
        scene = Scene.from_dict({"simulation": {"device": "cpu", "threads": 1},
                                 "fluid": [{"shape": "box", "center": [0.0, 0.0, 0.01], "size": [0.04, 0.04, 0.02]}],
                                 "solid": [{"shape": "plane", "size": [0.3, 0.3], "segments": segments, "adhesion": 0.05}],
                                 "surface_tension": {"cohesion": 0.07102}})
        init = solids.SolidSet.__init__
        with mock.patch.object(solids.SolidSet, "__init__", lambda self, s, device, simplify=True: init(self, s, device, merge)):
            sim = Simulation(scene)
        assert sim.solids.device_triangles == (2 if merge else 20000)
        o, m, n = sim.solver.objective, sim.solver.minimizer, sim.count
        x = sim.positions()
        sim.objective()  # the lists at x

        def density(points: wp.array, mode: int) -> np.ndarray:
            o.boundary_mode.fill_(mode)
            m.done.zero_()
            m.energy.zero_()
            o.evaluate(points, o.trial, m.energy, m.done)
            return o.trial.rho.numpy()[:n].astype(np.float64).copy()

        density(wp.array(x, dtype=wp.vec3), RECORD)
        dx = np.random.default_rng(0).normal(size=x.shape)
        dx *= 0.02 * scene.support / np.linalg.norm(dx, axis=1, keepdims=True)
        moved = wp.array((x + dx).astype(np.float32), dtype=wp.vec3)
        near = x[:, 2] < scene.support
        departures.append(np.abs(density(moved, MODEL) - density(moved, EXACT))[near] / 1000.0)
    coarse, fine = departures
    assert 1e-5 < coarse.max() < 2e-3  # second order: about (0.02 h)^2 curvature, not zero, not large
    assert fine.max() == pytest.approx(coarse.max(), rel=0.1)
    assert np.median(fine) == pytest.approx(np.median(coarse), rel=0.1)
