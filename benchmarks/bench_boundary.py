"""Cost of the exact boundary integrals on a fine curved mesh: the face of scenes/teardrops.toml.

Run: .venv/bin/python -m benchmarks.bench_boundary [points] [repeats] [colour_support]
(defaults 20000 5 and the scenes' default colour support, 0.625 h: Psi's support 1.25 h). Points
are placed 0.2-1.0 d0 off the skin (where a tear's particles are), and one kernel evaluates Phi, N
and the adhesion integrals at each; reported: ns per point and per triangle within reach (the
larger of the two supports), and a checksum of the results (to compare two versions of the integrals).
One thread.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import trimesh
import warp as wp

from meniscus.boundary import BoundaryTerms, boundary_integrals
from meniscus.scene import COLOUR_SUPPORT
from meniscus.surface_kernel import PsiKernel, psi_kernel
from meniscus.face import procedural_head
from meniscus.warp_start import init_warp

D0 = 0.001  # the teardrops scene's particle spacing
H = 2.4 * D0


@wp.kernel
def evaluate(x: wp.array(dtype=wp.vec3), mesh: wp.uint64, points: wp.array(dtype=wp.vec3), indices: wp.array(dtype=wp.int32),
             two_sided: wp.array(dtype=wp.int32), skip: wp.array(dtype=wp.int32), adhesion: wp.array(dtype=float),
             h: float, K: PsiKernel, out: wp.array(dtype=BoundaryTerms)):
    i = wp.tid()
    out[i] = boundary_integrals(x[i], mesh, points, indices, two_sided, skip, adhesion, h, K)


@wp.kernel
def count_in_reach(x: wp.array(dtype=wp.vec3), mesh: wp.uint64, h: float, out: wp.array(dtype=wp.int32)):
    i = wp.tid()
    ext = wp.vec3(h, h, h)
    query = wp.mesh_query_aabb(mesh, x[i] - ext, x[i] + ext)
    f = int(0)
    n = int(0)
    while wp.mesh_query_aabb_next(query, f):
        n += 1
    out[i] = n


class FaceIntegrals:
    """The face of the teardrops scene on the CPU, every triangle with unit adhesion, and the
    boundary integrals at given points (Psi at `colour_support`)."""

    def __init__(self, colour_support: float = COLOUR_SUPPORT) -> None:
        init_warp()
        head = procedural_head()
        self.mesh = trimesh.Trimesh(head.vertices, head.faces, process=False)
        self.points = wp.array(self.mesh.vertices.astype(np.float32), dtype=wp.vec3)
        self.indices = wp.array(self.mesh.faces.astype(np.int32).ravel(), dtype=wp.int32)
        self.bvh = wp.Mesh(points=self.points, indices=self.indices)
        self.zeros = wp.zeros(len(self.mesh.faces), dtype=wp.int32)
        self.adhesion = wp.full(len(self.mesh.faces), 1.0, dtype=float)
        self.psi = psi_kernel(2.0 * colour_support * H, "cpu")

    def arguments(self, x: wp.array, out: wp.array) -> list:
        """The `evaluate` kernel's arguments for points x, results into out."""
        return [x, self.bvh.id, self.points, self.indices, self.zeros, self.zeros, self.adhesion, H, self.psi, out]

    def terms(self, x: np.ndarray) -> np.ndarray:
        """BoundaryTerms (as a numpy record array) at the points x (N, 3)."""
        out = wp.zeros(len(x), dtype=BoundaryTerms)
        wp.launch(evaluate, len(x), self.arguments(wp.array(x.astype(np.float32), dtype=wp.vec3), out))
        return out.numpy()


def main(count: int = 20000, repeats: int = 5, colour_support: float = COLOUR_SUPPORT) -> dict:
    face = FaceIntegrals(colour_support)
    mesh = face.mesh
    rng = np.random.default_rng(7)
    samples, faces = trimesh.sample.sample_surface(mesh, count, seed=7)
    offset = mesh.face_normals[faces] * (rng.uniform(0.2, 1.0, count)[:, None] * D0)
    x = wp.array((samples + offset).astype(np.float32), dtype=wp.vec3)
    out = wp.zeros(count, dtype=BoundaryTerms)
    reach = wp.zeros(count, dtype=wp.int32)
    wp.launch(count_in_reach, count, [x, face.bvh.id, max(1.0, 2.0 * colour_support) * H, reach])
    args = face.arguments(x, out)
    wp.launch(evaluate, count, args)
    t0 = time.perf_counter()
    for _ in range(repeats):
        wp.launch(evaluate, count, args)
    seconds = (time.perf_counter() - t0) / repeats
    terms = out.numpy()
    per_point = seconds / count
    return {
        "points": count, "triangles_in_reach_mean": round(float(reach.numpy().mean()), 1),
        "ns_per_point": round(per_point * 1e9), "ns_per_triangle": round(per_point * 1e9 / reach.numpy().mean(), 1),
        "phi_sum": float(terms["phi"].sum()), "adhesion_sum": float(terms["adhesion"].sum()),
    }


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:3]), *(float(a) for a in sys.argv[3:4]))))
