"""Finely meshed curved regions of a solid simplified within a distance tolerance.

meniscus.flat_patches merges regions flat to within solid.flat_tolerance into few large triangles.
A finely meshed curved surface (a scan, a smooth CAD surface tessellated fine) has few such
regions, so its triangle count, not its shape, would set the cost of the boundary integrals: a
particle near it visits every triangle within its support. Here the flat-merged mesh is simplified
instead by quadric-error edge collapses (Garland & Heckbert, SIGGRAPH 1997), in pyfqmr's lossless
mode: an edge is collapsed only while the sum of squared distances from the new vertex to the planes
of the triangles it replaces stays below a threshold, with the open borders' vertices kept. The
collapses start from the given mesh (the long thin triangles of a flat-merged one fold over when
collapsed), and the flat regions of the result are merged after.

That threshold does not bound the distance between the two surfaces, so the result is measured,
and used only where it keeps flat_patches' promise (within twice the tolerance of the given mesh,
both ways: from every given vertex to the new surface, and from seven points of every new
triangle to the given one), no triangle faces away from the given surface beneath it, no edge has
three triangles, a closed mesh stays closed, and it saves at least MIN_SAVING of the triangles
that flat merging alone leaves. Thresholds are tried from loose to strict.

Collapses place vertices anew, so the device holds the simplified copy's own vertices: a keyframed
motion moves them like any solid's, and the frames written for the solid hold its given vertices
placed by the same pose (meniscus.motion). A mesh sequence (which blends the given vertices) and a
moving solid whose wetness is tracked (on its given vertices, followed on the device) are not simplified.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.flat_patches import manifold_pairs, merge_flat_patches

LOOSENESS = (4.0, 2.0, 1.0)  # thresholds tried, as (this x tolerance)^2 of summed squared plane distances
MIN_SAVING = 0.2  # share of flat merging's triangles a simplification must remove to be used
DEVIATION = 2.0  # the new surface stays within this x tolerance of the given one (as flat_patches')
# barycentric points of each new triangle measured against the given surface: centroid, edge midpoints
# and the midpoints between the centroid and each corner
SAMPLES = np.array([[1 / 3, 1 / 3, 1 / 3], [0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5],
                    [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


@wp.kernel
def nearest_on_mesh(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), reach: float,
                    distance: wp.array(dtype=float), face: wp.array(dtype=wp.int32)):
    """Distance from each point to the mesh and the nearest triangle, or reach and -1 where none is within reach."""
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, points[i], reach)
    if q.result:
        distance[i] = wp.length(wp.mesh_eval_position(mesh, q.face, q.u, q.v) - points[i])
        face[i] = q.face
    else:
        distance[i] = reach
        face[i] = -1


def nearest(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Per point, the distance to the mesh (vertices, faces) within `reach`, and the nearest triangle (-1: none)."""
    def on_cpu(a: np.ndarray, dtype) -> wp.array:
        return wp.array(np.ascontiguousarray(a), dtype=dtype, device="cpu")
    mesh = wp.Mesh(points=on_cpu(vertices.astype(np.float32), wp.vec3), indices=on_cpu(faces.astype(np.int32).ravel(), wp.int32))
    distance = wp.zeros(len(points), dtype=float, device="cpu")
    face = wp.zeros(len(points), dtype=wp.int32, device="cpu")
    wp.launch(nearest_on_mesh, len(points), [mesh.id, on_cpu(points.astype(np.float32), wp.vec3), reach, distance, face],
              device="cpu")
    return distance.numpy(), face.numpy()


def normals_and_areas(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's unit normal (by its winding) and twice its area."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    doubled = np.linalg.norm(cross, axis=1)
    return cross / np.maximum(doubled, 1e-300)[:, None], doubled


def edge_uses(faces: np.ndarray) -> np.ndarray:
    """How many triangles use each distinct edge."""
    edges = np.sort(np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
    return np.unique(edges, axis=0, return_counts=True)[1]


def faithful(vertices: np.ndarray, faces: np.ndarray, new_vertices: np.ndarray, new_faces: np.ndarray,
             limit: float, closed: bool) -> bool:
    """Whether (new_vertices, new_faces) stands for the given mesh: within `limit` of it both ways,
    facing as the given triangles nearest to it, no degenerate triangle, no edge used by more than
    two triangles, and, if the given mesh is closed, every edge used by two (manifold_pairs
    confirms the winding)."""
    normals, doubled_area = normals_and_areas(new_vertices, new_faces)
    if not np.all(doubled_area > 1e-12 * limit * limit):
        return False
    uses = edge_uses(new_faces)
    if uses.max() > 2 or (closed and (uses.min() < 2 or 2 * len(manifold_pairs(new_faces)[0]) != 3 * len(new_faces))):
        return False
    reach = 2.0 * limit
    there, _ = nearest(new_vertices, new_faces, vertices[np.unique(faces)], reach)
    if there.max() > limit:
        return False
    samples = np.einsum("kb,fbc->fkc", SAMPLES, new_vertices[new_faces]).reshape(-1, 3)
    back, under = nearest(vertices, faces, samples, reach)
    if back.max() > limit or (under < 0).any():
        return False
    beneath = normals_and_areas(vertices, faces)[0][under].reshape(len(new_faces), -1, 3)
    facing = np.einsum("fkc,fkc->fk", normals[:, None, :], beneath)
    return bool((facing > 0.0).all())


def simplify_within(vertices: np.ndarray, faces: np.ndarray, tolerance: float, closed: bool,
                    to_beat: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The mesh (vertices, faces) simplified by edge collapses, then its flat regions merged, as its
    own (vertices, faces): within DEVIATION x `tolerance` of the given mesh and with fewer than
    (1 - MIN_SAVING) x `to_beat` triangles (flat merging's alone), or None (module docstring)."""
    if tolerance <= 0.0 or len(faces) < 8:
        return None
    import pyfqmr  # here: a tenth of a second to import, and most solids are done above

    used = np.unique(faces)
    compact = np.searchsorted(used, faces)
    wanted = (1.0 - MIN_SAVING) * to_beat
    for looseness in LOOSENESS:
        simplifier = pyfqmr.Simplify()
        simplifier.setMesh(vertices[used], compact)
        simplifier.simplify_mesh_lossless(verbose=False, epsilon=(looseness * tolerance) ** 2, preserve_border=True)
        new_vertices, new_faces, _ = simplifier.getMesh()
        if len(new_faces) > wanted:
            return None  # stricter thresholds would save even less
        new_vertices = np.asarray(new_vertices, np.float64)
        new_faces = merge_flat_patches(new_vertices, np.asarray(new_faces, np.int64), tolerance)
        if len(new_faces) <= wanted and faithful(vertices, faces, new_vertices, new_faces, DEVIATION * tolerance, closed):
            return new_vertices, new_faces
    return None
