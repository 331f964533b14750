"""The procedural head of the teardrops scene: a clean closed mesh, and skin where the tears must run."""

import numpy as np
import pytest
import trimesh

from meniscus.face import CENTRE, head_landmarks, procedural_head
from meniscus.mesh_repair import self_intersections

MM = 1e-3


@pytest.fixture(scope="module")
def head() -> trimesh.Trimesh:
    return procedural_head()


def front_hits(mesh: trimesh.Trimesh, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First skin point and its triangle's normal seen along +y from in front of (x, z), found
    independently of how the mesh was built (NaN where nothing is hit)."""
    tri = mesh.triangles
    a, b, c = tri[:, 0][:, [0, 2]], tri[:, 1][:, [0, 2]], tri[:, 2][:, [0, 2]]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    points, normals = np.full((len(x), 3), np.nan), np.full((len(x), 3), np.nan)
    for k, q in enumerate(np.stack([x, z], axis=1)):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = ((q[0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (q[1] - a[:, 1])) / det
            t = ((b[:, 0] - a[:, 0]) * (q[1] - a[:, 1]) - (q[0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
        inside = np.flatnonzero((s >= 0) & (t >= 0) & (s + t <= 1))
        if len(inside):
            y = tri[inside, 0, 1] + s[inside] * (tri[inside, 1, 1] - tri[inside, 0, 1]) \
                + t[inside] * (tri[inside, 2, 1] - tri[inside, 0, 1])
            first = np.argmin(y)
            points[k] = (q[0], y[first], q[1])
            normals[k] = mesh.face_normals[inside[first]]
    return points, normals


def nearest_on_mesh(mesh: trimesh.Trimesh, point: np.ndarray) -> tuple[float, np.ndarray]:
    """Distance from point to the mesh and the normal of the nearest triangle (brute force)."""
    tri = mesh.triangles
    closest = trimesh.triangles.closest_point(tri, np.repeat(point[None], len(tri), axis=0))
    d = np.linalg.norm(closest - point, axis=1)
    return float(d.min()), mesh.face_normals[np.argmin(d)]


def test_head_is_a_closed_outward_genus_zero_solid(head):
    assert len(head.faces) >= 60_000
    assert head.is_watertight and head.is_winding_consistent
    assert head.volume > 0 and head.euler_number == 2
    _, counts = np.unique(head.edges_sorted, axis=0, return_counts=True)
    assert (counts == 2).all()  # manifold: every edge between exactly two triangles


def test_head_does_not_cross_itself(head):
    assert self_intersections(head) == 0
    tri = head.triangles - CENTRE  # seen from CENTRE every triangle turns the same way: a star-shaped skin
    assert (np.einsum("ij,ij->i", np.cross(tri[:, 0], tri[:, 1]), tri[:, 2]) > 0).all()


def test_head_has_a_head_size_and_faces_minus_y(head):
    (x0, y0, z0), (x1, y1, z1) = head.bounds
    assert 0.22 < z1 - z0 < 0.24 and -0.13 < z0 < -0.11 and 0.10 < z1 < 0.12
    assert 0.14 < x1 - x0 < 0.17 and abs(x0 + x1) < 1e-9  # symmetric in x
    assert abs(y0 + y1) < 0.02 and -y0 > 0.1


def test_triangles_are_sound_and_about_2_mm_on_the_face(head):
    assert head.area_faces.min() > 0.3 * MM**2
    assert np.degrees(head.face_angles.min()) > 20
    lengths = head.edges_unique_length
    assert lengths.min() > 1.0 * MM and lengths.max() < 7.0 * MM
    middle = head.vertices[head.edges_unique].mean(axis=1)
    face = lengths[(middle[:, 1] < -0.05) & (middle[:, 2] > -0.11)]
    assert 1.8 * MM < np.median(face) < 2.2 * MM
    assert ((face > 1.5 * MM) & (face < 2.5 * MM)).mean() > 0.75
    assert np.percentile(face, 99) < 4.0 * MM


def test_build_is_deterministic(head):
    again = procedural_head()
    assert np.array_equal(again.vertices, head.vertices) and np.array_equal(again.faces, head.faces)


@pytest.mark.parametrize("on_mesh", [False, True])
def test_landmarks_lie_on_the_skin_with_its_normal(head, on_mesh):
    marks = head_landmarks(head if on_mesh else None)
    assert {"left_eye_inner", "right_eye_inner", "nose_tip", "chin", "left_cheek", "right_cheek"} <= set(marks)
    for name, (point, normal) in marks.items():
        distance, surface_normal = nearest_on_mesh(head, np.asarray(point))
        assert distance < 0.2 * MM, name
        assert abs(np.linalg.norm(normal) - 1.0) < 1e-9, name
        assert normal @ surface_normal > np.cos(np.radians(10)), name
    assert marks["left_eye_inner"][0][0] > 0 > marks["right_eye_inner"][0][0]  # the head's own left is +x
    assert np.allclose(marks["left_eye_inner"][0] * [-1, 1, 1], marks["right_eye_inner"][0])


def test_nose_tip_is_the_most_forward_skin(head):
    tip = head_landmarks()["nose_tip"][0]
    assert abs(tip[0]) < 1 * MM and tip[1] - head.vertices[:, 1].min() < 0.5 * MM
    cheek, _ = front_hits(head, np.array([0.03]), np.array([tip[2]]))
    assert cheek[0, 1] - tip[1] > 20 * MM  # the nose stands 2-3 cm off the cheeks


def test_eye_corners_are_recessed_and_the_cheek_below_comes_forward(head):
    marks = head_landmarks()
    for side in ("left", "right"):
        corner = marks[f"{side}_eye_inner"][0]
        (bridge, below), _ = front_hits(head, np.array([0.0, corner[0]]), np.array([corner[2], corner[2] - 0.015]))
        assert corner[1] - bridge[1] > 5 * MM
        assert corner[1] - below[1] > 3 * MM
        assert marks[f"{side}_cheek"][1][1] < -0.5  # the cheeks face forward


def test_a_tear_from_the_inner_eye_corner_runs_down_on_skin(head):
    for side in ("left", "right"):
        corner = head_landmarks()[f"{side}_eye_inner"][0]
        z = corner[2] - np.linspace(0.0, 0.03, 31)
        path, normals = front_hits(head, np.full_like(z, corner[0]), z)
        assert np.isfinite(path).all()  # skin all the way
        assert (normals[:, 1] < -0.5).all()  # facing forward: the drop stays on it
        assert (normals[:, 2] > -0.2).all()  # no overhang to fall from
        assert np.abs(np.diff(path[:, 1])).max() < 1.5 * MM  # no step or ledge on the way
        assert path[-1, 1] < path[0, 1]  # the skin comes forward as the tear runs down
