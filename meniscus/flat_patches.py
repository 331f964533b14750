"""Regions of a mesh that are flat to within a distance tolerance, re-triangulated with few triangles.

The boundary integrals are exact for triangles of any size, so a flat region split into many
small triangles (a CAD floor, a finely gridded plane, a scanned table top) gives the same Phi and
adhesion as the same region in a few large triangles, yet every small triangle within reach of a
particle has to be visited by the BVH. The cost of a step would then grow with the tessellation
instead of with the geometry.

Here the mesh is cut into patches, each a connected set of consistently oriented triangles whose
vertices all lie within `tolerance` of one plane (found coarse to fine: the whole mesh first, then
octree cells halving in size around what is not flat). The outlines between patches are chains of
edges from one junction (a vertex where three patches, or a patch and the mesh border, meet) to the
next. Each chain is thinned once by Douglas-Peucker to within the tolerance, so the two patches on
its sides see the same thinned chain: no cracks and no T-junctions, a closed mesh stays closed.
Each patch is then ear-cut in its plane from its thinned outline (outer loop and holes), keeping
the vertices' own positions. The new surface lies within about twice the tolerance of the given
one (both within `tolerance` of the patch plane, the outline within `tolerance` of the old one).

A patch of fewer than MIN_PATCH triangles keeps its triangles, and so does one whose projection
folds over itself, whose thinned outline is not a simple polygon, or whose ear-cut leaves out a
corner; their vertices are pinned, so that the neighbours' chains stay their edges (a patch that
fails is found only after the chains were thinned: the patches whose corners that moves are then
done again).
"""

from __future__ import annotations

import numpy as np

# scipy.sparse is imported by flat_patch_labels, the one part that needs it: it takes a tenth of a
# second to import, and a mesh of fewer than MIN_PATCH triangles never gets that far

COPLANAR = 1e-7  # relative to the mesh's extent: the tolerance used for "exactly flat"
MIN_ALIGNMENT = 0.7  # cosine between a patch's triangles and its plane, and between neighbours in it
MIN_PATCH = 8  # triangles: smaller patches save too little for the work of re-triangulating them
LEVELS = 21  # octree levels tried, down to cells of 1/2**20 of the mesh's extent
DEGENERATE = 1e-12  # relative to the patch's area: a new triangle this small is left out
AREA_TOLERANCE = 1e-9  # relative: the ear-cut triangles must cover the thinned outline to this


def manifold_pairs(faces: np.ndarray) -> tuple[np.ndarray, ...]:
    """Pairs of triangles (f, g) sharing an edge used by those two only, traversed in opposite
    directions (consistent orientation), with the edge's slot k in each (edge k runs from corner k
    to corner k+1 mod 3)."""
    flat = np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1).reshape(-1, 2).astype(np.int64)
    owner = np.repeat(np.arange(len(faces)), 3)
    slot = np.tile(np.arange(3), len(faces))
    base = int(flat.max()) + 1 if len(flat) else 1
    key = np.minimum(flat[:, 0], flat[:, 1]) * base + np.maximum(flat[:, 0], flat[:, 1])
    order = np.argsort(key, kind="stable")
    ks = key[order]
    first = np.flatnonzero(ks[1:] == ks[:-1])
    alone = np.ones(len(first), bool)
    alone &= (first + 2 >= len(ks)) | (ks[np.minimum(first + 2, len(ks) - 1)] != ks[first])
    alone &= (first == 0) | (ks[np.maximum(first - 1, 0)] != ks[first])
    i, j = order[first[alone]], order[first[alone] + 1]
    f, g = owner[i], owner[j]
    ok = (flat[i, 0] == flat[j, 1]) & (f != g)
    return f[ok], g[ok], slot[i[ok]], slot[j[ok]]


