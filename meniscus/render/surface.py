"""The liquid's surface from its particles (pysplashsurf: SPH colour field, marching cubes, smoothing)."""

from __future__ import annotations

import numpy as np
import pysplashsurf

MIN_PARTICLES = 4  # fewer make no surface worth drawing (and nothing to reconstruct)
SUPPORT_SPACINGS = 2.4  # the colour field's support in d0 (reconstruct_surface); in particle radii the smoothing length is the same number


def _empty() -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64)


def _outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces wound so that normals point out of the liquid (a dielectric needs to know its inside)."""
    a, b, c = (vertices[faces[:, k]].astype(np.float64) for k in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum()
    return faces if volume >= 0.0 else faces[:, ::-1].copy()


def reconstruct_surface(positions: np.ndarray, particle_spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh (vertices float32 (V, 3), faces int64 (F, 3)) of the liquid; empty for < 4 particles.

    pysplashsurf takes the smoothing length and the cube size in multiples of the particle radius,
    not in metres: absolute values give thousands of micro-blobs. Its colour field's compact
    support (twice the smoothing length) is SUPPORT_SPACINGS d0, the simulation's own kernel
    support at the default smoothing ratio: a narrower field resolves the particles' own
    arrangement, which at a disordered free surface shows as dents."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(positions) < MIN_PARTICLES:
        return _empty()
    mesh, _ = pysplashsurf.reconstruction_pipeline(
        positions, particle_radius=0.5 * particle_spacing, smoothing_length=SUPPORT_SPACINGS, cube_size=0.75,
        iso_surface_threshold=0.6, mesh_cleanup=True, mesh_smoothing_iters=25, mesh_smoothing_weights=True,
    )
    vertices = np.asarray(mesh.mesh.vertices, dtype=np.float32)
    faces = np.asarray(mesh.mesh.triangles, dtype=np.int64)
    if len(faces) == 0:
        return _empty()
    return vertices, _outward(vertices, faces)
