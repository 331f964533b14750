"""Moving solids: keyframed rigid motion and mesh sequences, and how the fluid feels them.

Before each step the solids are put where they are at its end (on the device: a rigid transform
of the placed vertices, or a blend of two sequence files), each vertex keeping its displacement
over the step, and the BVH is refitted. `follow_solids` then lets the fluid feel that motion:
  - a particle the surface would overtake (it moves towards the particle by more than the
    particle's distance) is carried ahead of it: the continuous collisions of the step need a
    start on the allowed side of the moved surface, and the carry enters the particle's velocity;
  - in contact (within d0), `friction` removes that share of the velocity relative to the solid
    along the surface (1: no-slip), for still solids too.
A surface moving away does not pull particles: only adhesion (the energy) holds them.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from meniscus.backend.parallel import chunk_item
from meniscus.scene import Scene, SceneError
from meniscus.solids import SolidSet, load_mesh_file, place, rotation_matrix
from meniscus.collision import face_normal
from meniscus.params import SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)


@wp.kernel
def move_rigid(rest: wp.array(dtype=wp.vec3), first: int, turn: wp.mat33, shift: wp.vec3,
               points: wp.array(dtype=wp.vec3), displacement: wp.array(dtype=wp.vec3)):
    i = first + wp.tid()
    p = turn * rest[i] + shift
    displacement[i] = p - points[i]
    points[i] = p


@wp.kernel
def move_blend(key_a: wp.array(dtype=wp.vec3), key_b: wp.array(dtype=wp.vec3), alpha: float, first: int,
               points: wp.array(dtype=wp.vec3), displacement: wp.array(dtype=wp.vec3)):
    k = wp.tid()
    i = first + k
    p = key_a[k] * (1.0 - alpha) + key_b[k] * alpha
    displacement[i] = p - points[i]
    points[i] = p


@wp.kernel
def follow_solids(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), S: SolidParams, reach: float,
                  contact: float, gap: float, inv_dt: float, carry: wp.array(dtype=wp.vec3), chunks: int, chunk: int):
    """carry[i]: how far particle i was moved ahead of a surface; v[i] loses friction x its slip."""
    i = chunk_item(wp.tid(), chunk, chunks)
    carry[i] = wp.vec3()
    xi = x[i]
    q = wp.mesh_query_point_no_sign(S.mesh, xi, reach)
    if not q.result:
        return
    f = q.face
    a, b, c = S.indices[3 * f], S.indices[3 * f + 1], S.indices[3 * f + 2]
    w = wp.vec3(q.u, q.v, 1.0 - q.u - q.v)
    moved = w[0] * S.displacement[a] + w[1] * S.displacement[b] + w[2] * S.displacement[c]
    pa, pb, pc = S.points[a], S.points[b], S.points[c]
    n = face_normal(S, f)
    before = w[0] * pa + w[1] * pb + w[2] * pc - moved  # the nearest surface point where it was
    side = wp.dot(xi - before, n)
    if side < 0.0:
        n = -n
        side = -side
    towards = wp.dot(moved, n)
    push = towards + gap - side
    if push > 0.0:
        carry[i] = push * n
        x[i] = xi + push * n
    fr = S.friction[f]
    if fr > 0.0 and side - towards < contact:
        slip = v[i] - moved * inv_dt
        v[i] = v[i] - fr * (slip - wp.dot(slip, n) * n)


class KeyframedPose:
    """A rigid motion over time from keyframes: translation linear, rotation by slerp, held at the ends."""

    def __init__(self, keyframes: list, pivot: np.ndarray) -> None:
        from scipy.spatial.transform import Rotation, Slerp  # here: scipy.spatial takes 0.3 s to import, a still scene needs none

        self.times = np.array([k.time for k in keyframes])
        self.shifts = np.array([k.translation for k in keyframes], dtype=np.float64)
        self.rotations = Rotation.from_matrix(np.stack([rotation_matrix(k.rotation) for k in keyframes]))
        self.slerp = Slerp(self.times, self.rotations) if len(keyframes) > 1 else None
        self.pivot = pivot

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(R, s) with world = R placed + s at time t."""
        t = float(np.clip(t, self.times[0], self.times[-1]))
        rot = (self.slerp([t]) if self.slerp is not None else self.rotations[:1]).as_matrix()[0]
        shift = np.array([np.interp(t, self.times, self.shifts[:, k]) for k in range(3)])
        return rot, self.pivot + shift - rot @ self.pivot