def flat_patch_labels(vertices: np.ndarray, faces: np.ndarray, cross: np.ndarray, pairs: tuple[np.ndarray, np.ndarray],
                      tolerance: float, min_size: int = 1) -> np.ndarray:
    """A patch label per triangle: connected (through `pairs`), within `tolerance` of one plane
    (area-weighted through the centroids), and no triangle tilted past MIN_ALIGNMENT from it;
    a connected set of fewer than `min_size` triangles is one label, flat or not (finer cells could
    only split it into patches too small to use). cross: the triangles' edge cross products."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(faces)
    tri = vertices[faces]
    area = np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(area, 1e-300)[:, None]
    centroid = tri.mean(axis=1)
    low, extent = vertices.min(axis=0), max(float(np.ptp(vertices, axis=0).max()), 1e-30)
    limit = max(tolerance, COPLANAR * extent)
    f, g = pairs
    bent = np.einsum("ij,ij->i", normal[f], normal[g]) < MIN_ALIGNMENT  # a crease: never one patch
    f, g = f[~bent], g[~bent]
    label = np.full(n, -1, np.int64)
    open_ = np.ones(n, bool)
    labels_used = 0
    for level in range(LEVELS):
        if not open_.any():
            break
        cells = np.minimum(np.floor((centroid - low) / extent * 2.0 ** level), 2 ** level - 1).astype(np.int64)
        key = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
        use = open_[f] & open_[g] & (key[f] == key[g])
        graph = coo_matrix((np.ones(int(use.sum())), (f[use], g[use])), shape=(n, n))
        count, comp = connected_components(graph, directed=False)
        weight = np.bincount(comp, area, count)
        plane_n = np.stack([np.bincount(comp, cross[:, k], count) for k in range(3)], axis=1)
        plane_n /= np.maximum(np.linalg.norm(plane_n, axis=1), 1e-300)[:, None]
        point = np.stack([np.bincount(comp, area * centroid[:, k], count) for k in range(3)], axis=1)
        point /= np.maximum(weight, 1e-300)[:, None]
        gap = np.abs(np.einsum("tij,tj->ti", tri - point[comp][:, None, :], plane_n[comp])).max(axis=1)
        worst, aligned = np.zeros(count), np.ones(count)
        np.maximum.at(worst, comp, gap)
        np.minimum.at(aligned, comp, np.einsum("ij,ij->i", normal, plane_n[comp]))
        size = np.bincount(comp, minlength=count)
        flat = (worst <= limit) & (aligned >= MIN_ALIGNMENT) | (size < max(min_size, 2))
        done = open_ & flat[comp]
        _, fresh = np.unique(comp[done], return_inverse=True)
        label[done] = labels_used + fresh
        labels_used += int(fresh.max()) + 1 if done.any() else 0
        open_ &= ~done
    label[open_] = labels_used + np.arange(int(open_.sum()))  # finer than float precision: one each
    return label


def douglas_peucker(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Which points of the polyline to keep so that it stays within `tolerance` of the dropped ones."""
    keep = np.zeros(len(points), bool)
    keep[[0, -1]] = True
    spans = [(0, len(points) - 1)]
    while spans:
        a, b = spans.pop()
        if b - a < 2:
            continue
        rel = points[a + 1:b] - points[a]
        axis = points[b] - points[a]
        along = rel @ axis
        dist2 = np.einsum("ij,ij->i", rel, rel) - along * along / max(float(axis @ axis), 1e-300)
        k = int(np.argmax(dist2))
        if dist2[k] > tolerance * tolerance:
            keep[a + 1 + k] = True
            spans += [(a, a + 1 + k), (a + 1 + k, b)]
    return keep


def half_edges(faces: np.ndarray, label: np.ndarray, pairs: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """Every triangle's directed edges (T, 3, 2), and the patch labels on their own side and across
    (-1 where no consistently oriented triangle shares the edge alone)."""
    f, g, slot_f, slot_g = pairs
    other = np.full((len(faces), 3), -1, np.int64)
    other[f, slot_f] = label[g]
    other[g, slot_g] = label[f]
    own = np.repeat(label[:, None], 3, axis=1)
    return np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1), own, other


