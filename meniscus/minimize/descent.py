"""The minimiser: a quasi-Newton descent with line search in a trust region, on the device.

It is handed the objective (any object with the methods of `DescentObjective`) and minimises it
over the positions of the particles [0, objective.count), each kept within its trust radius of a
centre and out of the solids. Each iteration:
  1. g = dE/dx and a diagonal preconditioner D (the objective's `gradient`);
  2. the limited-memory BFGS direction p = -H g (meniscus.minimize.lbfgs: its inverse-Hessian
     estimate from the last accepted moves, started from D^-1) and a trial x_t = x + alpha p,
     alpha = 1 first, projected into each particle's trust region around the centre;
  3. x_t is kept out of the solids by continuous collision (a projected step: meniscus.collision);
  4. E(x_t) and the Armijo test E(x_t) <= E(x) - c g.(x - x_t): accept, or reject and try the
     same direction again with alpha cut by the parabola through the two energies. So the
     objective never increases within a descent.
It stops when the RMS preconditioned step is below `tolerance` (CONVERGED), when the possible
decrease is below float resolution (STALLED), or at `max_iterations` (CAPPED).
All decisions are taken on the device (meniscus.minimize.line_search). The loop and its early
exit are Warp's capture_while and capture_if on device flags: in a captured step
(meniscus.backend.graphs) they are the graph's conditional nodes, so the host only launches the
graph; outside one the host reads the flags.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import warp as wp

from meniscus.backend.parallel import ROW_WIDTH, Launcher
from meniscus.minimize import lbfgs, line_search
from meniscus.params import SolidParams


class DescentObjective(Protocol):
    """What the minimiser needs of an objective. Energies go to per-chunk rows of float64
    ((launch.rows, ROW_WIDTH), slot 0; meniscus.backend.parallel); every launch covers [0, count)."""

    count: int
    anchor_every: int  # iterations between calls of `anchor` (> 1), else never
    modelled: bool  # trials evaluate a model (integrates=False) rather than the exact objective

    def start(self, x: wp.array, energy: wp.array, done: wp.array) -> None:
        """E at the descent's start into `energy`, and whatever `gradient` needs there."""

    def evaluate_trial(self, x_trial: wp.array, energy: wp.array, done: wp.array, integrates: bool) -> None:
        """E at a trial, kept aside until `commit`; nothing if done[0] != 0."""

    def gradient(self, x: wp.array, grad: wp.array, diag: wp.array, sums: wp.array) -> None:
        """g and D at x; adds sum |g/D|^2 and sum g to `sums` (meniscus.minimize.sums)."""

    def commit(self, accept: wp.array, x_trial: wp.array, x: wp.array) -> None:
        """When accept[0] != 0: the trial and what was evaluated there become the current point."""

    def anchor(self, x: wp.array, energy: wp.array, done: wp.array) -> None:
        """Re-evaluate E at x exactly, the model re-centred there."""

    def finish(self) -> None:
        """The descent is over."""

    def trust_widened(self, trust_radius: wp.array) -> None:
        """Trust radii grew within the descent."""


