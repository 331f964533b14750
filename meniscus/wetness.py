"""Wet traces: a per-vertex wetness in [0, 1] on the solids that ask for it (`wetness = true`).

Every step, each particle within one spacing d0 of such a solid wets the triangle nearest to it:
each corner rises to at least min(1, 2 b) for its barycentric weight b, so the vertices under a
drop read 1 and the trace has a soft edge one triangle wide. Every step the wetness first decays
by exp(-dt / drying_time) of its solid. The maximum is order-independent, so the result repeats
exactly. The solids' own triangles are used (not the merged flat regions the fluid integrates over),
so every vertex written with the mesh can be reached.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from meniscus.solids import SolidMesh

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)


@wp.kernel
def wet_nearest_triangle(x: wp.array(dtype=wp.vec3), mesh: wp.uint64, indices: wp.array(dtype=wp.int32),
                         reach: float, wetness: wp.array(dtype=float)):
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, x[i], reach)
    if not q.result:
        return
    bary = wp.vec3(q.u, q.v, 1.0 - q.u - q.v)  # weights of the triangle's corners 0, 1, 2
    for k in range(3):
        wp.atomic_max(wetness, indices[3 * q.face + k], wp.min(1.0, 2.0 * bary[k]))


@wp.kernel
def dry(wetness: wp.array(dtype=float), keep: wp.array(dtype=float)):
    i = wp.tid()
    wetness[i] = wetness[i] * keep[i]


class WetTraces:
    """The wetness of every vertex of the solids with `wetness = true`, on the device."""

    def __init__(self, solids: list[tuple[SolidMesh, float, tuple[int, int] | None]], solid_points: wp.array,
                 spacing: float, device: str) -> None:
        """`solids`: (solid, drying_time, its vertex range in `solid_points` when it moves, else None),
        the device vertices of every solid (a moving solid's are its own: meniscus.solids); nothing is
        allocated when the list is empty."""
        self.solids = [s for s, _, _ in solids]
        self.sources = [r for _, _, r in solids]
        self.solid_points = solid_points
        self.device = device
        self.reach = spacing
        self.ranges: list[tuple[int, int]] = []
        if not solids:
            return
        start, verts, faces, drying_times = 0, [], [], []
        for solid, drying, _ in solids:
            verts.append(solid.vertices)
            faces.append(solid.faces + start)
            drying_times.append((drying, len(solid.vertices)))
            self.ranges.append((start, start + len(solid.vertices)))
            start += len(solid.vertices)
        self.points = wp.array(np.concatenate(verts).astype(np.float32), dtype=wp.vec3, device=device)
        self.indices = wp.array(np.concatenate(faces).astype(np.int32).ravel(), dtype=wp.int32, device=device)
        self.mesh = wp.Mesh(points=self.points, indices=self.indices)
        self.drying_times = drying_times  # (drying time, vertices) of each solid
        self.keep: dict[float, wp.array] = {}  # per step length: what a step of drying keeps of the wetness
        self.wetness = wp.zeros(start, dtype=float, device=device)

    def __bool__(self) -> bool:
        return bool(self.solids)

    def follow(self) -> None:
        """Take the moving solids' vertices where they are now and refit the BVH."""
        for (a, b), source in zip(self.ranges, self.sources):
            if source is None:  # it stands still
                continue
            wp.copy(self.points, self.solid_points, a, int(source[0]), b - a)
        self.mesh.refit()

    def touch(self, x: wp.array, count: int) -> None:
        """Wet what the particles [0, count) touch (once a step)."""
        if count:
            wp.launch(wet_nearest_triangle, count, [x, self.mesh.id, self.indices, self.reach, self.wetness],
                      device=self.device)

    def dry(self, dt: float) -> None:
        """One step of drying: the wetness times exp(-dt / drying_time)."""
        keep = self.keep.get(dt)
        if keep is None:
            keep = np.concatenate([np.full(count, math.exp(-dt / drying)) for drying, count in self.drying_times])
            keep = wp.array(keep.astype(np.float32), dtype=float, device=self.device)
            self.keep[dt] = keep
        wp.launch(dry, self.wetness.shape[0], [self.wetness, keep], device=self.device)

    def state_dict(self, n: int) -> dict[str, np.ndarray]:
        """The wetness of every tracked vertex (meniscus.state.StatePart)."""
        return {"wetness": self.wetness.numpy().copy() if self else np.zeros(0, np.float32)}

    def load_state_dict(self, state: dict[str, np.ndarray], n: int) -> None:
        """The wetness back, on the solids where they are now (moved to the state's time first)."""
        if self:
            self.follow()
            self.wetness.assign(state["wetness"])

    def per_solid(self) -> dict[str, np.ndarray]:
        """Each tracked solid's vertex wetness (one read from the device)."""
        values = self.wetness.numpy()
        return {s.name: values[a:b].copy() for s, (a, b) in zip(self.solids, self.ranges)}
