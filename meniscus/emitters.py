"""Emitters and sinks: the fluid's particle count changes during a run.

Device arrays are allocated once for the most particles a run can hold (the initial fluid plus
every emitter's budget); particles [0, count) are alive. An emitter is a disc nozzle that lets in
one layer of lattice points every time the liquid behind it has advanced one spacing d0, so the
inflow has the rest density and exactly the nozzle's rate (speed x area). A layer point is left
out where a particle is already closer than OVERLAP d0 (a drop sitting on the nozzle is not
overfilled). The layer points are made on the device from the nozzle's lattice (uploaded once),
and the overlap test costs one pass over the particles per event: each particle finds the at
most four lattice points near it by rounding. Sinks remove particles once a frame; the survivors
are packed in their old order. Both read one integer back from the device per event (a layer or
a frame), never per particle.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import warp as wp

from meniscus.scene import Emitter, Scene, Sink

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

OVERLAP = 0.8  # a layer point closer than this many d0 to a living particle is not emitted


def disc_lattice_indices(radius: float, spacing: float) -> np.ndarray:
    """Integer (a, b) of the square lattice points inside a disc: the point is (a, b) * spacing."""
    k = int(math.floor(radius / spacing))
    g = np.arange(-k, k + 1)
    a, b = np.meshgrid(g, g, indexing="ij")
    inside = (a * spacing) ** 2 + (b * spacing) ** 2 <= radius**2 + 1e-12 * spacing**2
    ab = np.column_stack([a[inside], b[inside]])
    return ab if len(ab) else np.zeros((1, 2), dtype=np.int64)  # a nozzle narrower than d0 still lets in one file


def disc_lattice(radius: float, spacing: float) -> np.ndarray:
    """Points of a square lattice of pitch `spacing` inside a disc, in the disc's (u, v) plane."""
    return disc_lattice_indices(radius, spacing) * spacing


def lattice_lookup(ab: np.ndarray) -> tuple[np.ndarray, int]:
    """(table, k): table[(a + k) * (2k + 1) + (b + k)] is the index of point (a, b) in `ab`, or -1."""
    k = int(np.abs(ab).max())
    table = np.full((2 * k + 1) ** 2, -1, dtype=np.int32)
    table[(ab[:, 0] + k) * (2 * k + 1) + (ab[:, 1] + k)] = np.arange(len(ab), dtype=np.int32)
    return table, k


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
        self.lattice = disc_lattice_indices(spec.radius, spacing)  # (K, 2) integers
        self.offsets = (self.lattice * spacing) @ np.stack([u, v])  # (K, 3)
        self.center = np.asarray(spec.center, dtype=np.float64)
        self.u, self.v, self.normal = u, v, n
        self.spacing = spacing
        self.speed = spec.speed
        self.start = spec.start
        self.period = spacing / spec.speed  # seconds between layers
        stop = end_time if spec.stop is None else spec.stop
        self.layers_total = max(0, math.ceil((stop - spec.start) / self.period - 1e-9))
        self.budget = min(spec.particles or 10**9, self.layers_total * len(self.offsets))
        self.layers = 0  # layers let in so far
        self.emitted = 0  # particles let in so far

    def due(self, time: float) -> tuple[int, int]:
        """(first, count): the layers due by `time` are first, first + 1, ...; `count` candidate points
        of them (layer by layer, at most the budget left), 0 when none is due."""
        due = min(self.layers_total, math.floor((time - self.start) / self.period + 1e-9) + 1) if time >= self.start else 0
        if due <= self.layers or self.emitted >= self.budget:
            return self.layers, 0
        first, self.layers = self.layers, due
        return first, min((due - first) * len(self.offsets), self.budget - self.emitted)


@wp.struct
class NozzleDevice:
    """A nozzle's geometry on the device, for making and testing its layer points."""

    offsets: wp.array(dtype=wp.vec3)  # the lattice points in the disc, relative to its centre
    lookup: wp.array(dtype=wp.int32)  # (a, b) -> point index or -1 (see lattice_lookup)
    half: int  # k of the lookup
    center: wp.vec3
    u: wp.vec3
    v: wp.vec3
    normal: wp.vec3
    spacing: float
    speed: float
    start: float
    period: float


@wp.func
def layer_center(N: NozzleDevice, time: float, layer: int) -> wp.vec3:
    """Where layer `layer` is at `time`: it left the disc at start + layer period and moves at speed."""
    return N.center + (time - (N.start + N.period * float(layer))) * N.speed * N.normal


@wp.kernel
def layer_points(N: NozzleDevice, time: float, first: int, points: wp.array(dtype=wp.vec3),
                 free: wp.array(dtype=wp.int32)):
    """Candidate c: point c % K of layer first + c / K; free until a particle is found near it."""
    c = wp.tid()
    k = N.offsets.shape[0]
    points[c] = layer_center(N, time, first + c / k) + N.offsets[c % k]
    free[c] = 1


