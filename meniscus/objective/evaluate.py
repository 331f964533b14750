"""The objective's launches for the descent: energy and fields, gradient and preconditioner,
the solids' model (meniscus.objective explains the terms)."""

from __future__ import annotations

import numpy as np
import warp as wp
from numpy.lib.recfunctions import structured_to_unstructured, unstructured_to_structured

from meniscus.backend.device import Backend
from meniscus.boundary import BoundaryTerms
from meniscus.model import Model
from meniscus.neighbors import NeighborLists
from meniscus.objective import total
from meniscus.objective.solid_terms import EXACT, MODEL, RECORD, REFRESH

FAR = 1.0e30  # a recording place that no particle is within the model's reach of


class ParticleFields:
    """Per-particle quantities the objective evaluates at one set of positions."""

    NAMES = ("rho", "normal_integral", "fp", "fp_solid", "fpp", "adhesion_n", "cohesion_grad", "pull")

    def __init__(self, n: int, device: str) -> None:
        self.rho = wp.zeros(n, dtype=float, device=device)
        self.normal_integral = wp.zeros(n, dtype=wp.vec3, device=device)
        self.fp = wp.zeros(n, dtype=float, device=device)
        self.fp_solid = wp.zeros(n, dtype=float, device=device)
        self.fpp = wp.zeros(n, dtype=float, device=device)
        self.adhesion_n = wp.zeros(n, dtype=wp.vec3, device=device)
        self.cohesion_grad = wp.zeros(n, dtype=wp.vec3, device=device)
        self.pull = wp.zeros(n, dtype=wp.vec3, device=device)  # dE/db, the moment's (meniscus.objective.uniform_deficit)

    def arrays(self) -> list[wp.array]:
        return [getattr(self, name) for name in self.NAMES]


