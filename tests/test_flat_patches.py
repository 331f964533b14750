"""Regions flat to within a tolerance, re-triangulated (meniscus.flat_patches).

Checked against the mesh as given: the new surface stays within twice the tolerance of it (both
ways, measured by closest-point queries on sample points), a closed mesh stays closed (no cracks
where two patches meet), and the boundary integrals over it differ from the exact integrals over
the given triangles by no more than moving a surface by that distance can change them.
"""

import warnings

import numpy as np
import pytest
import trimesh
import warp as wp

from meniscus.flat_patches import merge_flat_patches
from meniscus.solids import grid_plane
from tests.test_boundary import half_space_phi, integrals, solid_set


@wp.kernel
def _distance(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), out: wp.array(dtype=float)):
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, points[i], 1.0)
    out[i] = wp.length(wp.mesh_eval_position(mesh, q.face, q.u, q.v) - points[i])


def farthest(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> float:
    """The largest distance from `points` to the surface (vertices, faces)."""
    mesh = wp.Mesh(points=wp.array(vertices.astype(np.float32), dtype=wp.vec3),
                   indices=wp.array(faces.astype(np.int32).ravel(), dtype=wp.int32))
    out = wp.zeros(len(points), dtype=float)
    wp.launch(_distance, len(points), [mesh.id, wp.array(points.astype(np.float32), dtype=wp.vec3), out])
    return float(out.numpy().max())


def hausdorff(vertices: np.ndarray, given: np.ndarray, merged: np.ndarray) -> float:
    """Both ways, over 20,000 points sampled on each surface."""
    a, _ = trimesh.sample.sample_surface(trimesh.Trimesh(vertices, given, process=False), 20_000, seed=1)
    b, _ = trimesh.sample.sample_surface(trimesh.Trimesh(vertices, merged, process=False), 20_000, seed=2)
    return max(farthest(vertices, merged, a), farthest(vertices, given, b))


def jittered_plane(segments: int, amplitude: float) -> trimesh.Trimesh:
    plane = grid_plane(0.2, 0.2, segments)
    plane.vertices[:, 2] += np.random.default_rng(0).uniform(-amplitude, amplitude, len(plane.vertices))
    return plane


@pytest.mark.parametrize("radius,tolerance", [(0.05, 5e-4), (0.02, 2e-4)])
def test_a_curved_closed_mesh_stays_closed_and_within_twice_the_tolerance(radius, tolerance):
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=radius)
    merged = merge_flat_patches(sphere.vertices, sphere.faces, tolerance)
    after = trimesh.Trimesh(sphere.vertices, merged, process=False)
    assert len(merged) < 0.5 * len(sphere.faces)
    assert after.is_watertight and after.is_winding_consistent  # no cracks, no T-junctions
    assert after.volume > 0.0  # the orientation is kept
    assert hausdorff(sphere.vertices, sphere.faces, merged) < 2.0 * tolerance
    assert abs(after.volume - sphere.volume) < 2.0 * tolerance * sphere.area


def test_a_plane_flat_to_within_the_tolerance_becomes_two_triangles_but_not_a_rougher_one():
    d0 = 0.005
    close = jittered_plane(100, 1e-4 * d0)  # within the default 1e-3 d0
    rough = jittered_plane(100, 2e-3 * d0)
    assert len(merge_flat_patches(close.vertices, close.faces, 1e-3 * d0)) == 2
    assert len(merge_flat_patches(close.vertices, close.faces, 0.0)) == len(close.faces)  # exactly flat only
    merged = merge_flat_patches(rough.vertices, rough.faces, 1e-3 * d0)
    assert hausdorff(rough.vertices, rough.faces, merged) < 2e-3 * d0


