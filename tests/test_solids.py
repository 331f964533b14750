"""Solids: primitives are proper triangle meshes, placement order, orientation, file formats."""

import numpy as np
import pytest
import trimesh

from meniscus.scene import Scene
from meniscus.solids import build_solid, rotation_matrix


def solid(spec: dict, base_dir: str = ".") -> object:
    scene = Scene.from_dict({"fluid": [{"shape": "sphere", "radius": 0.01}], "solid": [spec]}, base_dir=base_dir)
    return build_solid(scene, 0)


@pytest.mark.parametrize("spec,closed", [
    ({"shape": "plane", "size": [1.0, 2.0], "segments": 3}, False),
    ({"shape": "box", "size": [1.0, 2.0, 3.0], "segments": 2}, True),
    ({"shape": "sphere", "radius": 0.5}, True),
    ({"shape": "cylinder", "radius": 0.5, "height": 1.0}, True),
])
def test_primitives(spec, closed):
    s = solid(spec)
    mesh = trimesh.Trimesh(s.vertices, s.faces, process=False)
    assert s.closed == closed == mesh.is_watertight
    if closed:
        assert mesh.volume > 0  # outward normals
    if spec["shape"] == "box":
        assert len(s.faces) == 6 * 2 * 4 and mesh.volume == pytest.approx(6.0)


def test_container_points_normals_inward():
    s = solid({"shape": "box", "size": [1.0, 1.0, 1.0], "container": True})
    assert trimesh.Trimesh(s.vertices, s.faces, process=False).volume < 0


def test_rotation_is_x_then_y_then_z():
    r = rotation_matrix((90.0, 90.0, 0.0))
    # x first takes +y to +z; then y takes +z to +x.
    assert np.allclose(r @ np.array([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-12)
    s = solid({"shape": "plane", "size": [1.0, 1.0], "rotation": [90.0, 0.0, 0.0], "translation": [0.0, 0.0, 2.0],
               "scale": 2.0})
    assert np.allclose(s.vertices[:, 1], 0.0) and np.allclose(np.ptp(s.vertices, axis=0), [2.0, 0.0, 2.0])
    assert np.allclose(s.vertices[:, 2].mean(), 2.0)


@pytest.mark.parametrize("ext", ["obj", "stl", "ply", "off"])
def test_mesh_files(ext, tmp_path):
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    box.invert()  # stored inside-out: a closed mesh is re-oriented on load
    box.export(tmp_path / f"box.{ext}")
    s = solid({"mesh": f"box.{ext}"}, base_dir=str(tmp_path))
    assert s.closed and len(s.faces) == 12
    assert trimesh.Trimesh(s.vertices, s.faces, process=False).volume == pytest.approx(1.0)


def test_flat_regions_are_merged_with_their_holes_and_orientation():
    from meniscus.flat_patches import merge_flat_patches
    from meniscus.solids import grid_plane

    plane = grid_plane(1.0, 1.0, 10)
    centre = np.abs(plane.triangles_center[:, :2]).max(axis=1) < 0.2  # a 4 x 4 quad hole
    faces = plane.faces[~centre]
    merged = merge_flat_patches(plane.vertices, faces)
    before = trimesh.Trimesh(plane.vertices, faces, process=False)
    after = trimesh.Trimesh(plane.vertices, merged, process=False)
    assert len(merged) == 8 and after.area == pytest.approx(before.area, rel=1e-12)  # 4 outer + 4 hole corners
    assert np.all(after.face_normals[:, 2] > 0.999)
    hole_centre = after.triangles_center[:, :2]
    assert not np.any(np.abs(hole_centre).max(axis=1) < 0.2)  # nothing laid over the hole
