"""Initial particles: lattice samples of each fluid block, minus what solids occupy."""

from __future__ import annotations

import numpy as np
import trimesh
import warp as wp

from meniscus.scene import FluidBlock, Scene, SceneError
from meniscus.solids import SolidSet, load_mesh_file
from meniscus.solver import SolidParams, solid_integrals


def lattice_in_box(lower: np.ndarray, upper: np.ndarray, spacing: float) -> np.ndarray:
    """Cell centres of a cubic lattice filling [lower, upper]: the outer layer sits d0/2 inside."""
    counts = np.maximum(np.floor((upper - lower) / spacing + 1e-6).astype(int), 0)
    axes = [lower[k] + spacing * (np.arange(counts[k]) + 0.5) for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([a.ravel() for a in g])


def sample_block(block: FluidBlock, scene: Scene, index: int) -> np.ndarray:
    d0 = scene.spacing
    c = np.asarray(block.center, dtype=np.float64)
    if block.shape == "box":
        half = np.asarray(block.size) / 2
        return lattice_in_box(c - half, c + half, d0)
    if block.shape == "sphere":
        if block.particles is not None:  # the N lattice points nearest the centre (ties in lattice order)
            n = int(np.ceil((3 * block.particles / (4 * np.pi)) ** (1 / 3))) + 2
        else:
            n = int(np.ceil(block.radius / d0)) + 1
        k = np.arange(-n, n + 1) * d0
        g = np.meshgrid(k, k, k, indexing="ij")
        pts = np.column_stack([a.ravel() for a in g])
        dist = np.linalg.norm(pts, axis=1)
        if block.particles is not None:
            return pts[np.argsort(dist, kind="stable")[: block.particles]] + c
        return pts[dist <= block.radius + 1e-9] + c
    mesh = load_mesh_file(str(scene.resolve(block.mesh)), f"{scene.source}: fluid[{index}]")
    if not mesh.is_watertight:
        raise SceneError(f"{scene.source}: fluid[{index}].mesh: a fluid mesh must be closed (watertight)")
    mesh = trimesh.Trimesh(np.asarray(mesh.vertices) + c, mesh.faces)
    pts = lattice_in_box(mesh.bounds[0], mesh.bounds[1], d0)
    return pts[mesh.contains(pts)]


@wp.kernel
def _blocked_by_solids(x: wp.array(dtype=wp.vec3), S: SolidParams, h: float, min_dist: float, out: wp.array(dtype=wp.int32)):
    i = wp.tid()
    b = solid_integrals(x[i], S, h)
    blocked = int(0)
    if b.phi > 0.5:  # more than half the support is solid: the point is inside a solid
        blocked = 1
    q = wp.mesh_query_point_no_sign(S.mesh, x[i], min_dist)
    if q.result:
        blocked = 1
    out[i] = blocked


def seed_particles(scene: Scene, solids: SolidSet, solid_params: SolidParams) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of every fluid block, without points inside or touching solids."""
    positions, velocities = [], []
    for i, block in enumerate(scene.model.fluid):
        pts = sample_block(block, scene, i)
        positions.append(pts)
        velocities.append(np.tile(np.asarray(block.velocity), (len(pts), 1)))
    x = np.concatenate(positions).astype(np.float32) if positions else np.zeros((0, 3), np.float32)
    v = np.concatenate(velocities).astype(np.float32) if velocities else np.zeros((0, 3), np.float32)
    if solids.triangle_count and len(x):
        flags = wp.zeros(len(x), dtype=wp.int32, device=solids.device)
        xd = wp.array(x, dtype=wp.vec3, device=solids.device)
        wp.launch(_blocked_by_solids, len(x), [xd, solid_params, scene.support, 0.45 * scene.spacing, flags], device=solids.device)
        keep = flags.numpy() == 0
        x, v = x[keep], v[keep]
    if len(x) == 0:
        raise SceneError(f"{scene.source}: fluid: the fluid blocks hold no particles outside the solids")
    return x, v
