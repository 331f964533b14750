"""The Solver: one time step of length dt (METHOD.md section 1), as the method reads:

    predict   v += dt g, x* = x + dt v out of the solids, the descent's start and trust radii
              (meniscus.time_step.predict);
    descend   minimise the objective of paper Eq. 8 over the positions (meniscus.objective,
              meniscus.minimize), every trial kept out of the solids (meniscus.collision);
    update    v = (x - x_start) / dt, less the momentum a stopped descent leaves; XSPH viscosity;
              the health check; the solids' wetness.

Before the device's part, the host's: emitters add particles, moving solids take their pose for
the end of the step and carry the particles they push. The device's part is a fixed sequence of
launches for a given particle count, so it is captured as a graph and replayed
(meniscus.backend.graphs). The step works on a State in place: a captured graph replays the
launches it recorded, on the same arrays.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus import time_step
from meniscus.backend.device import Backend
from meniscus.emitters import ParticleSources
from meniscus.health import HealthMonitor
from meniscus.minimize.descent import Minimizer
from meniscus.model import Model
from meniscus.motion import follow_solids
from meniscus.neighbors import MAX_NEIGHBORS, NeighborLists
from meniscus.objective.evaluate import Objective
from meniscus.state import State
from meniscus.wetness import WetTraces


class Solver:
    """The step's device arrays, allocated once, and the step."""

    def __init__(self, model: Model, backend: Backend, state: State, sources: ParticleSources, wet: WetTraces) -> None:
        self.model, self.backend, self.launch, self.graphs = model, backend, backend.launch, backend.graphs
        self.sources, self.wet = sources, wet
        dev, n = backend.device, state.capacity
        vec = lambda: wp.zeros(n, dtype=wp.vec3, device=dev)  # noqa: E731
        self.x_start = vec()  # where each particle started the step
        self.carry = vec()  # how far a moving solid pushed each particle at the start of this step
        self.trust_radius = wp.zeros(n, dtype=float, device=dev)  # how far this step's descent may take each particle from x*
        self.clear = wp.zeros(n, dtype=wp.int32, device=dev)  # 1: no solid near x*, trials skip collisions
        radius, reach, slack = model.neighbor_reach(backend.lists_kept)
        capacity = model.list_capacity(radius, MAX_NEIGHBORS)
        # the density pairs (within h) first, then the rest of the cohesion pairs, then the skin
        self.neighbors = NeighborLists(n, radius, reach, self.launch, capacity, inner_support=model.support, slack=slack,
                                       half=backend.half_pairs)
        model.params.max_neighbors = self.neighbors.max_neighbors
        model.params.half_pairs = int(backend.half_pairs)
        self.objective = Objective(model, backend, self.neighbors, n)
        solver = model.scene.model.solver
        self.minimizer = Minimizer(self.launch, n, solver.tolerance * model.spacing, solver.max_iterations,
                                   model.params.trust, model.gap, model.solid_params, backend.recursion)
        self.xsph_sums = self.objective.pair_sums  # free after the descent: the XSPH pass reuses it
        hs = model.scene.model.health
        self.health_monitor = HealthMonitor(self.launch, model.params.h, model.dt, model.params.rho0,
                                            hs.max_motion_per_step, hs.max_compression)
        state.parts += [sources, wet, self.objective, self.minimizer, self.neighbors]
        self.objective.count = state.count

    # --- the step ------------------------------------------------------------------------
    def step(self, state: State) -> None:
        """One time step of length dt: the host's part (emitters, moving solids), then the device's,
        replayed from a captured graph where the scene allows (meniscus.backend.graphs)."""
        m = self.model
        if self.sources.nozzles:
            self.set_count(state, self.sources.emit(state.time, state.count, state.x, state.v, state.correction))
        n = state.count
        if m.motion.moving:
            m.motion.move_to(state.time + m.dt, state.time)
            if self.wet:
                self.wet.follow()
        if n == 0:
            state.time += m.dt
            return
        if m.motion.active:  # its reach changes from step to step: launched outside the graph
            d0 = m.spacing
            self.launch(follow_solids, n, [state.x, state.v, m.solid_params, m.motion.largest_move + d0 + 2 * m.gap,
                                           d0, m.gap, 1.0 / m.dt, self.carry])  # mesh queries: shared if faster
        self._state = state
        self.graphs.run((n, self.neighbors.current), self._device_step, undo=self.neighbors.invalidate)
        self.neighbors.current = True  # as the step's refresh leaves it, replayed or not
        state.time += m.dt

    def _device_step(self) -> None:
        """Everything of a step after the host's part: launches only, the same ones for the same key."""
        s = self._state
        self.predict(s)
        self.pair_lists(s)
        self.descend(s)
        self.update(s)

    def predict(self, s: State) -> None:
        """x*, the descent's start and each particle's trust radius (time_step.predict)."""
        m, o = self.model, self.objective
        trust = m.params.trust
        self.launch(time_step.predict, s.count,
                    [s.x, s.v, self.x_start, o.x_pred, m.gravity, m.dt, m.solid_params, m.gap, s.correction, trust,
                     m.trust_min, self.carry, trust + m.gap, self.clear, self.trust_radius, m.solid_reach,
                     o.solid_far])

    def pair_lists(self, s: State) -> None:
        """The neighbour lists for x* (kept from the last step where they still hold), trimmed to the
        pairs that can come within the supports while each particle stays in its trust radius."""
        self.neighbors.refresh(self.objective.x_pred, s.count, self.trust_radius)
        self.neighbors.trim(self.objective.x_pred, self.trust_radius, s.count)

    def descend(self, s: State) -> None:
        """x becomes the minimiser of the objective within the trust region, out of the solids."""
        self.minimizer.descend(self.objective, s.x, self.objective.x_pred, self.trust_radius, self.clear)

    def update(self, s: State) -> None:
        """Velocities from the step's motion, viscosity, statistics, health and wetness."""
        m, o = self.model, self.objective
        n = s.count
        self.launch(time_step.store_correction, n, [s.x, o.x_pred, s.correction], light=True)
        self.launch(time_step.update_velocity, n, [self.x_start, s.x, 1.0 / m.dt, s.v], light=True)
        self.launch(time_step.remove_momentum_residual, n, [s.v, self.minimizer.residual, m.dt / (n * m.particle_mass)],
                    light=True)
        visc = m.scene.model.solver.viscosity
        if visc > 0.0:
            nb = self.neighbors
            self.launch(self.backend.xsph_pairs, n, [nb.step_counts_inner, nb.step_indices, s.x, s.v, o.fields.rho,
                                                     m.params, self.xsph_sums])
            self.launch(time_step.xsph_viscosity, n, [s.v, visc, self.xsph_sums])
        self.launch.single(time_step.accumulate_stats, [self.minimizer.iterations, self.minimizer.status, s.stats])
        self.health_monitor.check(n, s.x, s.v, o.fields.rho, s.stats)
        if self.wet:
            self.wet.dry()
            self.wet.touch(s.x, n)

    # --- between steps -------------------------------------------------------------------
    def end_frame(self, state: State) -> None:
        """After a frame's steps: sinks remove what reached them, and the next frame starts with
        fresh lists and an empty quasi-Newton memory, as one continued from a checkpoint does (the
        lists' order decides the rounding, so both step alike)."""
        self.set_count(state, self.sources.drain(state.count, [state.x, state.v, state.correction],
                                                 self.minimizer.x_trial))
        self.neighbors.invalidate()
        self.minimizer.forget_curvature()

    def set_count(self, state: State, count: int) -> None:
        if count != state.count:
            # emitters append (the live particles keep their slots); sinks pack the survivors down
            self.objective.forget_boundary_models(state.count if count > state.count else 0, count)
            self.minimizer.forget_curvature()
            state.count = count
            self.objective.count = count
            self.launch.forget()  # launches are recorded for one particle count
            self.graphs.clear()
            self.neighbors.invalidate()

    def check_health(self, state: State) -> None:
        """Raises SimulationUnstable (meniscus.health) if a step so far has gone bad."""
        self.health_monitor.raise_if_unstable(state.frame + 1, state.x, state.v, self.objective.fields.rho)

    def restore(self, state: State, saved: dict[str, np.ndarray]) -> None:
        """`state` as `saved` (State.to_dict of a run of the same scene), the lists and the memory
        as after the frame it was saved at."""
        self.set_count(state, len(saved["x"]))
        self.neighbors.invalidate()
        self.minimizer.forget_curvature()
        self.model.motion.move_to(float(saved["time"]), None)
        state.from_dict(saved)

    # --- evaluations outside a step ---------------------------------------------------------
    def evaluate(self, state: State) -> float:
        """The objective at the current positions against the current x*; refreshes the fields.
        Rebuilds the neighbour lists at the current positions."""
        mz, o = self.minimizer, self.objective
        mz.done.zero_()
        mz.energy.zero_()
        if state.count == 0:
            return 0.0
        o.solid_far.zero_()  # x need not be near this step's x*: every boundary term integrated
        self.neighbors.build(state.x, state.count)
        self.neighbors.trim(state.x, self.trust_radius, state.count)  # any radii: the pairs within the supports at x
        o.evaluate(state.x, o.fields, mz.energy, mz.done)
        return float(mz.energy.numpy().sum())