@wp.kernel
def mark_taken(x: wp.array(dtype=wp.vec3), N: NozzleDevice, time: float, first: int, candidates: int,
               min_dist: float, points: wp.array(dtype=wp.vec3), free: wp.array(dtype=wp.int32)):
    """free[c] = 0 for every candidate within min_dist (< spacing) of particle i. In the disc's
    lattice coordinates (a, b) only the four points around (a, b) can be that close."""
    i = wp.tid()
    k = N.offsets.shape[0]
    side = 2 * N.half + 1
    for layer in range((candidates + k - 1) / k):
        d = x[i] - layer_center(N, time, first + layer)
        if wp.abs(wp.dot(d, N.normal)) >= min_dist:
            continue
        a0 = int(wp.floor(wp.dot(d, N.u) / N.spacing))
        b0 = int(wp.floor(wp.dot(d, N.v) / N.spacing))
        for a in range(a0, a0 + 2):
            for b in range(b0, b0 + 2):
                if wp.abs(a) > N.half or wp.abs(b) > N.half:
                    continue
                p = N.lookup[(a + N.half) * side + (b + N.half)]
                c = layer * k + p
                if p >= 0 and c < candidates:
                    if wp.length_sq(x[i] - points[c]) < min_dist * min_dist:
                        free[c] = 0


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
        self.domain: tuple[np.ndarray, np.ndarray] | None = None  # (min, max): see `keep_within`
        self.left_domain = 0  # particles removed for leaving it
        self.warned_domain = False
        layer_most = max((len(n.offsets) * (1 + math.ceil(scene.model.simulation.time_step / n.period))
                          for n in self.nozzles), default=1)
        self.layer_most = layer_most

    def reserve(self, capacity: int) -> None:
        """Allocate the work arrays for at most `capacity` particles and upload the nozzles (once,
        before the first step)."""
        self.on_device = [self._upload(n) for n in self.nozzles]
        self.points = wp.zeros(self.layer_most, dtype=wp.vec3, device=self.device)
        self.free = wp.zeros(self.layer_most, dtype=wp.int32, device=self.device)
        self.slots = wp.zeros(max(self.layer_most, capacity), dtype=wp.int32, device=self.device)
        self.keep = wp.zeros(capacity, dtype=wp.int32, device=self.device)
        self.total = wp.zeros(1, dtype=wp.int32, device=self.device)

    def _upload(self, nozzle: Nozzle) -> NozzleDevice:
        lookup, half = lattice_lookup(nozzle.lattice)
        N = NozzleDevice()
        N.offsets = wp.array(nozzle.offsets.astype(np.float32), dtype=wp.vec3, device=self.device)
        N.lookup = wp.array(lookup, dtype=wp.int32, device=self.device)
        N.half = half
        N.center, N.u, N.v, N.normal = (wp.vec3(*w) for w in (nozzle.center, nozzle.u, nozzle.v, nozzle.normal))
        N.spacing, N.speed, N.start, N.period = nozzle.spacing, nozzle.speed, nozzle.start, nozzle.period
        return N

    @property
    def budget(self) -> int:
        """The most particles the emitters add over the run."""
        return sum(n.budget for n in self.nozzles)

    def emit(self, time: float, count: int, x: wp.array, v: wp.array, correction: wp.array) -> int:
        """Let in every layer due by `time`; returns the new count."""
        for nozzle, N, velocity in zip(self.nozzles, self.on_device, self.velocities):
            first, k = nozzle.due(time)
            if k == 0:
                continue
            if k > self.points.shape[0]:  # a step longer than planned for (a resumed run with a new time step)
                self.points = wp.zeros(k, dtype=wp.vec3, device=self.device)
                self.free = wp.zeros(k, dtype=wp.int32, device=self.device)
                self.slots = wp.zeros(max(k, self.keep.shape[0]), dtype=wp.int32, device=self.device)
            points = self.points[:k]
            wp.launch(layer_points, k, [N, time, first, points, self.free], device=self.device)
            if count:
                wp.launch(mark_taken, count, [x, N, time, first, k, self.min_dist, points, self.free], device=self.device)
            added = self._scan(self.free, k)
            wp.launch(append_free, k, [points, self.free, self.slots, velocity, count, x, v, correction],
                      device=self.device)
            nozzle.emitted += added
            count += added
        return count

    def keep_within(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """The simulation domain: `drain` removes the particles outside [lower, upper] and counts them."""
        self.domain = (np.asarray(lower, np.float64), np.asarray(upper, np.float64))

    @property
    def changes_count(self) -> bool:
        """Whether the live count can change during a run."""
        return bool(self.nozzles or self.sinks or self.domain is not None)

    def drain(self, count: int, arrays: list[wp.array], scratch: wp.array, time: float = 0.0) -> int:
        """Remove what leaves the domain and what the sinks catch from [0, count) of every array
        (the first is the positions), packing the survivors in their old order through `scratch`;
        returns the new count. The first particles to leave the domain get one warning."""
        if count == 0 or not (self.sinks or self.domain is not None):
            return count
        keep = self.keep[:count]
        keep.fill_(1)
        if self.domain is not None:
            lower, upper = self.domain
            wp.launch(sink_keep, count, [arrays[0], 0, wp.vec3(*((lower + upper) / 2.0)), wp.vec3(*((upper - lower) / 2.0)),
                                         0, keep], device=self.device)
            left = count - self._scan(keep, count)
            if left:
                self.left_domain += left
                if not self.warned_domain:
                    self.warned_domain = True
                    warnings.warn(f"{left} particle(s) left the simulation domain (min {lower.round(4).tolist()}, max "
                                  f"{upper.round(4).tolist()}) by t = {time:.4f} s and were removed; later ones are "
                                  "counted in summary.json (left_domain); [domain] sets the box", RuntimeWarning,
                                  stacklevel=2)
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

    def state_dict(self, n: int) -> dict[str, np.ndarray]:
        """Each nozzle's counters and the particles that left the domain (meniscus.state.StatePart)."""
        return {"emitters": self.state(), "left_domain": np.int64(self.left_domain)}

    def load_state_dict(self, state: dict[str, np.ndarray], n: int) -> None:
        self.restore(state["emitters"])
        self.left_domain = int(state.get("left_domain", 0))
