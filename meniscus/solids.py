"""Solids as triangle meshes: files and primitives, placement, checks, and the device BVH.

All solids of a scene are merged into one `wp.Mesh` so that one BVH query per particle finds
every nearby triangle. Per triangle we keep whether it belongs to an open shell (two-sided, see
`meniscus.boundary`), its solid's adhesion, and which of its edges cancel with a coplanar neighbour.

trimesh (with the scipy and networkx it brings: half a second to import on a 2-core CPU) is
imported where a mesh is read, made or repaired by it. A plane, the commonest solid, is built,
checked and placed in numpy (`clean_plane`), so a scene of planes starts without it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import warp as wp

from meniscus.flat_patches import manifold_pairs, merge_flat_patches
from meniscus.mesh_repair import MAX_COORDINATE_IN_SPACINGS, repair, warn, why_not_closed
from meniscus.scene import Scene, SceneError, Solid
from meniscus.simplification import normals_and_areas, simplify_within

if TYPE_CHECKING:
    import trimesh

# a solid simulated with this many triangles or more, smaller on average than this many particle
# spacings across, gets a hint that a larger flat_tolerance would make its steps cheaper
FINE_MESH_TRIANGLES = 20_000
FINE_MESH_SIZE = 0.25


@dataclass
class SolidMesh:
    """One solid in world coordinates, ready to simulate."""

    name: str
    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int64
    closed: bool
    adhesion: float = 0.0  # K_s, J/m
    friction: float = 0.0  # share of the tangential velocity relative to the solid removed in contact
    deforms: bool = False  # a mesh sequence: its flat regions need not stay flat
    follows_given: bool = False  # the device must hold the given vertices: a mesh sequence, or moving and wet
    flat_tolerance: float = 0.0  # m: how far merged flat regions and simplified curved ones may depart from the mesh


def rotation_matrix(degrees_xyz: tuple[float, float, float]) -> np.ndarray:
    """Rotation about x, then y, then z (angles in degrees): R = Rz Ry Rx."""
    ax, ay, az = (math.radians(a) for a in degrees_xyz)
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def plane_arrays(sx: float, sy: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (float64) and triangles (int64) of `grid_plane`."""
    xs = np.linspace(-sx / 2, sx / 2, segments + 1)
    ys = np.linspace(-sy / 2, sy / 2, segments + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    verts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    i, j = np.meshgrid(np.arange(segments), np.arange(segments), indexing="ij")
    v00 = (i * (segments + 1) + j).ravel()
    v10, v01, v11 = v00 + segments + 1, v00 + 1, v00 + segments + 2
    faces = np.concatenate([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
    return verts, faces


def grid_plane(sx: float, sy: float, segments: int) -> trimesh.Trimesh:
    """A flat rectangle in z = 0, normal +z, split into segments x segments quads."""
    import trimesh

    return trimesh.Trimesh(*plane_arrays(sx, sy, segments), process=False)


def grid_box(size: tuple[float, float, float], segments: int) -> trimesh.Trimesh:
    """A closed box with each face split into segments x segments quads, normals outward."""
    import trimesh

    parts = []
    sx, sy, sz = size
    # (extent along local x, local y, offset along the normal, rotation taking +z to the face normal)
    for dims, offset, rot in (
        ((sx, sy), sz / 2, (0, 0, 0)),
        ((sx, sy), sz / 2, (180, 0, 0)),
        ((sx, sz), sy / 2, (-90, 0, 0)),
        ((sx, sz), sy / 2, (90, 0, 0)),
        ((sz, sy), sx / 2, (0, 90, 0)),
        ((sz, sy), sx / 2, (0, -90, 0)),
    ):
        face = grid_plane(dims[0], dims[1], segments)
        verts = face.vertices + np.array([0.0, 0.0, offset])
        parts.append(trimesh.Trimesh(verts @ rotation_matrix(rot).T, face.faces, process=False))
    box = trimesh.util.concatenate(parts)
    box.merge_vertices()
    return box


def primitive(spec: Solid) -> trimesh.Trimesh:
    """The triangle mesh of a built-in shape, before placement."""
    import trimesh

    if spec.shape == "plane":
        sx, sy = spec.size or (1.0, 1.0)
        return grid_plane(sx, sy, spec.segments)
    if spec.shape == "box":
        return grid_box(spec.size or (1.0, 1.0, 1.0), spec.segments)
    if spec.shape == "sphere":
        return trimesh.creation.icosphere(subdivisions=min(spec.segments + 2, 7), radius=spec.radius or 0.5)
    if spec.shape == "face":
        from meniscus.face import procedural_head  # here: `python -m meniscus.face` imports this module first

        return procedural_head()
    if spec.shape == "cylinder":
        return trimesh.creation.cylinder(radius=spec.radius or 0.5, height=spec.height or 1.0, sections=64)
    raise AssertionError(spec.shape)


def load_mesh_file(path: str, where: str) -> trimesh.Trimesh:
    """Read OBJ/STL/PLY/OFF/GLB through trimesh as one triangle mesh, or raise SceneError."""
    import trimesh

    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise SceneError(f"{where}: cannot read mesh {path}: {exc}") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise SceneError(f"{where}: mesh {path} has no triangles")
    return loaded


def place(spec: Solid, vertices: np.ndarray) -> np.ndarray:
    """A solid's mesh vertices scaled, rotated and translated into the world."""
    scale = np.broadcast_to(np.asarray(spec.scale, dtype=np.float64), (3,))
    verts = (np.asarray(vertices, dtype=np.float64) * scale) @ rotation_matrix(spec.rotation).T
    return verts + np.asarray(spec.translation)


def clean_plane(spec: Solid, spacing: float) -> tuple[np.ndarray, np.ndarray] | None:
    """A plane solid placed, as `repair` would return it, when repair has nothing to do; else None.

    A grid is wound consistently, manifold and free of crossings however it is scaled, turned and
    moved (an affine map of a flat grid); what placement can break is checked here as `repair`
    checks it: coordinates it refuses, triangles of no area, and corners that trimesh's
    merge_vertices (8 decimals) would join. Where any of those is met, None: the general path
    repairs, warns or refuses in its own words."""
    if spec.shape != "plane" or spec.mesh or spec.mesh_sequence or spec.container:
        return None
    sx, sy = spec.size or (1.0, 1.0)
    grid, faces = plane_arrays(sx, sy, spec.segments)
    vertices = place(spec, grid)
    if not np.all(np.isfinite(vertices)) or float(np.abs(vertices).max()) > MAX_COORDINATE_IN_SPACINGS * spacing:
        return None
    area2 = normals_and_areas(vertices, faces)[1]
    scale = max(float(np.ptp(vertices, axis=0).max()), 1e-30)
    if np.any(area2 <= 1e-12 * scale * scale):
        return None
    if len(np.unique((vertices * 10**8).round().astype(np.int64), axis=0)) != len(vertices):
        return None
    return vertices, faces


def build_solid(scene: Scene, index: int) -> SolidMesh:
    """Load or generate solid `index` of the scene, place it, check it and orient it."""
    spec = scene.model.solid[index]
    name = spec.name or (f"{spec.shape}{index}" if spec.shape else None)
    adhesion = scene.solid_adhesion(index) * scene.surface_unit
    plane = clean_plane(spec, scene.spacing)
    if plane is not None:  # open: never watertight, so never turned
        return SolidMesh(name, *plane, False, adhesion, spec.friction, False, bool(spec.motion) and spec.wetness,
                         spec.flat_tolerance * scene.spacing)
    where = f"{scene.source}: solid[{index}]"
    source = scene.sequence_file(index, 0) if spec.mesh_sequence else (scene.resolve(spec.mesh) if spec.mesh else None)
    mesh = load_mesh_file(str(source), where) if source is not None else primitive(spec)
    placed = repair(place(spec, mesh.vertices), np.asarray(mesh.faces, dtype=np.int64), where, scene.spacing)
    if spec.mesh_sequence and (len(placed.faces), len(placed.vertices)) != (len(mesh.faces), len(mesh.vertices)):
        raise SceneError(f"{where}.mesh_sequence: {source} needs repair (repeated vertices or broken triangles); "
                         "the files of a sequence must be clean meshes of one topology")
    closed = bool(placed.is_watertight)
    if closed:
        if (placed.volume > 0.0) == spec.container:  # a container's solid is outside: its normals point in
            placed.invert()
    elif spec.container:
        raise SceneError(f"{where}: container = true needs a closed mesh; this one has {why_not_closed(placed)}")
    name = name or f"{source.stem}{index}"
    return SolidMesh(name, np.asarray(placed.vertices), np.asarray(placed.faces), closed, adhesion, spec.friction,
                     spec.mesh_sequence is not None, spec.mesh_sequence is not None or (bool(spec.motion) and spec.wetness),
                     spec.flat_tolerance * scene.spacing)


def coplanar_neighbours(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6,
                        pairs: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, ...]:
    """Pairs of triangles (f, g) sharing an edge, in one plane and consistently oriented, with the
    edge's slot k in each (edge k runs from corner k to corner k+1 mod 3)."""
    f, g, slot_f, slot_g = manifold_pairs(faces) if pairs is None else pairs
    normals = normals_and_areas(vertices, faces)[0]
    offsets = np.einsum("ij,ij->i", normals, vertices[faces[:, 0]])
    scale = max(float(np.ptp(vertices, axis=0).max()), 1e-30)
    ok = np.einsum("ij,ij->i", normals[f], normals[g]) > 1.0 - tol
    ok &= np.abs(offsets[f] - offsets[g]) < tol * scale
    return f[ok], g[ok], slot_f[ok], slot_g[ok]


def coplanar_interior_edges(vertices: np.ndarray, faces: np.ndarray,
                            neighbours: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """Per triangle, a 3-bit mask of edges shared with a coplanar, consistently oriented neighbour.

    Over such an edge the two triangles' edge integrals are equal and opposite (same plane, same
    foot point, reversed direction), so both may be skipped: a finely meshed flat face then costs
    no more than its outline, apart from visiting its triangles (meniscus.flat_patches removes
    those too). Bit k stands for edge (k, k+1 mod 3).
    """
    f, g, slot_f, slot_g = neighbours if neighbours is not None else coplanar_neighbours(vertices, faces)
    mask = np.zeros(len(faces), dtype=np.int32)
    np.bitwise_or.at(mask, f, (1 << slot_f).astype(np.int32))
    np.bitwise_or.at(mask, g, (1 << slot_g).astype(np.int32))
    return mask


def simulated_mesh(solid: SolidMesh, simplify: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vertices and triangles the device integrates, and their coplanar-edge masks: the solid's
    own, or with `simplify` its regions flat to within its flat_tolerance merged and, where that
    pays and the device need not hold the given vertices, its curved regions simplified within the
    same bound (meniscus.simplification)."""
    if solid.deforms:  # no edge may be skipped on a surface that bends
        return solid.vertices, solid.faces, np.zeros(len(solid.faces), dtype=np.int32)
    pairs = manifold_pairs(solid.faces)
    faces = merge_flat_patches(solid.vertices, solid.faces, solid.flat_tolerance, pairs) if simplify else solid.faces
    simplified = None if solid.follows_given or not simplify else simplify_within(
        solid.vertices, solid.faces, solid.flat_tolerance, solid.closed, len(faces))
    if simplified is not None:
        return *simplified, coplanar_interior_edges(*simplified)
    if faces is solid.faces:  # nothing merged: the pairs found above still hold
        mask = coplanar_interior_edges(solid.vertices, faces, coplanar_neighbours(solid.vertices, faces, pairs=pairs))
        return solid.vertices, faces, mask
    return solid.vertices, faces, coplanar_interior_edges(solid.vertices, faces)


class SolidSet:
    """Every solid of a scene merged into one device mesh with its BVH."""

    def __init__(self, solids: list[SolidMesh], device: str, simplify: bool = True) -> None:
        """simplify=False integrates the solids' triangles as given (tests, benchmarks)."""
        self.has_adhesion = any(s.adhesion > 0.0 for s in solids)
        self.solids = solids
        self.device = device
        if solids:
            points, simulated, masks = zip(*(simulated_mesh(s, simplify) for s in solids))
            offsets = np.cumsum([0] + [len(p) for p in points])
            verts = np.concatenate(points).astype(np.float32)
            faces = np.concatenate([f + o for f, o in zip(simulated, offsets[:-1])]).astype(np.int32)
            two_sided = np.concatenate([np.full(len(f), 0 if s.closed else 1, np.int32) for s, f in zip(solids, simulated)])
            skip = np.concatenate(masks)
            adhesion = np.concatenate([np.full(len(f), s.adhesion, np.float32) for s, f in zip(solids, simulated)])
            friction = np.concatenate([np.full(len(f), s.friction, np.float32) for s, f in zip(solids, simulated)])
        else:  # a single far-away triangle keeps the BVH valid; it is never within reach
            verts = np.array([[1e6, 1e6, 1e6], [1e6 + 1, 1e6, 1e6], [1e6, 1e6 + 1, 1e6]], np.float32)
            faces = np.array([[0, 1, 2]], np.int32)
            two_sided = np.ones(1, np.int32)
            skip = np.zeros(1, np.int32)
            adhesion = np.zeros(1, np.float32)
            friction = np.zeros(1, np.float32)
            offsets = np.zeros(1, np.int64)
        self.vertex_ranges = list(zip(offsets[:-1], offsets[1:]))  # each solid's vertices in `points`
        # whether they are a simplified copy's (meniscus.simplification), not the solid's own
        self.simplified = [own is not s.vertices for own, s in zip(points, solids)] if solids else []
        self.simulated_counts = [len(f) for f in simulated] if solids else []  # each solid's triangles on the device
        self.triangle_count = sum(len(s.faces) for s in solids)  # as given; the device holds device_triangles
        self.device_triangles = len(faces) if solids else 0
        self.points = wp.array(verts, dtype=wp.vec3, device=device)
        self.indices = wp.array(faces.ravel(), dtype=wp.int32, device=device)
        self.two_sided = wp.array(two_sided, dtype=wp.int32, device=device)
        self.skip_edges = wp.array(skip, dtype=wp.int32, device=device)
        self.adhesion = wp.array(adhesion, dtype=float, device=device)
        self.friction = wp.array(friction, dtype=float, device=device)
        self.displacement = wp.zeros(len(verts), dtype=wp.vec3, device=device)  # of each vertex over the last step
        self.mesh = wp.Mesh(points=self.points, indices=self.indices)

    @classmethod
    def from_scene(cls, scene: Scene, device: str) -> "SolidSet":
        solids = cls([build_solid(scene, i) for i in range(len(scene.model.solid))], device)
        for index, (solid, count) in enumerate(zip(solids.solids, solids.simulated_counts)):
            if count < FINE_MESH_TRIANGLES:
                continue
            area = 0.5 * float(normals_and_areas(solid.vertices, solid.faces)[1].sum())
            if area / count < (FINE_MESH_SIZE * scene.spacing) ** 2:
                kept = "" if scene.boundary_update == "when_moved" else (
                    '; solver.boundary_update = "when_moved" integrates them once a step, only where a particle has moved')
                warn(f"{scene.source}: solid[{index}]: {count} triangles simulated, {math.sqrt(area / count) / scene.spacing:.2f} "
                     f"d0 across on average: a particle near it integrates many of them; a larger flat_tolerance "
                     f"(now {scene.model.solid[index].flat_tolerance}, at most 0.1) merges and simplifies more, moving the surface by up to "
                     f"twice it{kept}")
        return solids