def test_integrals_over_a_merged_jittered_plane_are_those_of_a_plane_moved_by_the_jitter(tmp_path):
    """20,000 triangles jittered by 1e-4 d0, simulated as 2: Phi within the jitter times Phi's slope
    at the plane (its largest) of the half-space's exact Phi, N and the adhesion terms within
    2e-4 of those of the exact plane. Integrated triangle by triangle instead, the jittered mesh is
    5x further off (1.4e-4 in Phi, 6.6e-4 in N): float rounding in the edge terms of many small
    triangles, which cancel only in sum."""
    amplitude = 5e-7
    for name, jitter in (("plane", amplitude), ("flat", 0.0)):
        jittered_plane(100, jitter).export(tmp_path / f"{name}.ply")
    merged = solid_set([{"mesh": str(tmp_path / "plane.ply")}], simplify=True)
    flat = solid_set([{"mesh": str(tmp_path / "flat.ply")}], simplify=True)
    assert merged.device_triangles == flat.device_triangles == 2
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.05, 0.05, 300), rng.uniform(-0.05, 0.05, 300), rng.uniform(0.0, 0.012, 300)])
    (n_merged, psi_merged), (n_flat, psi_flat) = integrals(merged, pts), integrals(flat, pts)
    slope = (half_space_phi(0.0) - half_space_phi(1e-5)) / 1e-5
    exact = np.array([half_space_phi(z) for z in pts[:, 2]])
    assert np.abs(n_merged[:, 3] - exact).max() < amplitude * slope + 2e-6
    for a, b in ((n_merged[:, :3], n_flat[:, :3]), (psi_merged, psi_flat)):
        assert np.abs(a - b).max() < 2e-4 * np.abs(b).max()


def test_flat_tolerance_zero_simulates_the_triangles_as_given(tmp_path):
    jittered_plane(20, 5e-7).export(tmp_path / "plane.ply")
    solid = {"mesh": str(tmp_path / "plane.ply")}
    assert solid_set([{**solid, "flat_tolerance": 0.0}], simplify=True).device_triangles == 800
    assert solid_set([solid], simplify=True).device_triangles == 2


def test_no_simulated_triangle_is_degenerate():
    """Ear-cutting may close an ear on three corners in a line (here on the wave's straight nodal
    line x = 0, vertices rounded to float32 as a PLY file stores them): such a triangle has no
    normal and is left out, which leaves no gap."""
    d0 = 0.005
    plane = grid_plane(0.3, 0.3, 224)
    x, y = plane.vertices[:, 0], plane.vertices[:, 1]
    vertices = np.asarray(plane.vertices).copy()
    vertices[:, 2] += d0 * np.sin(2 * np.pi * x / (20 * d0)) * np.sin(2 * np.pi * y / (20 * d0))
    vertices = vertices.astype(np.float32).astype(np.float64)
    merged = merge_flat_patches(vertices, plane.faces, 1e-3 * d0)
    assert len(merged) < len(plane.faces)
    after = trimesh.Trimesh(vertices, merged, process=False)
    assert after.area_faces.min() > 0.0
    assert after.area == pytest.approx(trimesh.Trimesh(vertices, plane.faces, process=False).area, rel=1e-6)


def test_a_solid_of_many_triangles_smaller_than_the_particles_gets_a_hint(tmp_path):
    """The hint names the solid and the settings (flat_tolerance, and boundary_update unless it keeps
    the boundary models already); a jittered plane as fine, merged to 2, gets none (and a smooth
    curved one, simplified, none either: tests/test_simplification.py)."""
    from meniscus.scene import Scene, SceneWarning
    from meniscus.solids import SolidSet

    fine = grid_plane(0.2, 0.2, 100)  # 20,000 triangles 0.14 d0 across on average, at d0 = 1 cm
    rng = np.random.default_rng(2)  # rough by 1e-2 d0, ten times the tolerance: nothing merges or simplifies
    fine.vertices[:, 2] += rng.uniform(-1e-4, 1e-4, len(fine.vertices))
    fine.export(tmp_path / "rough.ply")
    jittered_plane(100, 1e-7).export(tmp_path / "jittered.ply")
    for name, update, hinted in (("rough", "every_iteration", True), ("rough", "when_moved", True),
                                 ("jittered", "every_iteration", False)):
        scene = Scene.from_dict({"simulation": {"particle_spacing": 0.01}, "fluid": [{"shape": "sphere", "radius": 0.03}],
                                 "solid": [{"mesh": str(tmp_path / f"{name}.ply")}], "solver": {"boundary_update": update}})
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            SolidSet.from_scene(scene, "cpu")
        hints = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
        assert bool(hints) == hinted, hints
        assert not hints or ("solid[0]" in hints[0] and "flat_tolerance" in hints[0])
        assert not hints or (("when_moved" in hints[0]) == (update != "when_moved")) and "\n" not in hints[0]
