"""The Python API: a Simulation loads a scene, advances it by frames and gives its results.

    scene = Scene.load("droplet")
    sim = Simulation(scene)
    sim.advance(10)            # frames
    x = sim.positions()        # numpy (N, 3)

It is a facade over the parts a newcomer finds in their own modules: the device and its machinery
(meniscus.backend.Backend), what the run does not change (meniscus.model.Model), what it does
(meniscus.state.State), and the time step (meniscus.solver.Solver: predict, descend on the
objective of paper Eq. 8, collide, update). Every device array is allocated once; a step only
launches kernels.
"""

from __future__ import annotations

import warnings

import numpy as np
import warp as wp

from meniscus.backend.device import Backend, resolve_device
from meniscus.emitters import ParticleSources
from meniscus.model import Model
from meniscus.scene import Scene, SceneWarning
from meniscus.seeding import seed_particles
from meniscus.solver import Solver
from meniscus.state import State
from meniscus.time_step import STAT_KEYS
from meniscus.wetness import WetTraces

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

__all__ = ["Simulation", "resolve_device"]


class Simulation:
    def __init__(self, scene: Scene, device: str | None = None, threads: int | None = None) -> None:
        """`threads` (CPU only) overrides the scene's; results repeat exactly for the same count."""
        self.scene = scene
        sim = scene.model.simulation
        self.backend = Backend(device or sim.device, threads or sim.threads, sim.graph, sim.deterministic)
        self.device, self.launch, self.graphs = self.backend.device, self.backend.launch, self.backend.graphs
        with warnings.catch_warnings(record=True) as caught:  # kept for summary.json, then passed on
            warnings.simplefilter("always")
            scene.warn_about_unused_keys()
            scene.warn_about_contact_angles()
            self.model = Model(scene, self.backend)
            x, v = seed_particles(scene, self.model.solids, self.model.solid_params)
        self.warnings = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
        for w in caught:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        m = self.model
        self.solids, self.motion, self.params = m.solids, m.motion, m.params
        self.sources = ParticleSources(scene, self.device)
        capacity = max(1, len(x) + self.sources.budget)  # every array holds this many; [0, count) live
        self.sources.reserve(capacity)
        self.sources.keep_within(*self._domain(x))
        self.wet = WetTraces([(s, spec.drying_time, r if i in m.motion.moving_solids else None) for i, (s, spec, r) in
                              enumerate(zip(m.solids.solids, scene.model.solid, m.solids.vertex_ranges))
                              if spec.wetness],
                             m.solids.points, scene.spacing, self.device)
        self.run_state = State(x, v, capacity, len(STAT_KEYS), self.device)
        self.solver = Solver(m, self.backend, self.run_state, self.sources, self.wet)
        self.neighbors = self.solver.neighbors

    def _domain(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The scene's [domain], or the box around every solid (as placed at the start), fluid block
        and emitter, padded on each side by its largest extent (and at least a kernel support)."""
        spec = self.scene.model.domain
        if spec is not None:
            return np.asarray(spec.min, np.float64), np.asarray(spec.max, np.float64)
        points = [x.astype(np.float64)] + [s.vertices for s in self.solids.solids]
        points += [self._stream(n) for n in self.sources.nozzles]
        points = np.concatenate([p.reshape(-1, 3) for p in points if len(p)])
        lower, upper = points.min(axis=0), points.max(axis=0)
        pad = max(float((upper - lower).max()), self.scene.support)
        return lower - pad, upper + pad

    def _stream(self, nozzle) -> np.ndarray:  # noqa: ANN001 - meniscus.emitters.Nozzle
        """Where a nozzle's liquid goes if nothing stops it: its disc, and the path of a particle
        leaving it at its speed under gravity until the run's end (so an emitter's own stream stays
        inside the default domain)."""
        duration = self.scene.model.simulation.frames * self.scene.frame_dt
        t = np.linspace(0.0, duration, 33)[:, None]
        path = nozzle.center + nozzle.normal * nozzle.speed * t + 0.5 * np.asarray(self.scene.model.simulation.gravity) * t**2
        return np.concatenate([nozzle.center + nozzle.offsets, path])

    # --- the run's clock and particles ---------------------------------------------------
    @property
    def count(self) -> int:
        """Live particles."""
        return self.run_state.count

    @property
    def capacity(self) -> int:
        return self.run_state.capacity

    @property
    def frame(self) -> int:
        return self.run_state.frame

    @property
    def time(self) -> float:
        return self.run_state.time

    @property
    def dt(self) -> float:
        """The current step's length (adaptive: meniscus.solver)."""
        return self.solver.length.dt

    @property
    def steps_per_frame(self) -> int:
        """Steps in the current frame (adaptive: meniscus.solver)."""
        return self.solver.length.substeps

    @property
    def x(self) -> wp.array:
        """The device positions (capacity entries, [0, count) live)."""
        return self.run_state.x

    @property
    def v(self) -> wp.array:
        return self.run_state.v

    # --- advancing -----------------------------------------------------------------------
    def step(self) -> None:
        """One time step of length dt (meniscus.solver.Solver.step)."""
        self.solver.step(self.run_state)

    def advance(self, frames: int = 1) -> None:
        """Advance by whole frames (1 / frame_rate each); raises SimulationUnstable (meniscus.health)."""
        state = self.run_state
        for _ in range(frames):
            self.solver.plan_frame(state)
            steps = self.solver.length.substeps
            for k in range(steps):
                self.solver.step(state)
                if self.device == "cpu" or k == steps - 1:
                    self.solver.check_health(state)
            self.solver.end_frame(state)
            state.frame += 1

    def descent_report(self) -> dict:
        """How the descent stopped, over all steps so far (read once, not inside a step)."""
        st = dict(zip(STAT_KEYS, (int(v) for v in self.run_state.stats.numpy())))
        st["mean_iterations"] = st["iterations"] / max(st["steps"], 1)
        return st

    # --- state for checkpoints -------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Everything a later step depends on (meniscus.state.State.to_dict), and the thread count
        that makes its sums repeat (meniscus.backend.parallel)."""
        return {**self.run_state.to_dict(), "threads": np.int64(self.launch.threads)}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Continue from `state()` of a simulation of the same scene: the steps that follow are bit-identical."""
        n = len(state["x"])
        if n > self.capacity or (not self.sources.changes_count and n != self.count):
            raise ValueError(f"the checkpoint holds {n} particles, the scene makes {self.count}")
        self.solver.restore(self.run_state, state)

    # --- views ---------------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        return self.x[: self.count].numpy().copy()  # on the CPU .numpy() is a view of the live array

    def velocities(self) -> np.ndarray:
        return self.v[: self.count].numpy().copy()

    def objective(self) -> float:
        """The objective E at the current positions, against the current x*; refreshes the fields.

        Outside a step only (it rebuilds the neighbour lists at the current positions)."""
        return self.solver.evaluate(self.run_state)

    def densities(self) -> np.ndarray:
        """Densities at the current positions (fluid sum plus the solid's rho0 Phi)."""
        self.objective()
        return self.solver.objective.fields.rho[: self.count].numpy().copy()

    def health(self) -> dict:
        """Max density error (compression) and minimum distance to any solid, at the current state."""
        rho = self.densities()
        rho0 = self.params.rho0
        out = {"max_density_error": float(np.max(rho / rho0 - 1.0, initial=0.0)),
               "mean_density": float(rho.mean()) if len(rho) else None}
        out["min_distance_to_solids"] = self.min_distance_to_solids()
        # pairs beyond MAX_NEIGHBORS dropped from a list since the start (0 unless badly compressed)
        out["neighbor_overflow"] = int(self.neighbors.overflow.numpy().sum())
        return out

    def min_distance_to_solids(self) -> float | None:
        if not self.solids.triangle_count or not self.count:
            return None
        dist = wp.zeros(self.count, dtype=float, device=self.device)
        wp.launch(_distance_to_mesh, self.count, [self.x, self.solids.mesh.id, 10.0 * self.params.h, dist],
                  device=self.device)
        return float(dist.numpy().min())


@wp.kernel
def _distance_to_mesh(x: wp.array(dtype=wp.vec3), mesh: wp.uint64, max_dist: float, out: wp.array(dtype=float)):
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, x[i], max_dist)
    d = max_dist
    if q.result:
        d = wp.length(x[i] - wp.mesh_eval_position(mesh, q.face, q.u, q.v))
    out[i] = d
