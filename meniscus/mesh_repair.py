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
from typing import TYPE_CHECKING

import numpy as np
import warp as wp

from meniscus.backend.parallel import Launcher, chunk_item, default_threads
from meniscus.scene import SceneError, SceneWarning

if TYPE_CHECKING:
    import trimesh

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


def row_groups(rows: np.ndarray, base: int) -> tuple[np.ndarray, np.ndarray]:
    """For rows of integers in [0, base): where each distinct row first occurs and how often.

    What np.unique(rows, axis=0, return_index=True, return_counts=True) gives, 8x faster on the
    millions of edges of a fine mesh: the rows are sorted as one int64 key each when base^columns
    fits in one (up to 2 million vertices for triangles), by np.lexsort otherwise."""
    if len(rows) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rows = rows.astype(np.int64)
    if base ** rows.shape[1] < 2 ** 63:
        key = rows[:, 0].copy()
        for column in rows.T[1:]:
            key = key * base + column
        order = np.argsort(key, kind="stable")
        new = key[order][1:] != key[order][:-1]
    else:
        order = np.lexsort(rows.T[::-1])
        new = np.any(rows[order][1:] != rows[order][:-1], axis=1)
    starts = np.flatnonzero(np.concatenate([[True], new]))
    return order[starts], np.diff(np.append(starts, len(rows)))


def edge_use_counts(mesh: trimesh.Trimesh) -> np.ndarray:
    """How many triangles use each distinct edge."""
    return row_groups(np.asarray(mesh.edges_sorted), len(mesh.vertices))[1]


def _drop_bad_triangles(mesh: trimesh.Trimesh, where: str) -> trimesh.Trimesh:
    faces, verts = np.asarray(mesh.faces), np.asarray(mesh.vertices)
    tri = verts[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    scale = max(float(np.ptp(verts, axis=0).max()), 1e-30)
    degenerate = area2 <= 1e-12 * scale * scale
    first, _ = row_groups(np.sort(faces, axis=1), len(verts))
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
    import trimesh

    out = trimesh.Trimesh(verts, faces[keep], process=False)
    out.remove_unreferenced_vertices()
    return out


def non_manifold_edges(mesh: trimesh.Trimesh) -> int:
    """Edges shared by more than two triangles."""
    return int((edge_use_counts(mesh) > 2).sum())


def repair(vertices: np.ndarray, faces: np.ndarray, where: str, spacing: float) -> trimesh.Trimesh:
    """A usable triangle mesh from raw arrays (world coordinates), or SceneError."""
    import trimesh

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
    counts = edge_use_counts(mesh)
    parts = []
    if (counts == 1).any():
        parts.append(f"{int((counts == 1).sum())} open edge(s)")
    if (counts > 2).any():
        parts.append(f"{int((counts > 2).sum())} edge(s) shared by more than two triangles")
    return " and ".join(parts) or "inconsistent winding"


@wp.kernel
def _edge_crossings(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), indices: wp.array(dtype=wp.int32),
                    hits: wp.array(dtype=wp.int32), chunks: int, chunk: int):
    """Does edge k of triangle t pass through a triangle that shares none of its two vertices?

    Two triangles that cross have the crossing segment's ends on edges of one or the other, so
    testing every edge against the mesh finds every crossing that is not a mere touch."""
    tid = chunk_item(wp.tid(), chunk, chunks)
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
    Launcher("cpu", default_threads())(_edge_crossings, hits.shape[0], [bvh.id, points, indices, hits])
    return int(hits.numpy().sum())
