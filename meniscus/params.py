"""The parameters every kernel of a step reads, as Warp structs: the fluid's (FluidParams) and the
solids' (SolidParams). Filled once per run by meniscus.model.Model; a struct must not change once
a launch has been recorded with it (meniscus.backend.parallel.Launcher)."""

from __future__ import annotations

import warp as wp

from meniscus.surface_kernel import PsiKernel


@wp.struct
class FluidParams:
    h: float  # kernel support
    psi: PsiKernel  # the cohesion pair kernel Psi, support h_psi (h at colour support h/2)
    trust: float  # how far the descent may take a particle from x* (half the neighbour skin)
    max_neighbors: int
    cohesion_weight: float  # K_f V0^2 / 2 (J m^5)
    surface: int  # 1 when cohesion or any adhesion is on
    mass: float  # particle mass times the lattice correction (what the density sum uses)
    rho0: float
    volume: float  # V0 = d0^3
    stiffness: float  # lambda of the bulk energy, Pa
    expansion: float  # mu, its resistance to expansion, Pa (meniscus.objective.bulk)
    expansion_held: float  # the deficit up to which mu holds in full; it fades to nothing at twice it
    uniform_deficit: wp.array(dtype=float)  # D by |b| / h, what a uniform liquid misses at a depth (meniscus.objective.uniform_deficit)
    uniform_deficit_step: float  # the table's step in |b| / h
    moment_volume: float  # m / rho0, the weight of the first moment b
    inertia_weight: float  # m / dt^2
    half_pairs: int  # 1: each pair is listed once, under one of its particles (meniscus.neighbors), and both sides are summed


@wp.struct
class SolidParams:
    mesh: wp.uint64
    points: wp.array(dtype=wp.vec3)
    indices: wp.array(dtype=wp.int32)
    two_sided: wp.array(dtype=wp.int32)
    skip_edges: wp.array(dtype=wp.int32)
    adhesion: wp.array(dtype=float)  # K_T of each triangle's solid, J/m
    friction: wp.array(dtype=float)  # of each triangle's solid
    psi: PsiKernel  # the surface pair kernel Psi, for the adhesion integrals
    displacement: wp.array(dtype=wp.vec3)  # of each vertex over the step being taken (moving solids)
    triangles: int  # 0 when the scene has no solids
    model_reach: float  # REFRESH keeps a particle's model while it stays this close to where it was recorded
