"""Finely meshed curved solids simplified within flat_tolerance (meniscus.simplification).

The references are independent of the simplifier: the analytic surface the mesh samples, the
given mesh's own boundary integrals (Phi moves by at most the surface's displacement times Phi's
slope), trimesh's watertightness and volume, and hand-broken meshes the measurement must refuse.
"""

import numpy as np
import pytest
import trimesh

from meniscus.flat_patches import merge_flat_patches
from meniscus.simplification import DEVIATION, faithful
from meniscus.solids import grid_plane
from tests.test_boundary import H, half_space_phi, integrals, solid_set

D0 = 0.005  # the scenes' default particle spacing
TOLERANCE = 1e-3 * D0  # the default solid.flat_tolerance


def wave(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """One period of the bench's wavy plane on 0.1 m: radius of curvature down to 10 d0."""
    return D0 * np.sin(2 * np.pi * x / (20 * D0)) * np.sin(2 * np.pi * y / (20 * D0))


@pytest.fixture(scope="module")
def wavy_file(tmp_path_factory) -> str:
    plane = grid_plane(0.1, 0.1, 160)  # 51,200 triangles, 0.125 d0 across
    vertices = np.asarray(plane.vertices).copy()
    vertices[:, 2] = wave(vertices[:, 0], vertices[:, 1])
    path = tmp_path_factory.mktemp("wavy") / "wavy.ply"
    trimesh.Trimesh(vertices, plane.faces, process=False).export(path)
    return str(path)


def test_a_fine_curved_plane_is_simulated_with_far_fewer_triangles_near_its_surface(wavy_file):
    """Simplified, the wave has under a third of the triangles flat merging alone leaves; its
    vertices stay within DEVIATION x tolerance of the analytic wave (plus the given mesh's own
    chord error, 4e-4 d0 at most) and its outline is the given square."""
    given, simplified = solid_set([{"mesh": wavy_file}]), solid_set([{"mesh": wavy_file}], simplify=True)
    vertices, faces = given.points.numpy().astype(np.float64), given.indices.numpy().reshape(-1, 3)
    assert simplified.simplified == [True]  # the device holds the simplified copy's own vertices
    assert simplified.device_triangles < len(merge_flat_patches(vertices, faces, TOLERANCE)) / 3
    again = solid_set([{"mesh": wavy_file}], simplify=True)
    assert np.array_equal(again.indices.numpy(), simplified.indices.numpy())  # the same surface every time
    points = simplified.points.numpy().astype(np.float64)
    assert np.abs(points[:, 2] - wave(points[:, 0], points[:, 1])).max() < DEVIATION * TOLERANCE + 4e-4 * D0
    assert np.allclose(points[:, :2].min(axis=0), -0.05) and np.allclose(points[:, :2].max(axis=0), 0.05)


def test_a_simplified_curved_plane_integrates_as_the_given_one(wavy_file):
    """At 400 points from on the wave to a support above it: Phi within the surface's largest
    displacement (DEVIATION x tolerance) times Phi's slope of the given mesh's; where particles rest
    (0.1 h and more above the surface: over 200 tolerances) N and the adhesion terms within 2e-3
    of their largest values (measured: 1.2e-3; the given mesh differs as much from one of 4x its
    triangles); nearer, N within 3e-2 (2.2e-2; the given mesh against the finer one: 1.3e-2).
    The adhesion gradient is not bounded there: Psi's integral over a surface 24 um away changes by
    13% of its largest value when the surface moves by 10 um (VALIDATION.md)."""
    given, simplified = solid_set([{"mesh": wavy_file}]), solid_set([{"mesh": wavy_file}], simplify=True)
    rng = np.random.default_rng(5)
    x, y, height = rng.uniform(-0.035, 0.035, 400), rng.uniform(-0.035, 0.035, 400), rng.uniform(0.0, H, 400)
    pts = np.column_stack([x, y, wave(x, y) + height])
    (n_given, psi_given), (n_simple, psi_simple) = integrals(given, pts), integrals(simplified, pts)
    slope = (half_space_phi(0.0) - half_space_phi(1e-5)) / 1e-5
    assert np.abs(n_given[:, 3] - n_simple[:, 3]).max() < DEVIATION * TOLERANCE * slope + 2e-6
    resting = height >= 0.1 * H
    for a, b in ((n_given[:, :3], n_simple[:, :3]), (psi_given, psi_simple)):
        assert np.abs(a - b)[resting].max() < 2e-3 * np.abs(a).max()
    assert np.abs(n_given[:, :3] - n_simple[:, :3]).max() < 3e-2 * np.abs(n_given[:, :3]).max()


def test_a_fine_sphere_stays_closed_with_its_volume():
    """A sphere of radius 10 d0 in 20,480 triangles: fewer triangles, still closed, consistently
    wound outward, its volume within DEVIATION x tolerance x area of the given one's."""
    solid = {"shape": "sphere", "radius": 10 * D0, "segments": 5}
    given, simplified = solid_set([solid]), solid_set([solid], simplify=True)
    assert simplified.device_triangles < given.device_triangles / 2
    points = simplified.points.numpy().astype(np.float64)
    mesh = trimesh.Trimesh(points, simplified.indices.numpy().reshape(-1, 3), process=False)
    before = trimesh.Trimesh(given.points.numpy(), given.indices.numpy().reshape(-1, 3), process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0.0
    assert abs(mesh.volume - before.volume) < DEVIATION * TOLERANCE * before.area


def test_flat_tolerance_zero_or_a_moving_wet_solid_keeps_the_given_triangles(wavy_file):
    exact = solid_set([{"mesh": wavy_file, "flat_tolerance": 0.0}], simplify=True)
    assert exact.device_triangles == 51_200
    motion = [{"time": 0.0}, {"time": 1.0, "translation": [0.0, 0.0, 0.01]}]
    wet = solid_set([{"mesh": wavy_file, "motion": motion, "wetness": True}], simplify=True)
    assert wet.simplified == [False]  # the wet traces follow the given vertices on the device
    assert wet.points.shape[0] == len(trimesh.load(wavy_file, process=False).vertices)


@pytest.mark.filterwarnings("ignore:.*triangles simulated")  # the fine-mesh hint for the twin simulated as given
def test_a_moving_simplified_solid_is_written_where_its_pose_puts_it(wavy_file):
    """A simplified solid with keyframed motion: its copy moves on the device, and the frames
    written for it hold the given vertices placed by the same pose, as the device places them when
    the solid is simulated as given (flat_tolerance = 0)."""
    from meniscus.scene import Scene
    from meniscus.simulation import Simulation

    def run(tolerance: float) -> Simulation:
        sim = Simulation(Scene.from_dict({
            "fluid": [{"shape": "sphere", "radius": 0.006, "center": [0.0, 0.0, 0.02]}],
            "solid": [{"mesh": wavy_file, "flat_tolerance": tolerance, "motion": [
                {"time": 0.0}, {"time": 1.0, "translation": [0.0, 0.0, 0.03], "rotation": [0.0, 0.0, 20.0]}]}],
        }))
        sim.advance(3)
        return sim

    simplified, given = run(1e-3), run(0.0)
    assert simplified.solids.simplified == [True] and given.solids.simplified == [False]
    assert simplified.solids.device_triangles < given.solids.device_triangles / 3
    assert np.abs(simplified.motion.points_of(0) - given.motion.points_of(0)).max() < 1e-6
    device = simplified.solids.points.numpy()
    assert abs(float(device[:, 2].mean()) - 0.03 * simplified.time) < 2 * TOLERANCE  # the copy rose with the pose


@pytest.fixture(scope="module")
def ball() -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=3, radius=10 * D0)


@pytest.mark.parametrize("broken", ["shifted", "flipped", "holed", "three_on_an_edge", "short"])
def test_the_measurement_refuses_a_mesh_that_does_not_stand_for_the_given_one(ball, broken):
    v, f = np.asarray(ball.vertices), np.asarray(ball.faces)
    limit = DEVIATION * TOLERANCE
    assert faithful(v, f, v, f, limit, closed=True)
    new_v, new_f = v.copy(), f.copy()
    if broken == "shifted":  # every vertex 1.5 limits outward
        new_v *= 1.0 + 1.5 * limit / (10 * D0)
    elif broken == "flipped":
        new_f[7] = new_f[7, ::-1]
    elif broken == "holed":
        new_f = new_f[1:]
    elif broken == "three_on_an_edge":
        new_f = np.vstack([new_f, [[f[0, 0], f[0, 1], len(v)]]])
        new_v = np.vstack([new_v, v[f[0]].mean(axis=0)])
    elif broken == "short":  # a corner cut off: the given vertex is a limit and more from the new surface
        tip = 0
        new_v[tip] *= 1.0 - 1.5 * limit / (10 * D0)
    # an open mesh may have a hole; the other checks are tried alone where they can be
    assert not faithful(v, f, new_v, new_f, limit, closed=broken in ("holed", "short", "shifted"))


def test_a_simplified_solid_wets_beside_a_moving_one(wavy_file):
    """Wetness is tracked on the given vertices of a simplified solid, while a moving box (whose
    vertices the device follows, so the wet traces are refreshed each step) passes by."""
    from meniscus.scene import Scene
    from meniscus.simulation import Simulation

    scene = Scene.from_dict({
        "fluid": [{"shape": "sphere", "radius": 0.008, "center": [0.0, 0.0, 0.0085]}],
        "solid": [{"mesh": wavy_file, "name": "wave", "wetness": True},
                  {"shape": "box", "size": [0.01, 0.01, 0.01], "translation": [0.03, 0.03, 0.02], "wetness": True,
                   "motion": [{"time": 0.0}, {"time": 1.0, "translation": [0.0, 0.0, 0.05]}]}],
    })
    sim = Simulation(scene)
    assert sim.solids.simplified == [True, False]
    sim.advance(2)
    wet = sim.wet.per_solid()
    assert wet["wave"].shape == (len(trimesh.load(wavy_file, process=False).vertices),) and wet["wave"].max() > 0.5
    moved = sim.motion.points_of(1)
    assert moved[:, 2].min() > 0.015 + 0.05 * sim.time - 1e-6  # the box rose with its keyframes
