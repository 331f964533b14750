"""Emitters and sinks: the fluid's particle count changes during a run.

Device arrays are allocated once for the most particles a run can hold (the initial fluid plus
every emitter's budget); particles [0, count) are alive. An emitter is a disc nozzle that lets in
one layer of lattice points every time the liquid behind it has advanced one spacing d0, so the
inflow has the rest density and exactly the nozzle's rate (speed x area). A layer point is left
out where a particle is already closer than OVERLAP d0 (a drop sitting on the nozzle is not
overfilled). Sinks remove particles once a frame; the survivors are packed in their old order.
Both read one integer back from the device per event (a layer or a frame), never per particle.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from meniscus.scene import Emitter, Scene, Sink

OVERLAP = 0.8  # a layer point closer than this many d0 to a living particle is not emitted


def disc_lattice(radius: float, spacing: float) -> np.ndarray:
    """Points of a square lattice of pitch `spacing` inside a disc, in the disc's (u, v) plane."""
    k = int(math.floor(radius / spacing))
    g = np.arange(-k, k + 1) * spacing
    u, v = np.meshgrid(g, g, indexing="ij")
    inside = u**2 + v**2 <= radius**2 + 1e-12 * spacing**2
    pts = np.column_stack([u[inside], v[inside]])
    return pts if len(pts) else np.zeros((1, 2))  # a nozzle narrower than d0 still lets in one file


