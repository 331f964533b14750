"""Flat regions of a mesh re-triangulated with as few triangles as their outline needs.

The boundary integrals are exact for triangles of any size, so a flat region split into many
small triangles (a CAD floor, a finely gridded plane) gives the same Phi and adhesion as the
same region in a few large triangles, yet every small triangle within reach of a particle has
to be visited by the BVH. Here each connected set of coplanar, consistently oriented triangles
(more than two) is replaced by an ear-cut triangulation of its outline (outer loop and holes;
vertices in the middle of a straight outline edge are dropped, which may leave T-junctions with
neighbouring regions: the surface stays the same point for point, which is all the integrals and
the collision test use). A region is left as it is when its outline is not simple (a loop
touching itself at a vertex) or when the new triangles do not cover exactly its area.
"""

from __future__ import annotations

import mapbox_earcut
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

AREA_TOLERANCE = 1e-9  # relative: the new triangles must cover the region to this


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = vertices[faces]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def outline_loops(faces: np.ndarray) -> list[list[int]] | None:
    """Closed loops of the directed edges used by one triangle of the set only; None if not simple."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    base = int(edges.max()) + 1
    outline = edges[~np.isin(edges[:, 1] * base + edges[:, 0], edges[:, 0] * base + edges[:, 1])]
    if len(np.unique(outline[:, 0])) != len(outline):
        return None  # two outline edges leave one vertex: loops touch
    nxt = dict(zip(outline[:, 0].tolist(), outline[:, 1].tolist()))
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt.get(v, -1)
            if v == -1:
                return None
        if v != start:
            return None
        loops.append(loop)
    return loops


def drop_straight_corners(loop: list[int], vertices: np.ndarray, tol: float = 1e-9) -> list[int]:
    """The loop without vertices that lie on the straight line between their neighbours."""
    pts = vertices[loop]
    before, after = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    cross = np.linalg.norm(np.cross(pts - before, after - pts), axis=1)
    span = np.linalg.norm(after - before, axis=1)
    straight = cross <= tol * span * span
    return [v for v, s in zip(loop, straight) if not s]


def retriangulate(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray | None:
    """Triangles covering the flat region `faces` (same orientation), or None to keep it."""
    loops = outline_loops(faces)
    if not loops:
        return None
    loops = [drop_straight_corners(loop, vertices) for loop in loops]
    if any(len(loop) < 3 for loop in loops):
        return None
    tri = vertices[faces[0]]
    normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    planar = [np.column_stack([vertices[loop] @ u, vertices[loop] @ w]) for loop in loops]
    signed = [0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])) for p in planar]
    outer = [k for k, a in enumerate(signed) if a > 0.0]  # counter-clockwise about the normal
    if len(outer) != 1:
        return None
    order = [outer[0]] + [k for k in range(len(loops)) if k != outer[0]]
    rings = np.concatenate([planar[k] for k in order])
    ends = np.cumsum([len(loops[k]) for k in order]).astype(np.uint32)
    local = np.asarray(mapbox_earcut.triangulate_float64(rings, ends), dtype=np.int64).reshape(-1, 3)
    if len(local) == 0 or len(local) >= len(faces):
        return None
    ids = np.concatenate([np.asarray(loops[k]) for k in order])
    new = ids[local]
    new_normals = np.cross(vertices[new[:, 1]] - vertices[new[:, 0]], vertices[new[:, 2]] - vertices[new[:, 0]])
    new[new_normals @ normal < 0.0] = new[new_normals @ normal < 0.0][:, ::-1]
    area = triangle_areas(vertices, faces).sum()
    if abs(triangle_areas(vertices, new).sum() - area) > AREA_TOLERANCE * area:
        return None
    return new


def merge_flat_patches(vertices: np.ndarray, faces: np.ndarray,
                       neighbours: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """`faces` with every flat region of more than two triangles re-triangulated.

    neighbours: (f, g), the pairs of coplanar, consistently oriented triangles sharing an edge
    (meniscus.solids.coplanar_neighbours)."""
    f, g = neighbours
    if len(f) == 0:
        return faces
    n = len(faces)
    graph = coo_matrix((np.ones(len(f)), (f, g)), shape=(n, n))
    count, label = connected_components(graph, directed=False)
    sizes = np.bincount(label, minlength=count)
    keep = sizes[label] <= 2
    out = [faces[keep]]
    order = np.argsort(label, kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)])
    for patch in np.flatnonzero(sizes > 2):
        members = faces[order[starts[patch]:starts[patch + 1]]]
        new = retriangulate(vertices, members)
        out.append(members if new is None else new)
    return np.concatenate(out)