class MeshSequence:
    """One file per sequence frame, blended linearly in time; the last file holds after the end."""

    def __init__(self, scene: Scene, index: int, rest: np.ndarray, device: str) -> None:
        self.scene, self.index, self.device = scene, index, device
        spec = scene.model.solid[index]
        self.rate = spec.sequence_rate or scene.model.simulation.frame_rate
        self.count = len(rest)
        self.loaded: dict[int, wp.array] = {}
        self.last: int | None = None  # the index of the last file, once a missing one has been met
        self.change: tuple[int, float] = (-1, 0.0)  # (file k, largest vertex move from file k to k + 1)

    def key(self, frame: int) -> wp.array:
        """File `frame` on the device (read once; only the two in use are kept)."""
        if self.last is not None:
            frame = min(frame, self.last)
        if frame not in self.loaded:
            path = self.scene.sequence_file(self.index, frame)
            if not path.is_file():
                if frame == 0:
                    raise SceneError(f"{path}: missing")
                self.last = frame - 1
                return self.key(frame - 1)
            where = f"{self.scene.source}: solid[{self.index}].mesh_sequence"
            verts = place(self.scene.model.solid[self.index], load_mesh_file(str(path), where).vertices)
            if len(verts) != self.count:
                raise SceneError(f"{where}: {path} has {len(verts)} vertices, the first file {self.count}; "
                                 "a sequence keeps one topology")
            for old in [k for k in self.loaded if k < frame - 1]:
                del self.loaded[old]
            self.loaded[frame] = wp.array(verts.astype(np.float32), dtype=wp.vec3, device=self.device)
        return self.loaded[frame]

    def largest_change(self, t: float) -> float:
        """The largest vertex move between the two files in use at t (read once per file)."""
        k = int(math.floor(t * self.rate + 1e-9))
        if self.change[0] != k:
            a, b, _ = self.at(t)
            self.change = (k, float(np.linalg.norm(b.numpy() - a.numpy(), axis=1).max()))
        return self.change[1]

    def at(self, t: float) -> tuple[wp.array, wp.array, float]:
        f = t * self.rate
        k = int(math.floor(f + 1e-9))
        return self.key(k), self.key(k + 1), f - k


class SolidMotion:
    """Puts every moving solid where it is at a given time, on the device, and refits the BVH."""

    def __init__(self, scene: Scene, solids: SolidSet) -> None:
        self.solids = solids
        self.device = solids.device
        self.rest = wp.clone(solids.points)
        self.poses: list[tuple[int, int, KeyframedPose, float]] = []  # first vertex, count, pose, radius
        self.sequences: list[tuple[int, MeshSequence]] = []
        self.moving_solids = {i for i, spec in enumerate(scene.model.solid) if spec.motion or spec.mesh_sequence}
        self.pose_of: dict[int, KeyframedPose] = {}  # by solid
        self.time = 0.0  # where the solids were placed last
        for i, (spec, solid, (a, b)) in enumerate(zip(scene.model.solid, solids.solids, solids.vertex_ranges)):
            if spec.motion:
                pivot = np.asarray(spec.pivot if spec.pivot is not None else solid.vertices.mean(axis=0))
                radius = float(np.linalg.norm(solid.vertices - pivot, axis=1).max())
                self.pose_of[i] = KeyframedPose(spec.motion, pivot)
                self.poses.append((int(a), int(b - a), self.pose_of[i], radius))
            elif spec.mesh_sequence:
                self.sequences.append((int(a), MeshSequence(scene, i, solid.vertices, self.device)))
        self.friction = any(s.friction > 0.0 for s in solids.solids)
        self.largest_move = 0.0  # a bound on any vertex's displacement over the last move

    @property
    def moving(self) -> bool:
        return bool(self.poses or self.sequences)

    @property
    def active(self) -> bool:
        """Whether a step needs `follow_solids`."""
        return self.moving or self.friction

    def move_to(self, t: float, previous: float | None) -> None:
        """Place the moving solids at time t; displacements are from where they were (at `previous`)."""
        self.largest_move = 0.0
        self.time = t
        for first, count, pose, radius in self.poses:
            rot, shift = pose.at(t)
            if previous is not None:
                rot0, shift0 = pose.at(previous)
                self.largest_move = max(self.largest_move, float(np.linalg.norm(rot - rot0, 2)) * (
                    radius + float(np.linalg.norm(pose.pivot))) + float(np.linalg.norm(shift - shift0)))
            wp.launch(move_rigid, count, [self.rest, first, wp.mat33(*rot.ravel()), wp.vec3(*shift),
                                          self.solids.points, self.solids.displacement], device=self.device)
        for first, seq in self.sequences:
            key_a, key_b, alpha = seq.at(t)
            span = seq.rate * (t - previous) if previous is not None else 1.0
            wp.launch(move_blend, seq.count, [key_a, key_b, alpha, first, self.solids.points,
                                              self.solids.displacement], device=self.device)
            self.largest_move = max(self.largest_move, seq.largest_change(t) * max(span, 0.0) * 2.0)
        if previous is None:
            self.solids.displacement.zero_()
        if self.moving:
            self.solids.mesh.refit()

    def points_of(self, index: int) -> np.ndarray:
        """Moving solid `index`'s given vertices where they are now (those of its simplified copy move on
        the device: its given ones are placed here by the same pose)."""
        if self.solids.simplified[index]:
            rot, shift = self.pose_of[index].at(self.time)
            return self.solids.solids[index].vertices @ rot.T + shift
        a, b = self.solids.vertex_ranges[index]
        return self.solids.points[int(a):int(b)].numpy().astype(np.float64)  # reads only this solid
