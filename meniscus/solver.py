"""The Solver: one time step of length dt (METHOD.md section 1), as the method reads:

    predict   v += dt g, x* = x + dt v out of the solids, the descent's start and trust radii
              (meniscus.time_step.predict);
    descend   minimise the objective of paper Eq. 8 over the positions (meniscus.objective,
              meniscus.minimize), every trial kept out of the solids (meniscus.collision);
    update    v = (x - x_start) / dt, less the momentum a stopped descent leaves; XSPH viscosity;
              the health check; the solids' wetness.

Before the device's part, the host's: emitters add particles, moving solids take their pose for
the end of the step and carry the particles they push. The device's part is a fixed sequence of
launches for a given particle count and step length, so it is captured as a graph and replayed
(meniscus.backend.graphs). The step works on a State in place: a captured graph replays the
launches it recorded, on the same arrays.

The time step adapts to the liquid, frame by frame (`plan_frame`): a frame is split into
steps_per_frame 2^k equal steps (steps_per_frame from simulation.time_step, the longest step), k
the least for which the fastest particle, at its speed by the frame's end under gravity, moves at
most solver.cfl kernel supports h per step. Steps are halved rather than set freely so that a run
uses few distinct step lengths, each with its own captured graphs; the frames' steps add up to
the frame's length. The choice depends on the state at the frame's start alone, so a run continued
from a checkpoint repeats it. A run whose liquid would need a step below solver.min_time_step stops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from meniscus import time_step
from meniscus.backend.device import Backend
from meniscus.emitters import ParticleSources
from meniscus.health import HealthMonitor, too_fast
from meniscus.minimize.descent import Minimizer
from meniscus.model import Model
from meniscus.motion import follow_solids
from meniscus.neighbors import MAX_NEIGHBORS, NeighborLists
from meniscus.objective.evaluate import Objective
from meniscus.params import FluidParams, SolidParams
from meniscus.state import State
from meniscus.wetness import WetTraces


@dataclass
class StepLength:
    """A frame split into `substeps` steps of dt, and the fluid's parameters for that dt."""

    level: int  # substeps = steps_per_frame 2^level
    substeps: int
    dt: float
    params: FluidParams
    solids: SolidParams  # for the friction of follow_solids (the rest as the model's)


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
        self.health_monitor = HealthMonitor(self.launch, model.params.rho0, model.scene.model.health.max_compression)
        state.parts += [sources, wet, self.objective, self.minimizer, self.neighbors]
        self.objective.count = state.count
        self.fastest = wp.zeros(1, dtype=float, device=dev)  # the largest speed at a frame's start
        self.lengths: dict[int, StepLength] = {}
        self.use_level(0)
        self.shortest_dt = self.length.dt  # the shortest step taken so far

    # --- the step's length ----------------------------------------------------------------
    def use_level(self, level: int) -> None:
        """Steps of frame_dt / (steps_per_frame 2^level) from now on."""
        length = self.lengths.get(level)
        if length is None:
            m = self.model
            substeps = m.substeps_at(level)
            dt = m.frame_dt / substeps
            length = StepLength(level, substeps, dt, m.params if level == 0 else m.params_for(dt),
                                m.solid_params if level == 0 or not m.motion.friction else m.solid_params_for(2**level))
            self.lengths[level] = length
        self.length = length
        self.objective.params = length.params

    def plan_frame(self, state: State) -> None:
        """The step length for the frame about to be computed (see the module's docstring);
        raises SimulationUnstable if it would fall below solver.min_time_step."""
        m = self.model
        speed = 0.0
        if state.count:
            self.fastest.zero_()
            self.launch(time_step.fastest_speed, state.count, [state.v, self.fastest], light=True)
            speed = float(self.fastest.numpy()[0])
        reach = speed + m.gravity_magnitude * m.frame_dt  # the speed it may have by the frame's end
        level = 0
        while reach * m.frame_dt / m.substeps_at(level) > m.cfl * m.support:
            level += 1
            if m.frame_dt / m.substeps_at(level) < m.min_time_step:
                v = np.linalg.norm(state.v[: state.count].numpy(), axis=1)
                raise too_fast(state.frame + 1, int(state.stats.numpy()[time_step.STAT_STEPS]), state.time,
                               int(np.argmax(v)), speed, m.cfl * m.support / reach, m.min_time_step)
        self.use_level(level)
        self.shortest_dt = min(self.shortest_dt, self.length.dt)

    # --- the step ------------------------------------------------------------------------
    def step(self, state: State) -> None:
        """One time step of length dt: the host's part (emitters, moving solids), then the device's,
        replayed from a captured graph where the scene allows (meniscus.backend.graphs)."""
        m = self.model
        if self.sources.nozzles:
            self.set_count(state, self.sources.emit(state.time, state.count, state.x, state.v, state.correction))
        n, dt = state.count, self.length.dt
        if m.motion.moving:
            m.motion.move_to(state.time + dt, state.time)
            if self.wet:
                self.wet.follow()
        if n == 0:
            state.time += dt
            return
        if m.motion.active:  # its reach changes from step to step: launched outside the graph
            d0 = m.spacing
            self.launch(follow_solids, n, [state.x, state.v, self.length.solids, m.motion.largest_move + d0 + 2 * m.gap,
                                           d0, m.gap, 1.0 / dt, self.carry])  # mesh queries: shared if faster
        self._state = state
        self.graphs.run((n, self.neighbors.current, self.length.level), self._device_step,
                        undo=self.neighbors.invalidate)
        self.neighbors.current = True  # as the step's refresh leaves it, replayed or not
        state.time += dt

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
                    [s.x, s.v, self.x_start, o.x_pred, m.gravity, self.length.dt, m.solid_params, m.gap, s.correction, trust,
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
        m, o, dt = self.model, self.objective, self.length.dt
        n = s.count
        self.launch(time_step.store_correction, n, [s.x, o.x_pred, s.correction], light=True)
        self.launch(time_step.update_velocity, n, [self.x_start, s.x, 1.0 / dt, s.v], light=True)
        self.launch(time_step.remove_momentum_residual, n, [s.v, self.minimizer.residual, dt / (n * m.particle_mass)],
                    light=True)
        visc = m.scene.model.solver.viscosity
        if visc > 0.0:
            nb = self.neighbors
            self.launch(self.backend.xsph_pairs, n, [nb.step_counts_inner, nb.step_indices, s.x, s.v, o.fields.rho,
                                                     o.params, self.xsph_sums])
            self.launch(time_step.xsph_viscosity, n, [s.v, visc, self.xsph_sums])
        self.launch.single(time_step.accumulate_stats, [self.minimizer.iterations, self.minimizer.status, s.stats])
        self.health_monitor.check(n, s.x, s.v, o.fields.rho, s.stats)
        if self.wet:
            self.wet.dry(dt)
            self.wet.touch(s.x, n)

    # --- between steps -------------------------------------------------------------------
    def end_frame(self, state: State) -> None:
        """After a frame's steps: sinks remove what reached them, and the next frame starts with
        fresh lists and an empty quasi-Newton memory, as one continued from a checkpoint does (the
        lists' order decides the rounding, so both step alike)."""
        self.set_count(state, self.sources.drain(state.count, [state.x, state.v, state.correction],
                                                 self.minimizer.x_trial, state.time))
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
        self.health_monitor.raise_if_unstable(state.frame + 1, state.time, state.x, state.v, self.objective.fields.rho)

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
