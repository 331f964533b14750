"""The Model: what a run does not change. The fluid's parameters, the solids (their triangles on
the device, their keyframed motion and per-solid adhesion and friction), the kernels and their
tables, and the time step. Built once from a Scene; every kernel reads it through two structs
(meniscus.params)."""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.backend.device import Backend
from meniscus.kernels import lattice_correction
from meniscus.motion import SolidMotion
from meniscus.objective.uniform_deficit import deficit_table
from meniscus.params import FluidParams, SolidParams
from meniscus.scene import Scene
from meniscus.solids import SolidSet
from meniscus.surface_kernel import psi_kernel

SKIN = 0.25  # neighbour skin as a fraction of h
TRUST = 0.5 * SKIN  # how far (in h) the descent may take a particle from x*: the lists stay exact for the step
TRUST_MIN = TRUST / 4.0  # the least trust radius (in h): most particles' (time_step.predict)
LIST_SLACK = 0.0625  # how far (in h) x* may drift from where the lists were built before they are rebuilt
COLLISION_GAP = 1.0e-3  # how far short of a triangle a stopped particle stays, in units of d0
# "when_moved": a particle's boundary model is kept over steps while the step's start stays within this
# share of the trust radius of where it was recorded (VALIDATION.md, "Boundary models kept over steps")
MODEL_REACH = 0.5


class Model:
    """The static part of a simulation of `scene` on `backend`'s device."""

    def __init__(self, scene: Scene, backend: Backend) -> None:
        self.scene, self.device = scene, backend.device
        sim = scene.model.simulation
        self.spacing, self.support = scene.spacing, scene.support  # d0, h
        self.frame_dt = scene.frame_dt
        self.steps_per_frame = scene.substeps  # at the largest step, simulation.time_step
        self.dt = scene.frame_dt / self.steps_per_frame
        solver = scene.model.solver
        self.cfl, self.min_time_step = solver.cfl, solver.min_time_step
        self.gravity = wp.vec3(*sim.gravity)
        self.gravity_magnitude = float(np.linalg.norm(np.asarray(sim.gravity)))
        self.gap = COLLISION_GAP * scene.spacing
        self.psi = psi_kernel(scene.psi_support, self.device)  # shared by the fluid's pairs and the solids
        self.solids = SolidSet.from_scene(scene, self.device)
        self.motion = SolidMotion(scene, self.solids)
        self.motion.move_to(0.0, None)
        self.solid_params = self._solid_params()
        self.params = self._fluid_params()

    def _solid_params(self) -> SolidParams:
        s = SolidParams()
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
        s.model_reach = MODEL_REACH * TRUST * self.support
        return s

    def _fluid_params(self) -> FluidParams:
        sc = self.scene
        d0, h = sc.spacing, sc.support
        rho0 = sc.model.simulation.rest_density
        mass = rho0 * d0**3
        p = FluidParams()
        p.h = h
        p.psi = self.psi
        p.trust = TRUST * h
        self.trust_min = TRUST_MIN * h
        # a particle with no solid this near x* has no boundary terms in the step: the longer of the
        # two kernels' reaches (Psi's, for adhesion, passes h beyond colour support h/2) plus the trust radius
        self.solid_reach = max(h, sc.psi_support) + p.trust
        p.mass = mass * lattice_correction(d0, h)
        p.moment_volume = p.mass / rho0
        p.rho0 = rho0
        p.volume = d0**3
        p.stiffness = sc.model.solver.bulk_stiffness
        p.expansion = sc.expansion_stiffness
        p.expansion_held = sc.expansion_held
        p.uniform_deficit_step, table = deficit_table(h, d0)
        p.uniform_deficit = wp.array(table, dtype=float, device=self.device)
        p.inertia_weight = mass / self.dt**2
        cohesion = sc.cohesion * sc.surface_unit
        p.cohesion_weight = 0.5 * cohesion * d0**6
        p.surface = int(cohesion > 0.0 or self.solids.has_adhesion)
        self.particle_mass = mass
        return p

    def substeps_at(self, level: int) -> int:
        """Steps per frame at step-length level `level` (meniscus.solver): the longest step's, 2^level times."""
        return self.steps_per_frame * 2**level

    def params_for(self, dt: float) -> FluidParams:
        """The fluid's parameters for a step of dt (the inertia term's weight m / dt^2; the rest as
        `params`, which holds the largest step's)."""
        p = _copy(FluidParams, self.params)
        p.inertia_weight = self.particle_mass / dt**2
        return p

    def solid_params_for(self, steps: int) -> SolidParams:
        """The solids' parameters for a frame split into `steps` times as many steps as at the
        longest one: `friction` is the share of the slip a step of the longest length removes, so a
        step 1/steps as long removes 1 - (1 - friction)^(1/steps), the same share per unit time."""
        s = _copy(SolidParams, self.solid_params)
        keep = 1.0 - self.solids.friction.numpy().astype(np.float64)
        s.friction = wp.array((1.0 - keep ** (1.0 / steps)).astype(np.float32), dtype=float, device=self.device)
        return s

    def neighbor_reach(self, cpu_slack: bool) -> tuple[float, float, float]:
        """(list radius, the supports' reach, slack): pair distances stay within 2 (0.5 SKIN h +
        slack) of the lists': the trust region around x*, and x* within the slack of where the
        lists were built (`cpu_slack`: lists kept over steps; else rebuilt every step)."""
        h = self.support
        reach = max(h, self.scene.psi_support)
        slack = LIST_SLACK * h if cpu_slack else 0.0
        return reach + SKIN * h + 2.0 * slack, reach, slack

    def list_capacity(self, radius: float, max_neighbors: int) -> int:
        """Entries per particle for lists of `radius`: max_neighbors at h (1 + SKIN), scaled by volume."""
        return max(max_neighbors, int(np.ceil(max_neighbors * (radius / (self.support * (1.0 + SKIN))) ** 3)))


def _copy(struct, source):  # noqa: ANN001, ANN202 - a Warp struct type and one of its instances
    """A new instance of the Warp struct `struct` with every field as in `source`."""
    copy = struct()
    for name in struct.vars:
        setattr(copy, name, getattr(source, name))
    return copy