class Objective:
    """E(x) for the live particles [0, count) against the step's x* (`x_pred`).

    The solids' terms: `solver.boundary_update` decides how often the descent integrates the
    triangles exactly. `anchor_every` is the number of iterations between exact integrations
    (1: every evaluation; 0: once a step, at its start; K > 1: also every K-th iteration, see
    `anchor`). With "when_moved" (and solids that stand still) a particle's model is kept over
    steps while it stays near where it was recorded (REFRESH)."""

    def __init__(self, model: Model, backend: Backend, neighbors: NeighborLists, capacity: int) -> None:
        dev, n = backend.device, capacity
        self.model, self.backend, self.launch, self.neighbors = model, backend, backend.launch, neighbors
        self.count = 0
        self.params = model.params  # the fluid's parameters for the current step's length (meniscus.solver)
        self.x_pred = wp.zeros(n, dtype=wp.vec3, device=dev)  # x*, the inertia term's centre
        self.solid_far = wp.zeros(n, dtype=wp.int32, device=dev)  # 1: no solid within reach of the step
        self.fields, self.trial = ParticleFields(n, dev), ParticleFields(n, dev)
        rows = (self.launch.rows, n)  # the pair passes' sums (rows: parallel.chunk_row), cleared by the kernel that reads them
        self.pair_sums = wp.zeros(rows, dtype=wp.vec4, device=dev)
        self.pair_grad_w = wp.zeros(rows, dtype=wp.vec4, device=dev)
        self.moment_sums = wp.zeros(rows, dtype=wp.vec4, device=dev)
        self.pair_energy = wp.zeros(n, dtype=float, device=dev)  # each particle's share of the cohesion energy
        self.boundary_mode = wp.zeros(1, dtype=wp.int32, device=dev)  # EXACT, RECORD, MODEL or REFRESH
        self.model_x = wp.zeros(n, dtype=wp.vec3, device=dev)  # where each particle's boundary model was recorded
        self.models = wp.zeros(n, dtype=BoundaryTerms, device=dev)
        self.forget_boundary_models(0, n)
        update = model.scene.boundary_update
        self.anchor_every = {"every_iteration": 1, "every_step": 0, "when_moved": 0}.get(update, update)
        keep = update == "when_moved" and not model.motion.moving
        self.boundary_start = REFRESH if keep else RECORD

    @property
    def modelled(self) -> bool:
        """Whether the trials use the solids' model rather than their exact integrals."""
        return self.anchor_every != 1

    # --- evaluation -------------------------------------------------------------------
    def evaluate(self, x: wp.array, fields: ParticleFields, energy: wp.array, done: wp.array,
                 integrates: bool = True) -> None:
        """E at x into `energy` (per-chunk rows) and the fields at x, unless done[0] != 0;
        `integrates` unless the solids' terms all come from their models (a hundredth of the
        cost: such calls learn their own choice of threads, parallel.Launcher)."""
        nb, m = self.neighbors, self.model
        self.launch(self.backend.density_pairs, self.count,
                    [nb.step_counts, nb.step_indices, x, self.params, done, self.pair_sums, self.moment_sums,
                     self.pair_energy])
        self.launch(total.density_energy, self.count,
                    [x, self.x_pred, self.params, m.solid_params, done, self.pair_sums, self.moment_sums, self.pair_energy,
                     *fields.arrays(), energy, self.boundary_mode, self.model_x, self.models, self.solid_far],
                    role="" if integrates else "modelled")

    def evaluate_trial(self, x_trial: wp.array, energy: wp.array, done: wp.array, integrates: bool) -> None:
        """`evaluate` at a trial, into the trial's fields (kept aside until `commit`)."""
        self.evaluate(x_trial, self.trial, energy, done, integrates)

    def gradient(self, x: wp.array, grad: wp.array, diag: wp.array, sums: wp.array) -> None:
        """g = dE/dx and the preconditioner D at x, from the fields `evaluate` left there, and the
        stopping rule's sums (meniscus.minimize.sums)."""
        nb, f, p = self.neighbors, self.fields, self.params
        self.launch(self.backend.gradient_pairs, self.count,
                    [nb.step_counts_inner, nb.step_indices, x, p, f.fp, f.fpp, f.pull, self.pair_sums, self.pair_grad_w])
        self.launch(total.energy_gradient, self.count,
                    [x, self.x_pred, p, f.normal_integral, f.fp_solid, f.fpp, f.adhesion_n, f.cohesion_grad,
                     self.pair_sums, self.pair_grad_w, grad, diag, sums])

    def commit(self, accept: wp.array, x_trial: wp.array, x: wp.array) -> None:
        """An accepted trial's position and fields become the current ones (nothing when rejected)."""
        self.launch(total.commit_trial, self.count, [accept, x_trial, *self.trial.arrays(), x, *self.fields.arrays()],
                    light=True)

    # --- the descent's use of the solids' model -------------------------------------------
    def start(self, x: wp.array, energy: wp.array, done: wp.array) -> None:
        """The descent's first evaluation: it records the solids' terms (or refreshes kept ones)
        where the trials that follow model them."""
        if self.modelled:
            self.boundary_mode.fill_(self.boundary_start)
        self.evaluate(x, self.fields, energy, done)
        if self.modelled:
            self.boundary_mode.fill_(MODEL)

    def anchor(self, x: wp.array, energy: wp.array, done: wp.array) -> None:
        """Integrate the triangles exactly at x and model them around it from now on: the energy
        there becomes the exact one (so the descent must take a new gradient and direction)."""
        self.boundary_mode.fill_(RECORD)
        energy.zero_()
        self.evaluate(x, self.fields, energy, done)
        self.boundary_mode.fill_(MODEL)

    def finish(self) -> None:
        """After the descent: evaluations outside it integrate exactly."""
        if self.modelled:
            self.boundary_mode.fill_(EXACT)

    def trust_widened(self, trust_radius: wp.array) -> None:
        """Some particles' trust radii grew within the step: their pairs for the larger reach
        (the lists rebuilt first if a widened particle has drifted past their slack)."""
        self.neighbors.recheck(self.x_pred, self.count, trust_radius)
        self.neighbors.trim(self.x_pred, trust_radius, self.count)

    # --- kept boundary models ----------------------------------------------------------
    def forget_boundary_models(self, start: int, stop: int) -> None:
        """Mark the boundary models of slots [start, stop) as recorded nowhere: REFRESH records them anew."""
        if stop > start:
            self.model_x[start:stop].fill_(wp.vec3(FAR, FAR, FAR))

    def state_dict(self, n: int) -> dict[str, np.ndarray]:
        """The boundary models, where "when_moved" keeps them over steps (elsewhere each step
        records its own)."""
        if self.boundary_start != REFRESH:
            return {}
        return {"boundary_model_x": self.model_x[:n].numpy().copy(),
                "boundary_model": structured_to_unstructured(self.models[:n].numpy())}

    def load_state_dict(self, state: dict[str, np.ndarray], n: int) -> None:
        if "boundary_model" in state:
            self.model_x[:n].assign(state["boundary_model_x"])
            self.models[:n].assign(unstructured_to_structured(state["boundary_model"], self.models[:1].numpy().dtype))
        else:  # a run that did not keep them, or a checkpoint from before they were kept
            self.forget_boundary_models(0, n)