def boundary_edges(edges: np.ndarray, own: np.ndarray, other: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The undirected edges between two patches or on the border (u < v), each one's pair of side
    labels (-1 for no neighbour) sorted, and the vertices of edges with more than two triangles or
    inconsistently oriented ones (they must stay corners)."""
    cut = other != own
    e, sides = np.sort(edges[cut], axis=1), np.sort(np.stack([own[cut], other[cut]], axis=1), axis=1)
    _, first, which, count = np.unique(e, axis=0, return_index=True, return_inverse=True, return_counts=True)
    which = which.ravel()
    odd = (count > 2) | (np.bincount(which, (sides != sides[first][which]).any(axis=1), len(first)) > 0)
    return e[first], sides[first], np.unique(e[first][odd])


def boundary_chains(vertices: np.ndarray, edges: np.ndarray, pin: np.ndarray) -> list[list[int]]:
    """The boundary graph `edges` cut at the pinned vertices into chains (vertex lists); a closed
    loop without a pinned vertex comes as two chains between two of its vertices far apart."""
    neighbours: dict[int, list[int]] = {}
    for u, v in edges.tolist():
        neighbours.setdefault(u, []).append(v)
        neighbours.setdefault(v, []).append(u)
    used: set[tuple[int, int]] = set()

    def walk(start: int, first: int) -> list[int]:
        chain, prev, at = [start], start, first
        used.add((min(start, first), max(start, first)))
        while at != start and not pin[at]:
            chain.append(at)
            prev, at = at, next(w for w in neighbours[at] if w != prev)
            used.add((min(prev, at), max(prev, at)))
        return chain + [at]

    chains = []
    for start in np.flatnonzero(pin).tolist():
        for first in neighbours.get(start, []):
            if (min(start, first), max(start, first)) not in used:
                chains.append(walk(start, first))
    for start, around in neighbours.items():
        if (min(start, around[0]), max(start, around[0])) not in used:  # a loop with no pinned vertex
            loop = walk(start, around[0])
            far = int(np.argmax(np.linalg.norm(vertices[loop] - vertices[start], axis=1)))
            chains += [loop[:far + 1], loop[far:]]
    return chains


def outline_corners(vertices: np.ndarray, boundary: tuple[np.ndarray, ...], label_count: int,
                    pinned: np.ndarray, tolerance: float) -> np.ndarray:
    """Per vertex, whether it stays a corner of the patch outlines once every chain between
    junctions is thinned to within `tolerance`; boundary: boundary_edges()."""
    edges, sides, odd = boundary
    keep = np.zeros(len(vertices), bool)
    if len(edges) == 0:
        return keep
    degree = np.bincount(edges.ravel(), minlength=len(vertices))
    pin = pinned | (degree != 2)
    pin[odd] = True
    side_key = sides[:, 0] * (label_count + 3) + sides[:, 1]
    low, high = np.full(len(vertices), np.iinfo(np.int64).max), np.full(len(vertices), -1, np.int64)
    for column in (0, 1):  # a vertex whose edges part different pairs of patches is a junction
        np.minimum.at(low, edges[:, column], side_key)
        np.maximum.at(high, edges[:, column], side_key)
    pin |= (high >= 0) & (low != high)
    pin &= degree > 0
    keep |= pin
    loose = ~(pin[edges[:, 0]] & pin[edges[:, 1]])  # an edge between two corners is a chain of its own
    for chain in boundary_chains(vertices, edges[loose], pin):
        if len(chain) > 2:  # the ends are kept anyway
            keep[np.asarray(chain)[douglas_peucker(vertices[chain], tolerance)]] = True
    return keep


def outline_loops(starts: np.ndarray, ends: np.ndarray) -> list[list[int]] | None:
    """The patch's outline edges (start -> end) as closed loops; None unless they are simple."""
    nxt = dict(zip(starts.tolist(), ends.tolist()))
    if len(nxt) != len(starts):
        return None  # two outline edges leave one vertex: loops touch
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


def signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(x[:-1] @ y[1:] - x[1:] @ y[:-1] + x[-1] * y[0] - x[0] * y[-1])


def plane_axes(normal: np.ndarray) -> np.ndarray:
    """Two unit vectors (rows) spanning the plane normal to the unit `normal`, right-handed with it."""
    nx, ny, nz = normal.tolist()
    u = np.array([0.0, nz, -ny] if abs(nx) < 0.9 else [-nz, 0.0, nx])
    u /= np.linalg.norm(u)
    return np.stack([u, np.array([ny * u[2] - nz * u[1], nz * u[0] - nx * u[2], nx * u[1] - ny * u[0]])])


def retriangulate(vertices: np.ndarray, normal_sum: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                  corner: np.ndarray) -> np.ndarray | None:
    """Triangles covering a patch from its outline's `corner` vertices, ear-cut in the patch's plane
    (never more than it had), or None to keep the patch as it is. normal_sum: the sum of the
    patch's triangles' cross products (twice its area seen along its normal); starts, ends: its
    outline edges."""
    loops = outline_loops(starts, ends)
    if not loops:
        return None
    projected = 0.5 * float(np.linalg.norm(normal_sum))
    axes = plane_axes(normal_sum / (2.0 * projected)).T
    full = sum(signed_area(vertices[loop] @ axes) for loop in loops)
    if abs(full - projected) > AREA_TOLERANCE * projected:
        return None  # the projection folds: the outline does not bound the triangles once
    loops = [[v for v in loop if corner[v]] for loop in loops]
    if any(len(loop) < 3 for loop in loops):
        return None
    planar = [vertices[loop] @ axes for loop in loops]
    signed = [signed_area(p) for p in planar]
    outer = [k for k, a in enumerate(signed) if a > 0.0]  # counter-clockwise about the normal
    if len(outer) != 1:
        return None
    order = [outer[0]] + [k for k in range(len(loops)) if k != outer[0]]
    rings = np.concatenate([planar[k] for k in order])
    ring_ends = np.cumsum([len(loops[k]) for k in order]).astype(np.uint32)
    import mapbox_earcut  # here, not at the top: most runs merge no patch and need not load it

    local = np.asarray(mapbox_earcut.triangulate_float64(rings, ring_ends), dtype=np.int64).reshape(-1, 3)
    if len(local) == 0 or len(np.unique(local)) < len(rings):
        return None  # ear-cutting dropped a corner in line with its neighbours: the patch would not meet theirs
    corners = rings[local]
    twice = ((corners[:, 1, 0] - corners[:, 0, 0]) * (corners[:, 2, 1] - corners[:, 0, 1])
             - (corners[:, 1, 1] - corners[:, 0, 1]) * (corners[:, 2, 0] - corners[:, 0, 0]))
    local[twice < 0.0] = local[twice < 0.0][:, ::-1]
    if abs(0.5 * float(np.abs(twice).sum()) - sum(signed)) > AREA_TOLERANCE * abs(sum(signed)):
        return None  # the thinned outline crosses itself
    new = np.concatenate([np.asarray(loops[k]) for k in order])[local]
    tri = vertices[new]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return new[area > DEGENERATE * projected]  # ears on three corners in a line: nothing to integrate


def merge_flat_patches(vertices: np.ndarray, faces: np.ndarray, tolerance: float = 0.0,
                       pairs: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """`faces` with every patch of MIN_PATCH or more triangles flat to within `tolerance` (a distance;
    0 for exactly flat) re-triangulated. pairs: manifold_pairs(faces), if already at hand."""
    vertices = np.asarray(vertices, dtype=np.float64)  # a plain array: subclasses slow the loops
    if len(faces) < MIN_PATCH:  # no patch can be large enough
        return faces
    pairs = manifold_pairs(faces) if pairs is None else pairs
    if len(pairs[0]) == 0:
        return faces
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    label = flat_patch_labels(vertices, faces, cross, pairs[:2], tolerance, MIN_PATCH)
    count = int(label.max()) + 1
    kept = np.bincount(label, minlength=count) < MIN_PATCH  # patches that keep their triangles
    if kept.all():
        return faces
    normal_sum = np.stack([np.bincount(label, cross[:, k], count) for k in range(3)], axis=1)
    edges, own, other = half_edges(faces, label, pairs)
    boundary = boundary_edges(edges, own, other)
    outline = other != own
    patch_of, starts, ends = own[outline], edges[outline][:, 0], edges[outline][:, 1]
    order = np.argsort(patch_of, kind="stable")
    bounds = np.searchsorted(patch_of[order], np.arange(count + 1))
    limit = max(tolerance, COPLANAR * max(float(np.ptp(vertices, axis=0).max()), 1e-30))
    new: dict[int, np.ndarray] = {}
    todo = np.flatnonzero(~kept)
    corner = np.zeros(len(vertices), bool)
    while len(todo):
        pinned = np.zeros(len(vertices), bool)
        pinned[faces[kept[label]].ravel()] = True
        before, corner = corner, outline_corners(vertices, boundary, count, pinned, limit)
        failed = []
        for patch in todo:
            mine = order[bounds[patch]:bounds[patch + 1]]
            result = retriangulate(vertices, normal_sum[patch], starts[mine], ends[mine], corner)
            if result is None:
                failed.append(patch)
                new.pop(patch, None)
            else:
                new[patch] = result
        kept[failed] = True  # their vertices are pinned next time round, so the neighbours change
        changed = np.zeros(count, bool)
        changed[patch_of[np.flatnonzero((before != corner)[starts])]] = True  # outlines whose corners moved
        todo = np.flatnonzero(changed & ~kept) if failed else []
    return np.concatenate([faces[kept[label]], *new.values()]) if new else faces