class Minimizer:
    """The descent's device arrays, allocated once for `capacity` particles, and its loop."""

    def __init__(self, launch: Launcher, capacity: int, tolerance: float, max_iterations: int, trust: float,
                 gap: float, solids: SolidParams, recursion: wp.Kernel | None = None) -> None:
        """`tolerance`: the RMS preconditioned step (m) below which it has converged; `trust`: the
        largest trust radius; `gap`: how far short of a triangle a move stops; `solids`: the
        triangles moves must not cross (none: triangles = 0); `recursion`: a kernel that runs the
        whole L-BFGS recursion in one launch (the CPU's: meniscus.backend), else it is launched
        per particle and per stored pair."""
        dev, n = launch.device, capacity
        self.launch, self.tolerance, self.max_iterations = launch, tolerance, max_iterations
        self.trust, self.gap, self.solids = trust, gap, solids
        self.recursion = recursion
        vec = lambda: wp.zeros(n, dtype=wp.vec3, device=dev)  # noqa: E731
        i32 = lambda: wp.zeros(1, dtype=wp.int32, device=dev)  # noqa: E731
        per_chunk = (launch.rows, ROW_WIDTH)  # sums kept per chunk (meniscus.backend.parallel)
        self.x_trial, self.grad, self.grad_prev = vec(), vec(), vec()
        self.h_grad = vec()  # H g, the quasi-Newton step's negative (meniscus.minimize.lbfgs)
        self.diag = wp.zeros(n, dtype=float, device=dev)
        self.pressed = wp.zeros(n, dtype=wp.int32, device=dev)  # 1: a trial held it at its own radius
        self.widen = i32()  # 1: the latest trial held some particle at its own radius
        memory = (lbfgs.SLOTS, n)
        self.memory_s = wp.zeros(memory, dtype=wp.vec3, device=dev)
        self.memory_y = wp.zeros(memory, dtype=wp.vec3, device=dev)
        self.memory_rho = wp.zeros(lbfgs.SLOTS, dtype=wp.float64, device=dev)
        self.memory_gamma = wp.ones(1, dtype=wp.float64, device=dev)
        self.memory_theta = wp.ones(1, dtype=float, device=dev)  # the damping of the newest pair (lbfgs.keep_pair)
        self.memory_state = wp.zeros(3, dtype=wp.int32, device=dev)  # pairs stored, next slot, a move waiting
        self.memory_dots = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.energy = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.energy_trial = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.sums = wp.zeros(per_chunk, dtype=wp.float64, device=dev)
        self.residual = wp.zeros(3, dtype=wp.float64, device=dev)  # the net force left at the final x
        self.energy_start = wp.zeros(1, dtype=wp.float64, device=dev)  # E where the descent started
        self.alpha = wp.ones(1, dtype=float, device=dev)
        self.accept, self.done, self.status, self.iterations = i32(), i32(), i32(), i32()
        self.loop, self.running, self.anchor_now = i32(), i32(), i32()  # the loop (line_search.next_iteration)
        self.gradient_current = i32()
        self.keep_gradient = i32()  # 1 after a rejected trial: x did not move (line_search.line_search_decide)
        self._objective: DescentObjective | None = None  # while descending: what the loop's bodies act on
        self._x = self._centre = self._trust_radius = self._clear = None

    def descend(self, objective: DescentObjective, x: wp.array, centre: wp.array, trust_radius: wp.array,
                clear: wp.array) -> None:
        """Minimise the objective from x (in place), each particle within trust_radius of its
        centre; clear = 1 marks particles whose whole trust region is free of solids (their
        trials skip the collision test). Leaves the status and iterations on the device, the
        net force at the final x in `residual`, and the energies it started from and ended at
        (`energies`)."""
        self._objective, self._x, self._centre, self._trust_radius, self._clear = objective, x, centre, trust_radius, clear
        self.done.zero_()
        self.status.zero_()
        self.iterations.zero_()
        self.residual.zero_()
        self.energy.zero_()
        self.keep_gradient.zero_()
        self.alpha.fill_(1.0)
        self._drop_waiting_move()  # the previous descent's last move and this one's gradients belong to two objectives
        objective.start(x, self.energy, self.done)
        self.launch.single(line_search.keep_start_energy, [self.energy, self.energy_start])
        self.loop.zero_()
        self.running.fill_(1)
        self.anchor_now.zero_()
        wp.capture_while(self.running, self._iteration)
        self._final_residual()
        objective.finish()

    def energies(self) -> tuple[float, float]:
        """(E at the start, E at the end) of the latest descent, as it evaluated them (read from the
        device: outside a step)."""
        return float(self.energy_start.numpy()[0]), float(self.energy.numpy()[:, 0].sum())

    def forget_curvature(self) -> None:
        """Empty the quasi-Newton memory (kept over consecutive descents: meniscus.minimize.lbfgs)."""
        self.memory_state.zero_()

    # --- one iteration ------------------------------------------------------------------
    def _iteration(self) -> None:
        """The gradient, the stopping test, and unless it stops, a trial and its decision.
        Outside a graph the host reads the conditions (on the CPU a read costs nothing); inside
        one they are the graph's conditional nodes, so a captured step never waits on the host."""
        objective = self._objective
        if objective.anchor_every > 1:
            wp.capture_if(self.anchor_now, on_true=self._anchor)
        self.launch.single(line_search.start_iteration, [self.sums, self.keep_gradient])
        self.energy_trial.zero_()
        self._gradient(self.keep_gradient)
        self.launch.single(line_search.check_converged, [self.sums, objective.count, self.tolerance, self.done,
                                                         self.status, self.iterations, self.residual])
        wp.capture_if(self.done, on_false=self._trial)
        self.launch.single(line_search.next_iteration, [self.done, self.loop, self.max_iterations,
                                                        objective.anchor_every, self.running, self.anchor_now])

    def _trial(self) -> None:
        """A trial along the quasi-Newton direction (kept after a rejected trial), its energy, and
        the line search's decision."""
        objective, n = self._objective, self._objective.count
        wp.capture_if(self.keep_gradient, on_false=self._direction)
        self.widen.zero_()
        self._trial_positions()
        wp.capture_if(self.widen, on_true=self._widen_trust)
        objective.evaluate_trial(self.x_trial, self.energy_trial, self.done, integrates=not objective.modelled)
        self.launch.single(line_search.line_search_decide,
                           [self.energy, self.energy_trial, self.sums, self.max_iterations, self.alpha, self.accept,
                            self.done, self.status, self.iterations, self.keep_gradient])
        self.launch(lbfgs.remember_move, n, [self.accept, self._x, self.x_trial, self.memory_s, self.memory_state],
                    light=True)
        objective.commit(self.accept, self.x_trial, self._x)

    def _trial_positions(self) -> None:
        self.launch(line_search.trial_positions, self._objective.count,
                    [self._x, self._centre, self.grad, self.h_grad, self.alpha, self._trust_radius, self.solids,
                     self.gap, self.done, self._clear, self.x_trial, self.sums, self.trust, self.pressed, self.widen],
                    light=True)

    def _widen_trust(self) -> None:
        """A trial held some particles at their own trust radius: they get the whole trust region
        (the objective follows, NeighborLists.recheck), and the trial is made again, so the trials
        are those of one trust radius for all (a few steps in a hundred on the teardrops scene)."""
        self.launch(line_search.widen_trust, self._objective.count, [self.pressed, self.trust, self._trust_radius],
                    light=True)
        self._objective.trust_widened(self._trust_radius)
        self.launch.single(line_search.forget_decrease, [self.sums])
        self._trial_positions()

    def _anchor(self) -> None:
        """The objective re-evaluated exactly at the current iterate; the gradient changes with
        it, so the move before makes no quasi-Newton pair. Nothing happens once the descent is done."""
        self._objective.anchor(self._x, self.energy, self.done)
        self._drop_waiting_move()
        self.keep_gradient.zero_()  # the fields at x changed: a new gradient, and a new direction
        self.alpha.fill_(1.0)  # whose trials start at its own length

    # --- gradient and direction -----------------------------------------------------------
    def _gradient(self, skip: wp.array) -> None:
        """grad, diag and the sums at the current x, unless skip[0] != 0 (the gradient is current:
        the launches are left out, on the device's decision in a graph)."""
        wp.capture_if(skip, on_false=self._gradient_passes)

    def _gradient_passes(self) -> None:
        self._objective.gradient(self._x, self.grad, self.diag, self.sums)
        self._take_pair()

    def _take_pair(self) -> None:
        """After a gradient: the quasi-Newton pair of the move that led here (if one waits), and
        h_grad = g to start the next direction."""
        n = self._objective.count
        self.launch(lbfgs.take_pair, n, [self.grad, self.grad_prev, self.diag, self.memory_s, self.memory_y,
                                         self.memory_state, self.memory_dots, self.h_grad], light=True)
        self.launch.single(lbfgs.keep_pair, [self.memory_state, self.memory_dots, self.memory_rho, self.memory_gamma,
                                             self.memory_theta])
        self.launch(lbfgs.damp_pair, n, [self.memory_theta, self.diag, self.memory_s, self.memory_y, self.memory_state],
                    light=True)

    def _direction(self) -> None:
        """h_grad = H g by the two-loop recursion (h_grad holds g from the gradient passes): on the
        CPU in one launch (`recursion`), elsewhere one per-particle launch per step of each loop."""
        n = self._objective.count
        mem = [self.memory_s, self.memory_y, self.memory_state]
        if self.recursion is not None:
            self.launch.single(self.recursion, [n, self.diag, *mem, self.memory_rho, self.memory_gamma,
                                                   self.memory_dots, self.h_grad])
            return
        for k in range(lbfgs.MEMORY + 1):
            self.launch(lbfgs.first_loop, n, [k, self.diag, *mem, self.memory_rho, self.memory_gamma,
                                              self.memory_dots, self.h_grad], light=True)
        for j in range(lbfgs.MEMORY):
            self.launch(lbfgs.second_loop, n, [j, *mem, self.memory_rho, self.memory_dots, self.h_grad], light=True)

    def _drop_waiting_move(self) -> None:
        """The accepted move that waits for its gradient difference makes no pair."""
        self.memory_state[lbfgs.PENDING:lbfgs.PENDING + 1].zero_()

    def _final_residual(self) -> None:
        """The unbalanced net force at the final x (for remove_momentum_residual): a stalled or capped
        descent last evaluated its gradient before its last accepted move, so it is evaluated again."""
        self.launch.single(line_search.gradient_is_current, [self.status, self.gradient_current])
        self.sums.zero_()
        self._gradient(self.gradient_current)
        self.launch.single(line_search.take_residual, [self.gradient_current, self.sums, self.residual])

    # --- state for checkpoints -------------------------------------------------------------
    def state_dict(self, n: int) -> dict[str, np.ndarray]:
        """The quasi-Newton memory, when it holds anything: never at the end of a frame (the
        simulation empties it), so a checkpoint carries none of it, and a state taken between
        steps all of it."""
        if not self.memory_state.numpy()[lbfgs.COUNT]:
            return {}
        return {"curvature_s": self.memory_s.numpy()[:, :n].copy(), "curvature_y": self.memory_y.numpy()[:, :n].copy(),
                "curvature_rho": self.memory_rho.numpy().copy(), "curvature_gamma": self.memory_gamma.numpy().copy(),
                "curvature_state": self.memory_state.numpy().copy()}

    def load_state_dict(self, state: dict[str, np.ndarray], n: int) -> None:
        if "curvature_state" not in state:
            return
        capacity = self.memory_s.shape[1]
        self.memory_s.assign(np.pad(state["curvature_s"], ((0, 0), (0, capacity - n), (0, 0))))
        self.memory_y.assign(np.pad(state["curvature_y"], ((0, 0), (0, capacity - n), (0, 0))))
        self.memory_rho.assign(state["curvature_rho"])
        self.memory_gamma.assign(state["curvature_gamma"])
        self.memory_state.assign(state["curvature_state"])