def disc_frame(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An orthonormal (u, v, n) with n along `direction`."""
    n = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u), n


class Nozzle:
    """One emitter's schedule: which layers are due by a given time, and where they are then."""

    def __init__(self, spec: Emitter, spacing: float, end_time: float) -> None:
        u, v, n = disc_frame(np.asarray(spec.direction, dtype=np.float64))
        self.offsets = disc_lattice(spec.radius, spacing) @ np.stack([u, v])  # (K, 3)
        self.center = np.asarray(spec.center, dtype=np.float64)
        self.normal = n
        self.speed = spec.speed
        self.start = spec.start
        self.period = spacing / spec.speed  # seconds between layers
        stop = end_time if spec.stop is None else spec.stop
        self.layers_total = max(0, math.ceil((stop - spec.start) / self.period - 1e-9))
        self.budget = min(spec.particles or 10**9, self.layers_total * len(self.offsets))
        self.layers = 0  # layers let in so far
        self.emitted = 0  # particles let in so far

    def due(self, time: float) -> np.ndarray:
        """Points of every layer due by `time` (at most the budget left), each moved on since its time."""
        due = min(self.layers_total, math.floor((time - self.start) / self.period + 1e-9) + 1) if time >= self.start else 0
        if due <= self.layers or self.emitted >= self.budget:
            return np.zeros((0, 3))
        ages = time - (self.start + self.period * np.arange(self.layers, due))
        self.layers = due
        pts = self.center + (ages * self.speed)[:, None, None] * self.normal + self.offsets[None]
        return pts.reshape(-1, 3)[: self.budget - self.emitted]


@wp.kernel
def clear_of_fluid(x: wp.array(dtype=wp.vec3), count: int, points: wp.array(dtype=wp.vec3), min_dist: float,
                   free: wp.array(dtype=wp.int32)):
    """free[c] = 1 when no living particle lies within min_dist of candidate c."""
    c = wp.tid()
    p = points[c]
    free[c] = 1
    for j in range(count):
        if wp.length_sq(x[j] - p) < min_dist * min_dist:
            free[c] = 0
            return


@wp.kernel
def append_free(points: wp.array(dtype=wp.vec3), free: wp.array(dtype=wp.int32), slot: wp.array(dtype=wp.int32),
                velocity: wp.vec3, count: int, x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
                correction: wp.array(dtype=wp.vec3)):
    c = wp.tid()
    if free[c] != 0:
        i = count + slot[c]
        x[i] = points[c]
        v[i] = velocity
        correction[i] = wp.vec3()


@wp.kernel
def sink_keep(x: wp.array(dtype=wp.vec3), kind: int, center: wp.vec3, extent: wp.vec3, remove_inside: int,
              keep: wp.array(dtype=wp.int32)):
    """kind 0: box of half-size `extent`; kind 1: plane through center with normal `extent`."""
    i = wp.tid()
    d = x[i] - center
    if kind == 1:
        if wp.dot(d, extent) < 0.0:
            keep[i] = 0
        return
    inside = wp.abs(d[0]) <= extent[0] and wp.abs(d[1]) <= extent[1] and wp.abs(d[2]) <= extent[2]
    if inside == (remove_inside != 0):
        keep[i] = 0


@wp.kernel
def pack_vec3(src: wp.array(dtype=wp.vec3), keep: wp.array(dtype=wp.int32), slot: wp.array(dtype=wp.int32),
              dst: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    if keep[i] != 0:
        dst[slot[i]] = src[i]


@wp.kernel
def scan_total(flags: wp.array(dtype=wp.int32), slots: wp.array(dtype=wp.int32), last: int,
               total: wp.array(dtype=wp.int32)):
    total[0] = slots[last] + flags[last]


class ParticleSources:
    """The emitters and sinks of a scene, acting on a Simulation's alive range."""

    def __init__(self, scene: Scene, device: str) -> None:
        d0 = scene.spacing
        end = scene.model.simulation.frames * scene.frame_dt
        self.device = device
        self.min_dist = OVERLAP * d0
        self.nozzles = [Nozzle(spec, d0, end) for spec in scene.model.emitter]
        self.velocities = [wp.vec3(*(n.normal * n.speed)) for n in self.nozzles]
        self.sinks: list[Sink] = list(scene.model.sink)
        layer_most = max((len(n.offsets) * (1 + math.ceil(scene.model.simulation.time_step / n.period))
                          for n in self.nozzles), default=1)
        self.layer_most = layer_most

    def reserve(self, capacity: int) -> None:
        """Allocate the work arrays for at most `capacity` particles (once, before the first step)."""
        self.points = wp.zeros(self.layer_most, dtype=wp.vec3, device=self.device)
        self.free = wp.zeros(self.layer_most, dtype=wp.int32, device=self.device)
        self.slots = wp.zeros(max(self.layer_most, capacity), dtype=wp.int32, device=self.device)
        self.keep = wp.zeros(capacity, dtype=wp.int32, device=self.device)
        self.total = wp.zeros(1, dtype=wp.int32, device=self.device)

    @property
    def budget(self) -> int:
        """The most particles the emitters add over the run."""
        return sum(n.budget for n in self.nozzles)

    def emit(self, time: float, count: int, x: wp.array, v: wp.array, correction: wp.array) -> int:
        """Let in every layer due by `time`; returns the new count."""
        for nozzle, velocity in zip(self.nozzles, self.velocities):
            pts = nozzle.due(time)
            if not len(pts):
                continue
            k = len(pts)
            if k > self.points.shape[0]:  # a step longer than planned for (a resumed run with a new time step)
                self.points = wp.zeros(k, dtype=wp.vec3, device=self.device)
                self.free = wp.zeros(k, dtype=wp.int32, device=self.device)
                self.slots = wp.zeros(max(k, self.keep.shape[0]), dtype=wp.int32, device=self.device)
            points = self.points[:k]
            points.assign(pts.astype(np.float32))
            wp.launch(clear_of_fluid, k, [x, count, points, self.min_dist, self.free], device=self.device)
            added = self._scan(self.free, k)
            wp.launch(append_free, k, [points, self.free, self.slots, velocity, count, x, v, correction],
                      device=self.device)
            nozzle.emitted += added
            count += added
        return count

    def drain(self, count: int, arrays: list[wp.array], scratch: wp.array) -> int:
        """Remove what the sinks catch from [0, count) of every array (the first is the positions),
        packing the survivors in their old order through `scratch`; returns the new count."""
        if not self.sinks or count == 0:
            return count
        keep = self.keep[:count]
        keep.fill_(1)
        for sink in self.sinks:
            kind = 0 if sink.shape == "box" else 1
            extent = wp.vec3(*(np.asarray(sink.size) / 2.0)) if kind == 0 else wp.vec3(*sink.normal)
            wp.launch(sink_keep, count, [arrays[0], kind, wp.vec3(*sink.center), extent,
                                         int(sink.remove == "inside"), keep], device=self.device)
        kept = self._scan(keep, count)
        if kept == count:
            return count
        for arr in arrays:
            wp.launch(pack_vec3, count, [arr, keep, self.slots, scratch], device=self.device)
            wp.copy(arr, scratch, 0, 0, kept)
        return kept

    def _scan(self, flags: wp.array, n: int) -> int:
        """Exclusive scan of flags[:n] into self.slots; returns the number of set flags."""
        slots = self.slots[:n]
        wp.utils.array_scan(flags[:n], slots, inclusive=False)
        wp.launch(scan_total, 1, [flags, slots, n - 1, self.total], device=self.device)
        return int(self.total.numpy()[0])

    # --- checkpoints ----------------------------------------------------------------------
    def state(self) -> np.ndarray:
        return np.array([[n.layers, n.emitted] for n in self.nozzles], dtype=np.int64).reshape(-1, 2)

    def restore(self, state: np.ndarray) -> None:
        for nozzle, (layers, emitted) in zip(self.nozzles, state):
            nozzle.layers, nozzle.emitted = int(layers), int(emitted)
