"""Initial particles: lattice samples of each fluid block, minus what solids occupy."""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.scene import FluidBlock, Scene, SceneError
from meniscus.mesh_repair import repair, why_not_closed
from meniscus.solids import SolidSet, load_mesh_file
from meniscus.objective.solid_terms import solid_integrals
from meniscus.params import SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)


def lattice_in_box(lower: np.ndarray, upper: np.ndarray, spacing: float) -> np.ndarray:
    """Cell centres of a cubic lattice filling [lower, upper]: the outer layer sits d0/2 inside."""
    counts = np.maximum(np.floor((upper - lower) / spacing + 1e-6).astype(int), 0)
    axes = [lower[k] + spacing * (np.arange(counts[k]) + 0.5) for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([a.ravel() for a in g])


MAX_PARTICLES = 10_000_000  # about 1 kB of device memory each (neighbour lists included)


def refuse_oversized(block: FluidBlock, scene: Scene, index: int) -> None:
    """Refuse a block whose lattice would not fit in memory, before a single array is made."""
    d0 = scene.spacing
    if block.shape == "sphere":
        estimate = block.particles if block.particles is not None else 4.19 * (block.radius / d0) ** 3
    elif block.shape == "box":
        estimate = float(np.prod(np.asarray(block.size) / d0))
    else:
        return  # a mesh is refused by its bounding box in sample_block
    if estimate > MAX_PARTICLES:
        raise SceneError(f"{scene.source}: fluid[{index}]: would hold about {estimate:.3g} particles, more than "
                         f"{MAX_PARTICLES:.0e}; make it smaller or raise simulation.particle_spacing")


def sample_block(block: FluidBlock, scene: Scene, index: int) -> np.ndarray:
    d0 = scene.spacing
    refuse_oversized(block, scene, index)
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
    where = f"{scene.source}: fluid[{index}]"
    loaded = load_mesh_file(str(scene.resolve(block.mesh)), where)
    mesh = repair(np.asarray(loaded.vertices, np.float64) + c, np.asarray(loaded.faces, np.int64), where, d0)
    if not mesh.is_watertight:
        raise SceneError(f"{where}.mesh: a fluid mesh must be closed; this one has {why_not_closed(mesh)}")
    if np.prod(mesh.extents / d0) > MAX_PARTICLES:
        raise SceneError(f"{where}.mesh: its bounding box holds more than {MAX_PARTICLES:.0e} particles; "
                         "scale it down or raise simulation.particle_spacing")
    pts = lattice_in_box(mesh.bounds[0], mesh.bounds[1], d0)
    return pts[inside_closed_mesh(mesh.vertices, mesh.faces, pts)]


@wp.kernel
def _winding_inside(mesh: wp.uint64, x: wp.array(dtype=wp.vec3), far: float, out: wp.array(dtype=wp.int32)):
    q = wp.mesh_query_point_sign_winding_number(mesh, x[wp.tid()], far, 2.0, 0.5)
    out[wp.tid()] = wp.where(q.result and q.sign < 0.0, 1, 0)


def inside_closed_mesh(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Which points lie inside a closed mesh (generalised winding number, robust to small defects)."""
    origin = vertices.mean(axis=0)  # float32 resolves best near 0
    pts = wp.array((vertices - origin).astype(np.float32), dtype=wp.vec3, device="cpu")
    idx = wp.array(faces.astype(np.int32).ravel(), dtype=wp.int32, device="cpu")
    mesh = wp.Mesh(points=pts, indices=idx, support_winding_number=True)
    x = wp.array((points - origin).astype(np.float32), dtype=wp.vec3, device="cpu")
    out = wp.zeros(len(points), dtype=wp.int32, device="cpu")
    far = 2.0 * float(np.linalg.norm(np.ptp(vertices, axis=0))) + 1.0
    wp.launch(_winding_inside, len(points), [mesh.id, x, far, out], device="cpu")
    return out.numpy().astype(bool)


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


def inside_closed_solids(scene: Scene, solids: SolidSet, pts: np.ndarray, index: int) -> np.ndarray:
    """Which of fluid block `index`'s points lie inside a closed solid that is not a container.

    The solid's triangles are felt within a kernel support of them only, so liquid deep inside a
    closed solid would not feel the solid at all: a block lying wholly inside one is refused (the
    user most likely meant a container), and the points of a block that overlaps one are left out."""
    inside = np.zeros(len(pts), dtype=bool)
    for j, (spec, solid) in enumerate(zip(scene.model.solid, solids.solids)):
        if not solid.closed or spec.container or not len(pts):
            continue
        here = inside_closed_mesh(solid.vertices, solid.faces, pts)
        if here.all():
            raise SceneError(f"{scene.source}: fluid[{index}]: lies inside solid[{j}] ({solid.name!r}), a closed mesh "
                             "whose inside is solid; to hold liquid inside it, set container = true on that solid")
        inside |= here
    return inside


def seed_particles(scene: Scene, solids: SolidSet, solid_params: SolidParams) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of every fluid block, without points inside or touching solids."""
    positions, velocities = [], []
    for i, block in enumerate(scene.model.fluid):
        pts = sample_block(block, scene, i)
        pts = pts[~inside_closed_solids(scene, solids, pts, i)]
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
    if len(x) == 0 and not scene.model.emitter:
        raise SceneError(f"{scene.source}: fluid: the fluid blocks hold no particles outside the solids")
    return x, v
