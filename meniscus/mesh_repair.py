"""Meshes from users: refuse what the boundary integrals cannot use, repair what is safe to repair.

Refused (SceneError): no triangles, NaN or infinite coordinates, coordinates so far out that float32
positions lose the collision gap, triangle indices outside the vertex list, nothing left after repair.
Repaired with a warning: repeated vertices (merged), zero-area and duplicate triangles (removed; a
duplicate would count its area twice), inconsistent winding (re-oriented). Reported with a warning:
non-manifold edges (the solid is then simulated as an open two-sided shell) and self-intersections
(Phi counts overlapping volume twice within h of the crossing). A fluid or container mesh must be
closed: refused otherwise, with what is open.
"""

from __future__ import annotations

import warnings

import numpy as np
import trimesh
import warp as wp

from meniscus.scene import SceneError, SceneWarning

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

MAX_COORDINATE_IN_SPACINGS = 1.0e5  # float32 resolves 1e-3 d0 (the collision gap) up to ~1.6e5 d0 from the origin


def warn(message: str) -> None:
    warnings.warn(message, SceneWarning, stacklevel=3)


def refuse_unusable(vertices: np.ndarray, faces: np.ndarray, where: str, spacing: float) -> None:
    if faces.size == 0:
        raise SceneError(f"{where}: mesh has no triangles")
    if not np.all(np.isfinite(vertices)):
        raise SceneError(f"{where}: mesh has NaN or infinite vertex coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise SceneError(f"{where}: mesh has triangle indices outside its vertex list")
    far = float(np.abs(vertices).max())
    if far > MAX_COORDINATE_IN_SPACINGS * spacing:
        raise SceneError(f"{where}: mesh reaches {far:.3g} m from the origin, beyond {MAX_COORDINATE_IN_SPACINGS:.0e} "
                         f"particle spacings ({MAX_COORDINATE_IN_SPACINGS * spacing:.3g} m): check the mesh's units "
                         "or 'scale'")


def _drop_bad_triangles(mesh: trimesh.Trimesh, where: str) -> trimesh.Trimesh:
    faces, verts = np.asarray(mesh.faces), np.asarray(mesh.vertices)
    tri = verts[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    scale = max(float(np.ptp(verts, axis=0).max()), 1e-30)
    degenerate = area2 <= 1e-12 * scale * scale
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    duplicate = np.ones(len(faces), bool)
    duplicate[first] = False
    duplicate &= ~degenerate
    for count, what in ((degenerate.sum(), "zero-area"), (duplicate.sum(), "duplicate")):
        if count:
            warn(f"{where}: removed {count} {what} triangle(s)")
    keep = ~(degenerate | duplicate)
    if not keep.any():
        raise SceneError(f"{where}: mesh has no triangles with area")
    if keep.all():
        return mesh
    out = trimesh.Trimesh(verts, faces[keep], process=False)
    out.remove_unreferenced_vertices()
    return out


def non_manifold_edges(mesh: trimesh.Trimesh) -> int:
    """Edges shared by more than two triangles."""
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return int((counts > 2).sum())


def repair(vertices: np.ndarray, faces: np.ndarray, where: str, spacing: float) -> trimesh.Trimesh:
    """A usable triangle mesh from raw arrays (world coordinates), or SceneError."""
    refuse_unusable(vertices, faces, where, spacing)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.merge_vertices()  # files such as STL store each triangle's corners separately
    mesh = _drop_bad_triangles(mesh, where)
    if not mesh.is_winding_consistent:
        before = mesh.faces.copy()
        trimesh.repair.fix_winding(mesh)
        flipped = int(np.any(mesh.faces != before, axis=1).sum())
        if flipped:
            warn(f"{where}: re-oriented {flipped} triangle(s) whose winding disagreed with their neighbours")
    bad_edges = non_manifold_edges(mesh)
    if bad_edges:
        warn(f"{where}: {bad_edges} edge(s) shared by more than two triangles: simulated as an open, two-sided shell")
    crossings = self_intersections(mesh)
    if crossings:
        warn(f"{where}: the mesh intersects itself ({crossings} edge crossing(s)); the solid's share of the density "
             "is over-counted within h of the crossings (join the parts in a modeller for exact results)")
    return mesh


def why_not_closed(mesh: trimesh.Trimesh) -> str:
    """What keeps a mesh from being watertight, in words."""
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    parts = []
    if (counts == 1).any():
        parts.append(f"{int((counts == 1).sum())} open edge(s)")
    if (counts > 2).any():
        parts.append(f"{int((counts > 2).sum())} edge(s) shared by more than two triangles")
    return " and ".join(parts) or "inconsistent winding"


@wp.kernel
def _edge_crossings(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), indices: wp.array(dtype=wp.int32),
                    hits: wp.array(dtype=wp.int32)):
    """Does edge k of triangle t pass through a triangle that shares none of its two vertices?

    Two triangles that cross have the crossing segment's ends on edges of one or the other, so
    testing every edge against the mesh finds every crossing that is not a mere touch."""
    tid = wp.tid()
    t = tid // 3
    k = tid - 3 * t
    ia = indices[3 * t + k]
    ib = indices[3 * t + (k + 1) % 3]
    a = points[ia]
    d = points[ib] - a
    length = wp.length(d)
    d = d / length
    eps = 1.0e-3 * length
    start = eps
    for _ in range(8):  # skip hits on triangles sharing a vertex of the edge (they touch it, not cross it)
        q = wp.mesh_query_ray(mesh, a + d * start, d, length - eps - start)
        if not q.result:
            return
        f = q.face
        shared = int(0)
        for c in range(3):
            v = indices[3 * f + c]
            if v == ia or v == ib:
                shared = 1
        if shared == 0:
            hits[tid] = 1
            return
        start = start + q.t + eps


def self_intersections(mesh: trimesh.Trimesh) -> int:
    """Number of triangle edges that cross another triangle of the same mesh (0 for a clean mesh)."""
    centred = np.asarray(mesh.vertices) - np.asarray(mesh.vertices).mean(axis=0)  # float32 resolves best near 0
    points = wp.array(centred.astype(np.float32), dtype=wp.vec3, device="cpu")
    indices = wp.array(np.asarray(mesh.faces, np.int32).ravel(), dtype=wp.int32, device="cpu")
    bvh = wp.Mesh(points=points, indices=indices)
    hits = wp.zeros(3 * len(mesh.faces), dtype=wp.int32, device="cpu")
    wp.launch(_edge_crossings, hits.shape[0], [bvh.id, points, indices, hits], device="cpu")
    return int(hits.numpy().sum())
