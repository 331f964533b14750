"""The Python API: a Simulation owns the device state of one scene and advances it.

    scene = Scene.load("scenes/droplet.toml")
    sim = Simulation(scene)
    sim.advance(10)            # frames
    x = sim.positions()        # numpy (N, 3)

Every device array is allocated once here; a step only launches kernels.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.lib.recfunctions import structured_to_unstructured, unstructured_to_structured
import warp as wp

from meniscus import emitters, health, motion, neighbors, pair_passes, solver, wetness
from meniscus import quasi_newton as QN
from meniscus import solver as K
from meniscus.boundary import BoundaryTerms
from meniscus.emitters import ParticleSources
from meniscus.graphs import StepGraphs
from meniscus.health import HealthMonitor
from meniscus.kernels import lattice_correction
from meniscus.motion import SolidMotion, follow_solids
from meniscus.neighbors import MAX_NEIGHBORS, NeighborLists
from meniscus.parallel import ROW_WIDTH, Launcher, default_threads
from meniscus.scene import Scene, SceneError, SceneWarning
from meniscus.seeding import seed_particles
from meniscus.solids import SolidSet
from meniscus.surface_kernel import psi_kernel
from meniscus.warp_start import init_warp
from meniscus.wetness import WetTraces

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

SKIN = 0.25  # neighbour skin as a fraction of h
TRUST = 0.5 * SKIN  # how far (in h) the descent may take a particle from x*: the lists stay exact for the step
TRUST_MIN = TRUST / 4.0  # the least trust radius (in h): most particles' (solver.predict)
LIST_SLACK = 0.0625  # how far (in h) x* may drift from where the lists were built before they are rebuilt
COLLISION_GAP = 1.0e-3  # how far short of a triangle a stopped particle stays, in units of d0
# "when_moved": a particle's boundary model is kept over steps while the step's start stays within this
# share of the trust radius of where it was recorded (VALIDATION.md, "Boundary models kept over steps")
MODEL_REACH = 0.5
FAR = 1.0e30  # a recording place that no particle is within MODEL_REACH of


def set_atomic_order(device: str, deterministic: bool) -> None:
    """On CUDA, floating-point atomic sums (the objective, the net residual) add up in any order, so
    two runs can part after a line-search decision flips; Warp's deterministic mode fixes the order.
    CPU kernels run serially and are always repeatable, so the CPU build is left as it is."""
    if not device.startswith("cuda"):
        return
    mode = wp.DeterministicMode.RUN_TO_RUN if deterministic else wp.DeterministicMode.NOT_GUARANTEED
    for module in (solver, QN, health, neighbors, emitters, wetness, motion):
        wp.set_module_options({"deterministic": mode}, module=module)


def resolve_device(requested: str) -> str:
    """'auto' means CUDA when available; an unavailable device is a SceneError."""
    init_warp()
    if requested == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if requested == "cpu":
        return "cpu"
    if not wp.is_cuda_available():
        raise SceneError(f"device {requested!r}: no CUDA device is available here (use 'cpu' or 'auto')")
    try:
        return str(wp.get_device(requested))
    except (RuntimeError, ValueError):
        raise SceneError(f"device {requested!r}: no such device") from None


class ParticleFields:
    """Per-particle quantities the descent evaluates at one set of positions."""

    NAMES = ("rho", "normal_integral", "fp", "fp_solid", "fpp", "adhesion_n", "cohesion_grad")

    def __init__(self, n: int, device: str) -> None:
        self.rho = wp.zeros(n, dtype=float, device=device)
        self.normal_integral = wp.zeros(n, dtype=wp.vec3, device=device)
        self.fp = wp.zeros(n, dtype=float, device=device)
        self.fp_solid = wp.zeros(n, dtype=float, device=device)
        self.fpp = wp.zeros(n, dtype=float, device=device)
        self.adhesion_n = wp.zeros(n, dtype=wp.vec3, device=device)
        self.cohesion_grad = wp.zeros(n, dtype=wp.vec3, device=device)

    def arrays(self) -> list[wp.array]:
        return [getattr(self, name) for name in self.NAMES]


STAT_KEYS = ("steps", "iterations", "stopped_converged", "stopped_stalled", "stopped_at_cap", "max_iterations_used")


class Simulation:
    def __init__(self, scene: Scene, device: str | None = None, threads: int | None = None) -> None:
        """`threads` (CPU only) overrides the scene's; results repeat exactly for the same count."""
        self.scene = scene
        sim = scene.model.simulation
        self.device = resolve_device(device or sim.device)
        set_atomic_order(self.device, sim.deterministic)
        self.launch = Launcher(self.device, threads or sim.threads or default_threads())
        self.graphs = StepGraphs(self.launch, sim.graph)
        for module in (solver, pair_passes, QN, health, neighbors):  # compiled here, never by two launching threads at once
            wp.load_module(module, device=self.device)
        # the CPU's pair passes vectorised (meniscus.pair_passes); CUDA runs Warp's loops
        cpu = self.device == "cpu"
        self.density_pairs = pair_passes.density_pairs_cpu if cpu else pair_passes.density_pairs
        self.gradient_pairs = pair_passes.gradient_pairs_cpu if cpu else pair_passes.gradient_pairs
        self.xsph_pairs = pair_passes.xsph_pairs_cpu if cpu else pair_passes.xsph_pairs
        self.psi = psi_kernel(scene.psi_support, self.device)  # shared by the fluid's pairs and the solids
        with warnings.catch_warnings(record=True) as caught:  # kept for summary.json, then passed on
            warnings.simplefilter("always")
            scene.warn_about_contact_angles()
            self.solids = SolidSet.from_scene(scene, self.device)
            self.motion = SolidMotion(scene, self.solids)
            self.motion.move_to(0.0, None)
            self.solid_params = self._solid_params()
            x, v = seed_particles(scene, self.solids, self.solid_params)
        self.warnings = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
        for w in caught:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        self.count = len(x)
        self.sources = ParticleSources(scene, self.device)
        self.capacity = max(1, self.count + self.sources.budget)  # every array holds this many; [0, count) live
        self.sources.reserve(self.capacity)
        self.steps_per_frame = scene.substeps
        self.dt = scene.frame_dt / self.steps_per_frame
        self.wet = WetTraces([(s, spec.drying_time, r if i in self.motion.moving_solids else None) for i, (s, spec, r) in
                              enumerate(zip(self.solids.solids, scene.model.solid, self.solids.vertex_ranges))
                              if spec.wetness],
                             self.solids.points, scene.spacing, self.dt, self.device)
        self.frame = 0
        self.time = 0.0
        self.gravity = wp.vec3(*sim.gravity)
        self.params = self._fluid_params()
        self.gap = COLLISION_GAP * scene.spacing
        self._allocate(x, v)

    # --- set-up -------------------------------------------------------------------------
    def _solid_params(self) -> K.SolidParams:
        s = K.SolidParams()
        s.mesh = self.solids.mesh.id
        s.points = self.solids.points
        s.indices = self.solids.indices
        s.two_sided = self.solids.two_sided
        s.skip_edges = self.solids.skip_edges
        s.adhesion = self.solids.adhesion
        s.friction = self.solids.friction
        s.displacement = self.solids.displacement
        s.triangles = self.solids.device_triangles
        s.psi = self.psi
        s.model_reach = MODEL_REACH * TRUST * self.scene.support
        return s

    def _fluid_params(self) -> K.FluidParams:
        sc = self.scene
        d0, h = sc.spacing, sc.support
        rho0 = sc.model.simulation.rest_density
        mass = rho0 * d0**3
        p = K.FluidParams()
        p.h = h
        p.psi = self.psi
        p.trust = TRUST * h
        self.trust_min = TRUST_MIN * h
        self.solid_reach = h + p.trust  # a particle with no solid this near x* has no boundary terms in the step
        p.mass = mass * lattice_correction(d0, h)
        p.rho0 = rho0
        p.volume = d0**3
        p.stiffness = sc.model.solver.bulk_stiffness
        p.expansion = sc.model.solver.expansion_stiffness
        p.inertia_weight = mass / self.dt**2
        cohesion = sc.cohesion * sc.surface_unit
        p.cohesion_weight = 0.5 * cohesion * d0**6
        p.surface = int(cohesion > 0.0 or self.solids.has_adhesion)
        self.particle_mass = mass
        return p

    def _allocate(self, x: np.ndarray, v: np.ndarray) -> None:
        dev, n = self.device, self.capacity
        vec = lambda: wp.zeros(n, dtype=wp.vec3, device=dev)  # noqa: E731
        scal = lambda: wp.zeros(n, dtype=float, device=dev)  # noqa: E731
        self.x, self.v = vec(), vec()
        self.x[: self.count].assign(x)
        self.v[: self.count].assign(v)
        self.x_start, self.x_pred, self.x_trial = vec(), vec(), vec()
        self.correction = vec()  # x - x* of the last step: where the next descent starts
        self.trust_radius = scal()  # how far this step's descent may take each particle from x* (solver.predict)
        self.pressed = wp.zeros(n, dtype=wp.int32, device=dev)  # 1: a trial held it at its own radius (solver.trial_positions)
        self.widen = wp.zeros(1, dtype=wp.int32, device=dev)  # 1: the latest trial held some particle at its own radius
        self.solid_far = wp.zeros(n, dtype=wp.int32, device=dev)  # 1: no solid within reach of the step (solver.predict)
        self.carry = vec()  # how far a moving solid pushed each particle at the start of this step
        self.warm_start = 1.0  # 0 starts each descent at x* (benchmarks compare the two)
        self.clear = wp.zeros(n, dtype=wp.int32, device=dev)  # 1: no solid near x*, trials skip collisions
        self.skip_clear_collisions = 1.0  # 0 tests every trial (tests and benchmarks compare the two)
        self.grad, self.diag, self.grad_prev = vec(), scal(), vec()
        self.h_grad = vec()  # H g, the quasi-Newton step's negative (meniscus.quasi_newton)
        memory = (QN.SLOTS, n)
        self.memory_s = wp.zeros(memory, dtype=wp.vec3, device=dev)
        self.memory_y = wp.zeros(memory, dtype=wp.vec3, device=dev)
        self.memory_rho = wp.zeros(QN.SLOTS, dtype=wp.float64, device=dev)
        self.memory_gamma = wp.ones(1, dtype=wp.float64, device=dev)
        self.memory_theta = wp.ones(1, dtype=float, device=dev)  # the damping of the newest pair (quasi_newton.keep_pair)
        self.memory_state = wp.zeros(3, dtype=wp.int32, device=dev)  # pairs stored, next slot, a move waiting
        self.memory_dots = wp.zeros((self.launch.rows, ROW_WIDTH), dtype=wp.float64, device=dev)
        self.recursion_in_turn = dev == "cpu"  # the recursion in one launch (tests compare it with the per-particle one)
        self.fields, self.trial = ParticleFields(n, dev), ParticleFields(n, dev)
        i32 = lambda: wp.zeros(1, dtype=wp.int32, device=dev)  # noqa: E731
        per_chunk = (self.launch.rows, ROW_WIDTH)  # sums kept per chunk (meniscus.parallel)
        self.energy = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.energy_trial = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.sums = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.residual = wp.zeros(3, dtype=wp.float64, device=dev)
        self.alpha = wp.ones(1, dtype=float, device=dev)
        self.accept, self.done, self.status, self.iterations = i32(), i32(), i32(), i32()
        self.loop, self.running, self.anchor_now = i32(), i32(), i32()  # the descent's loop (solver.next_iteration)
        self.gradient_current = i32()
        self.keep_gradient = i32()  # 1 after a rejected trial: x did not move (solver.line_search_decide)
        self.boundary_mode = i32()  # solver.py EXACT, RECORD, MODEL or REFRESH
        self.model_x = vec()  # where each particle's boundary model was recorded
        self.model = wp.zeros(n, dtype=BoundaryTerms, device=dev)
        self._forget_boundary_models(0, n)
        update = self.scene.model.solver.boundary_update
        # descent iterations between exact integrations of the triangles: 1 exact throughout, 0 once a step
        self.boundary_refresh = {"every_iteration": 1, "every_step": 0, "when_moved": 0}.get(update, update)
        # how a step's descent starts its boundary models: recorded afresh, or kept from an earlier step
        # where the particle has not moved far from where it was recorded (the solids stand still)
        keep = update == "when_moved" and not self.motion.moving
        self.boundary_start = K.REFRESH if keep else K.RECORD
        self.stats = wp.zeros(len(STAT_KEYS), dtype=wp.int32, device=dev)
        # pair distances stay within 2 (0.5 SKIN h + slack) of the lists': the trust region around x*,
        # and x* within the slack of where the lists were built
        h = self.scene.support
        reach = max(h, self.scene.psi_support)
        slack = LIST_SLACK * h if self.device == "cpu" else 0.0  # CUDA rebuilds every step (neighbors.py)
        radius = reach + SKIN * h + 2.0 * slack
        capacity = max(MAX_NEIGHBORS, int(np.ceil(MAX_NEIGHBORS * (radius / (h * (1.0 + SKIN))) ** 3)))
        # the density pairs (within h) first, then the rest of the cohesion pairs, then the skin
        half = self.device == "cpu"  # each pair once, both sides summed (neighbors.py)
        self.neighbors = NeighborLists(n, radius, reach, self.launch, capacity, inner_support=h, slack=slack, half=half)
        self.params.max_neighbors = self.neighbors.max_neighbors
        self.params.half_pairs = int(half)
        rows = (self.launch.rows, n)  # the pair passes' sums (rows: parallel.chunk_row), cleared by the kernel that reads them
        self.pair_sums = wp.zeros(rows, dtype=wp.vec4, device=dev)
        self.pair_grad_w = wp.zeros(rows, dtype=wp.vec4, device=dev)
        self.pair_energy = scal()  # each particle's share of the cohesion energy (pair_passes.density_pairs)
        self.energy_trace: list[float] | None = None  # when a list, each accepted energy is appended
        hs = self.scene.model.health
        self.health_monitor = HealthMonitor(self.launch, self.params.h, self.dt, self.params.rho0, hs.max_motion_per_step,
                                            hs.max_compression)

    # --- the step -----------------------------------------------------------------------
    def _density(self, x: wp.array, fields: ParticleFields, energy: wp.array, x_pred: wp.array,
                 integrates: bool = True) -> None:
        """The density pass; `integrates` unless the boundary terms all come from their models (a
        hundredth of the cost: such calls learn their own choice of threads, parallel.Launcher)."""
        nb = self.neighbors
        self.launch(self.density_pairs, self.count,
                    [nb.step_counts, nb.step_indices, x, self.params, self.done, self.pair_sums, self.pair_energy])
        self.launch(K.density_energy, self.count,
                    [x, x_pred, self.params, self.solid_params, self.done, self.pair_sums, self.pair_energy,
                     *fields.arrays(), energy,
                     self.boundary_mode, self.model_x, self.model, self.solid_far], role="" if integrates else "modelled")

    def _descend(self) -> None:
        self.done.zero_()
        self.status.zero_()
        self.iterations.zero_()
        self.residual.zero_()
        self.energy.zero_()
        self.keep_gradient.zero_()
        self.alpha.fill_(1.0)
        self._drop_waiting_move()  # the previous step's last move and this step's gradients belong to two objectives
        modelled = self.boundary_refresh != 1
        if modelled:
            self.boundary_mode.fill_(self.boundary_start)  # the model for the trials that follow
        self._density(self.x, self.fields, self.energy, self.x_pred)
        if modelled:
            self.boundary_mode.fill_(K.MODEL)
        if self.energy_trace is not None:
            self.energy_trace.append(float(self.energy.numpy().sum()))
        self.loop.zero_()
        self.running.fill_(1)
        self.anchor_now.zero_()
        wp.capture_while(self.running, self._descent_iteration)
        self._final_residual()
        if modelled:
            self.boundary_mode.fill_(K.EXACT)  # outside the descent

    def _descent_iteration(self) -> None:
        """One iteration: the gradient, the stopping test, and unless it stops, a trial and its
        decision. Outside a graph the host reads the conditions (on the CPU a read costs nothing);
        inside one they are the graph's conditional nodes, so a captured step never waits on the host."""
        if self.boundary_refresh > 1:
            wp.capture_if(self.anchor_now, on_true=self._anchor_boundary_model)
        self.launch.single(K.start_iteration, [self.sums, self.keep_gradient])
        self.energy_trial.zero_()
        self._gradient(self.keep_gradient)
        self.launch.single(K.check_converged, [self.sums, self.count, self.scene.model.solver.tolerance * self.scene.spacing,
                                               self.done, self.status, self.iterations, self.residual])
        wp.capture_if(self.done, on_false=self._trial)
        self.launch.single(K.next_iteration, [self.done, self.loop, self.scene.model.solver.max_iterations,
                                              self.boundary_refresh, self.running, self.anchor_now])

    def _trial(self) -> None:
        """A trial along the quasi-Newton direction (kept after a rejected trial), its energy, and the
        line search's decision."""
        n = self.count
        wp.capture_if(self.keep_gradient, on_false=self._direction)
        self.widen.zero_()
        self._trial_positions()
        wp.capture_if(self.widen, on_true=self._widen_trust)
        self._density(self.x_trial, self.trial, self.energy_trial, self.x_pred, integrates=self.boundary_refresh == 1)
        self.launch.single(K.line_search_decide,
                           [self.energy, self.energy_trial, self.sums, self.scene.model.solver.max_iterations,
                            self.alpha, self.accept, self.done, self.status, self.iterations, self.keep_gradient])
        self.launch(QN.remember_move, n, [self.accept, self.x, self.x_trial, self.memory_s, self.memory_state], light=True)
        self.launch(K.commit_trial, n, [self.accept, self.x_trial, *self.trial.arrays(), self.x, *self.fields.arrays()],
                    light=True)
        if self.energy_trace is not None and self.accept.numpy()[0]:
            self.energy_trace.append(float(self.energy.numpy().sum()))

    def _trial_positions(self) -> None:
        self.launch(K.trial_positions, self.count,
                    [self.x, self.x_pred, self.grad, self.h_grad, self.alpha, self.trust_radius,
                     self.solid_params, self.gap, self.done, self.clear, self.x_trial, self.sums, self.params.trust,
                     self.pressed, self.widen], light=True)

    def _widen_trust(self) -> None:
        """A trial held some particles at their own trust radius: they get the whole trust region,
        the step's lists are trimmed for it (rebuilt first if a widened particle has drifted past
        the slack since they were built: NeighborLists.recheck), and the trial is made again (so
        the trials are those of one trust radius for all; a few steps in a hundred on the
        teardrops scene)."""
        self.launch(K.widen_trust, self.count, [self.pressed, self.params.trust, self.trust_radius], light=True)
        self.neighbors.recheck(self.x_pred, self.count, self.trust_radius)
        self.neighbors.trim(self.x_pred, self.trust_radius, self.count)
        self.launch.single(K.forget_decrease, [self.sums])
        self._trial_positions()

    def _anchor_boundary_model(self) -> None:
        """Integrate the triangles exactly at the current iterate and model them around it from now on.
        The energy there becomes the exact one; the gradient changes with the model, so the move
        before it makes no quasi-Newton pair. Nothing happens once the descent is done."""
        self.boundary_mode.fill_(K.RECORD)
        self.energy.zero_()
        self._density(self.x, self.fields, self.energy, self.x_pred)
        self.boundary_mode.fill_(K.MODEL)
        self._drop_waiting_move()
        self.keep_gradient.zero_()  # the fields at x changed: a new gradient, and a new direction
        self.alpha.fill_(1.0)  # whose trials start at its own length

    def _direction(self) -> None:
        """h_grad = H g by the two-loop recursion (h_grad holds g from the gradient passes): on the
        CPU in one launch, elsewhere one per-particle launch per step of each loop."""
        n = self.count
        mem = [self.memory_s, self.memory_y, self.memory_state]
        if self.recursion_in_turn:
            self.launch.single(QN.two_loops_in_turn, [n, self.diag, *mem, self.memory_rho, self.memory_gamma,
                                                      self.memory_dots, self.h_grad])
            return
        for k in range(QN.MEMORY + 1):
            self.launch(QN.first_loop, n, [k, self.diag, *mem, self.memory_rho, self.memory_gamma, self.memory_dots,
                                           self.h_grad], light=True)
        for j in range(QN.MEMORY):
            self.launch(QN.second_loop, n, [j, *mem, self.memory_rho, self.memory_dots, self.h_grad], light=True)

    def _drop_waiting_move(self) -> None:
        """The accepted move that waits for its gradient difference makes no pair."""
        self.memory_state[QN.PENDING:QN.PENDING + 1].zero_()

    def forget_curvature(self) -> None:
        """Empty the quasi-Newton memory (kept over the steps of a frame: meniscus.quasi_newton)."""
        self.memory_state.zero_()

    def _gradient(self, skip: wp.array) -> None:
        """grad, diag and the sums at the current x, unless skip[0] != 0 (the gradient is current:
        the launches are left out, on the device's decision in a graph)."""
        wp.capture_if(skip, on_false=self._gradient_passes)

    def _gradient_passes(self) -> None:
        nb, f = self.neighbors, self.fields
        self.launch(self.gradient_pairs, self.count,
                    [nb.step_counts_inner, nb.step_indices, self.x, self.params, f.fp, f.fpp, self.pair_sums, self.pair_grad_w])
        self.launch(K.energy_gradient, self.count,
                    [self.x, self.x_pred, self.params, f.normal_integral, f.fp_solid, f.fpp, f.adhesion_n,
                     f.cohesion_grad, self.pair_sums, self.pair_grad_w, self.grad, self.diag, self.sums])
        self._take_pair()

    def _take_pair(self) -> None:
        """After a gradient: the quasi-Newton pair of the move that led here (if one waits), and
        h_grad = g to start the next direction."""
        self.launch(QN.take_pair, self.count, [self.grad, self.grad_prev, self.diag, self.memory_s, self.memory_y,
                                               self.memory_state, self.memory_dots, self.h_grad], light=True)
        self.launch.single(QN.keep_pair, [self.memory_state, self.memory_dots, self.memory_rho, self.memory_gamma,
                                          self.memory_theta])
        self.launch(QN.damp_pair, self.count, [self.memory_theta, self.diag, self.memory_s, self.memory_y, self.memory_state],
                    light=True)

    def _final_residual(self) -> None:
        """The unbalanced net force at the final x (for remove_momentum_residual): a stalled or capped
        descent last evaluated its gradient before its last accepted move, so it is evaluated again."""
        self.launch.single(K.gradient_is_current, [self.status, self.gradient_current])
        self.sums.zero_()
        self._gradient(self.gradient_current)
        self.launch.single(K.take_residual, [self.gradient_current, self.sums, self.residual])

    def _forget_boundary_models(self, start: int, stop: int) -> None:
        """Mark the boundary models of slots [start, stop) as recorded nowhere: REFRESH records them anew."""
        if stop > start:
            self.model_x[start:stop].fill_(wp.vec3(FAR, FAR, FAR))

    def _set_count(self, count: int) -> None:
        if count != self.count:
            # emitters append (the live particles keep their slots); sinks pack the survivors down
            self._forget_boundary_models(self.count if count > self.count else 0, count)
            self.forget_curvature()
            self.count = count
            self.launch.forget()  # launches are recorded for one particle count
            self.graphs.clear()
            self.neighbors.invalidate()

    def step(self) -> None:
        """One time step of length dt: the host's part (emitters, moving solids), then the device's,
        replayed from a captured graph where the scene allows (meniscus.graphs)."""
        if self.sources.nozzles:
            self._set_count(self.sources.emit(self.time, self.count, self.x, self.v, self.correction))
        n = self.count
        if self.motion.moving:
            self.motion.move_to(self.time + self.dt, self.time)
            if self.wet:
                self.wet.follow()
        if n == 0:
            self.time += self.dt
            return
        if self.motion.active:  # its reach changes from step to step: launched outside the graph
            d0 = self.scene.spacing
            self.launch(follow_solids, n, [self.x, self.v, self.solid_params, self.motion.largest_move + d0 + 2 * self.gap,
                                           d0, self.gap, 1.0 / self.dt, self.carry])  # mesh queries: shared if faster
        key = (n, self.neighbors.current, self.warm_start, self.skip_clear_collisions)
        self.graphs.run(key, self._device_step, undo=self.neighbors.invalidate, allowed=self.energy_trace is None)
        self.neighbors.current = True  # as the step's refresh leaves it, replayed or not
        self.time += self.dt

    def _predict(self) -> None:
        """x*, the descent's start and each particle's trust radius (solver.predict)."""
        self.launch(K.predict, self.count,
                    [self.x, self.v, self.x_start, self.x_pred, self.gravity, self.dt, self.solid_params, self.gap,
                     self.correction, self.warm_start, self.params.trust, self.trust_min, self.carry,
                     (self.params.trust + self.gap) * self.skip_clear_collisions, self.clear, self.trust_radius,
                     self.solid_reach, self.solid_far])

    def _device_step(self) -> None:
        """Everything of a step after the host's part: launches only, the same ones for the same key."""
        n = self.count
        self._predict()
        self.neighbors.refresh(self.x_pred, n, self.trust_radius)
        self.neighbors.trim(self.x_pred, self.trust_radius, n)
        self._descend()
        self.launch(K.store_correction, n, [self.x, self.x_pred, self.correction], light=True)
        self.launch(K.update_velocity, n, [self.x_start, self.x, 1.0 / self.dt, self.v], light=True)
        self.launch(K.remove_momentum_residual, n, [self.v, self.residual, self.dt / (n * self.particle_mass)],
                    light=True)
        visc = self.scene.model.solver.viscosity
        if visc > 0.0:
            nb = self.neighbors
            self.launch(self.xsph_pairs, n, [nb.step_counts_inner, nb.step_indices, self.x, self.v, self.fields.rho, self.params, self.pair_sums])
            self.launch(K.xsph_viscosity, n, [self.v, visc, self.pair_sums])
        self.launch.single(K.accumulate_stats, [self.iterations, self.status, self.stats])
        self.health_monitor.check(n, self.x, self.v, self.fields.rho, self.stats)
        if self.wet:
            self.wet.dry()
            self.wet.touch(self.x, n)

    def advance(self, frames: int = 1) -> None:
        """Advance by whole frames (1 / frame_rate each); raises SimulationUnstable (meniscus.health)."""
        for _ in range(frames):
            for k in range(self.steps_per_frame):
                self.step()
                if self.device == "cpu" or k == self.steps_per_frame - 1:
                    self.health_monitor.raise_if_unstable(self.frame + 1, self.x, self.v, self.fields.rho)
            self._set_count(self.sources.drain(self.count, [self.x, self.v, self.correction], self.x_trial))
            # the next frame starts with fresh lists, as one continued from a checkpoint (restore) or after its
            # output (densities) does: the lists' order decides the rounding, so all three step alike
            self.neighbors.invalidate()
            self.forget_curvature()  # likewise the quasi-Newton memory
            self.frame += 1

    def descent_report(self) -> dict:
        """How the descent stopped, over all steps so far (read once, not inside a step)."""
        st = dict(zip(STAT_KEYS, (int(v) for v in self.stats.numpy())))
        st["mean_iterations"] = st["iterations"] / max(st["steps"], 1)
        return st

    # --- state for checkpoints -------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Everything a later step depends on (the rest is rebuilt from the scene or within a step)."""
        n = self.count
        return {
            "x": self.x[:n].numpy().copy(), "v": self.v[:n].numpy().copy(),
            "correction": self.correction[:n].numpy().copy(),  # copies: on the CPU .numpy() is a view
            "time": np.float64(self.time), "frame": np.int64(self.frame),
            "stats": self.stats.numpy().copy(), "overflow": self.neighbors.overflow.numpy().sum(keepdims=True),
            "threads": np.int64(self.launch.threads), "emitters": self.sources.state(),
            "wetness": self.wet.wetness.numpy().copy() if self.wet else np.zeros(0, np.float32),
            **self._kept_boundary_models(n),
            **self._curvature_state(n),
        }

    def _kept_boundary_models(self, n: int) -> dict[str, np.ndarray]:
        """The boundary models, where solver.boundary_update = "when_moved" keeps them over steps
        (elsewhere each step records its own)."""
        if self.boundary_start != K.REFRESH:
            return {}
        return {"boundary_model_x": self.model_x[:n].numpy().copy(),
                "boundary_model": structured_to_unstructured(self.model[:n].numpy())}

    def _curvature_state(self, n: int) -> dict[str, np.ndarray]:
        """The quasi-Newton memory, when it holds anything: never at the end of a frame (advance
        empties it), so a checkpoint carries none of it, and a state taken between steps all of it."""
        if not self.memory_state.numpy()[QN.COUNT]:
            return {}
        return {"curvature_s": self.memory_s.numpy()[:, :n].copy(), "curvature_y": self.memory_y.numpy()[:, :n].copy(),
                "curvature_rho": self.memory_rho.numpy().copy(), "curvature_gamma": self.memory_gamma.numpy().copy(),
                "curvature_state": self.memory_state.numpy().copy()}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Continue from `state()` of a simulation of the same scene: the steps that follow are bit-identical."""
        n = len(state["x"])
        if n > self.capacity or (not self.sources.nozzles and not self.sources.sinks and n != self.count):
            raise ValueError(f"the checkpoint holds {n} particles, the scene makes {self.count}")
        self._set_count(n)
        self.neighbors.invalidate()  # as after the frame this state was saved at (advance)
        self.forget_curvature()
        for name in ("x", "v", "correction"):
            getattr(self, name)[:n].assign(state[name])
        self.sources.restore(state["emitters"])
        self.motion.move_to(float(state["time"]), None)
        if self.wet:
            self.wet.follow()
            self.wet.wetness.assign(state["wetness"])
        self.stats.assign(state["stats"])
        if "boundary_model" in state:
            self.model_x[:n].assign(state["boundary_model_x"])
            self.model[:n].assign(unstructured_to_structured(state["boundary_model"], self.model[:1].numpy().dtype))
        else:  # a run that did not keep them, or a checkpoint from before they were kept
            self._forget_boundary_models(0, n)
        if "curvature_state" in state:
            self.memory_s.assign(np.pad(state["curvature_s"], ((0, 0), (0, self.capacity - n), (0, 0))))
            self.memory_y.assign(np.pad(state["curvature_y"], ((0, 0), (0, self.capacity - n), (0, 0))))
            self.memory_rho.assign(state["curvature_rho"])
            self.memory_gamma.assign(state["curvature_gamma"])
            self.memory_state.assign(state["curvature_state"])
        self.neighbors.overflow.zero_()
        self.neighbors.overflow[:1].assign(state["overflow"])
        self.time = float(state["time"])
        self.frame = int(state["frame"])

    # --- views ---------------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        return self.x[: self.count].numpy().copy()  # on the CPU .numpy() is a view of the live array

    def velocities(self) -> np.ndarray:
        return self.v[: self.count].numpy().copy()

    def objective(self) -> float:
        """The objective E at the current positions, against the current x*; refreshes the fields.

        Outside a step only (it rebuilds the neighbour lists at the current positions)."""
        self.done.zero_()
        self.energy.zero_()
        if self.count == 0:
            return 0.0
        self.solid_far.zero_()  # x need not be near this step's x*: every boundary term integrated
        self.neighbors.build(self.x, self.count)
        self.neighbors.trim(self.x, self.trust_radius, self.count)  # any radii: the pairs within the supports at x
        self._density(self.x, self.fields, self.energy, self.x_pred)
        return float(self.energy.numpy().sum())

    def densities(self) -> np.ndarray:
        """Densities at the current positions (fluid sum plus the solid's rho0 Phi)."""
        self.objective()
        return self.fields.rho[: self.count].numpy().copy()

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
