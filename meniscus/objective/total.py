"""The objective of paper Eq. 8, its terms added in one place:

    E(x) = sum_i [ inertia_i + V0 f(rho_i) ] + E_cohesion + E_adhesion

(meniscus.objective.inertia, .bulk, .cohesion, .adhesion: each term's energy and gradient, for
pairs and for boundary integrals). `density_energy` evaluates E and the per-particle fields its
gradient needs at one set of positions, from the pair sums of the density pass
(meniscus.objective.pair_sums) and the solids' terms (meniscus.objective.solid_terms);
`energy_gradient` adds the gradient g = dE/dx of the total energy (reaction terms of neighbours
included) and the diagonal Gauss-Newton preconditioner D from the pair sums of the gradient pass.
"""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import chunk_item, chunk_row
from meniscus.boundary import BoundaryTerms
from meniscus.kernels import kernel_w
from meniscus.minimize.sums import SUM_FORCE, SUM_STEP_SQ
from meniscus.objective.adhesion import adhesion_energy, adhesion_gradient
from meniscus.objective.bulk import (bulk_curvature, bulk_energy, bulk_solid_force, compression_derivative,
                                     expansion_derivative)
from meniscus.objective.inertia import inertia_curvature, inertia_energy, inertia_gradient
from meniscus.objective.solid_terms import boundary_terms, far_terms
from meniscus.objective.uniform_deficit import moment_pull, uniform_deficit
from meniscus.params import FluidParams, SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)


@wp.func
def take_rows(rows: wp.array2d(dtype=wp.vec4), i: int) -> wp.vec4:
    """Particle i's pair sums, added over the rows in a fixed order, and the rows cleared for the
    next pass."""
    total = wp.vec4(0.0, 0.0, 0.0, 0.0)
    for r in range(rows.shape[0]):
        total += rows[r, i]
        rows[r, i] = wp.vec4(0.0, 0.0, 0.0, 0.0)
    return total


@wp.kernel
def density_energy(
    x: wp.array(dtype=wp.vec3),
    x_pred: wp.array(dtype=wp.vec3),
    P: FluidParams,
    S: SolidParams,
    done: wp.array(dtype=wp.int32),
    pair_sums: wp.array2d(dtype=wp.vec4),
    moment_sums: wp.array2d(dtype=wp.vec4),
    pair_energy: wp.array(dtype=float),
    rho: wp.array(dtype=float),
    normal_integral: wp.array(dtype=wp.vec3),
    fp: wp.array(dtype=float),
    fp_solid: wp.array(dtype=float),
    fpp: wp.array(dtype=float),
    adhesion_n: wp.array(dtype=wp.vec3),
    cohesion_grad: wp.array(dtype=wp.vec3),
    pull: wp.array(dtype=wp.vec3),
    energy: wp.array2d(dtype=wp.float64),
    boundary_mode: wp.array(dtype=wp.int32),
    model_x: wp.array(dtype=wp.vec3),
    model: wp.array(dtype=BoundaryTerms),
    solid_far: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """Density (fluid sum + rho0 Phi), N, f' (df/drho_fluid: what the pairs see), its compression
    part (what the solid's term sees), f'', the adhesion and cohesion gradients, the moment's pull
    and the energy sum, from the pair sums of `meniscus.objective.pair_sums.density_pairs`. The
    expansion side reads the fluid density plus the uniform liquid's deficit at the particle's
    depth (meniscus.objective.uniform_deficit). Where solid_far (predict) the boundary terms are
    zero without a query."""
    i = chunk_item(wp.tid(), chunk, chunks)
    if done[0] != 0:
        return
    xi = x[i]
    pairs = take_rows(pair_sums, i)
    m = take_rows(moment_sums, i)
    moment = wp.vec3(m[0], m[1], m[2])
    b = BoundaryTerms()
    if solid_far[i] == 0:
        b = boundary_terms(xi, i, S, P.h, boundary_mode[0], model_x, model)
    else:
        b = far_terms(xi, i, S, boundary_mode[0], model_x, model)
    r_fluid = P.mass * (kernel_w(0.0, P.h) + pairs[0])
    r = r_fluid + P.rho0 * b.phi
    rho[i] = r
    normal_integral[i] = b.n_w
    deficit = uniform_deficit(P.uniform_deficit, P.uniform_deficit_step, wp.length(moment) / P.h)
    r_exp = r_fluid + P.rho0 * deficit[0]  # what the expansion side reads
    f_solid = compression_derivative(r, P.rho0, P.stiffness)
    f_exp = expansion_derivative(r_exp, P.rho0, P.expansion, P.expansion_held)
    fp_solid[i] = f_solid
    fp[i] = f_solid + f_exp
    fpp[i] = bulk_curvature(r, r_exp, P.rho0, P.stiffness, P.expansion, P.expansion_held)
    pull[i] = moment_pull(moment, deficit[1], f_exp, P.volume, P.rho0, P.h)
    e = inertia_energy(xi, x_pred[i], P.inertia_weight) + P.volume * bulk_energy(r, r_exp, P.rho0, P.stiffness,
                                                                                 P.expansion, P.expansion_held)
    if P.surface != 0:
        adhesion_n[i] = b.adhesion_n
        cohesion_grad[i] = wp.vec3(pairs[1], pairs[2], pairs[3])
        e += pair_energy[i] + adhesion_energy(b, P.volume)
    wp.atomic_add(energy, chunk_row(wp.tid(), chunk, chunks, energy.shape[0]), 0, wp.float64(e))


@wp.kernel
def energy_gradient(
    x: wp.array(dtype=wp.vec3),
    x_pred: wp.array(dtype=wp.vec3),
    P: FluidParams,
    normal_integral: wp.array(dtype=wp.vec3),
    fp_solid: wp.array(dtype=float),
    fpp: wp.array(dtype=float),
    adhesion_n: wp.array(dtype=wp.vec3),
    cohesion_grad: wp.array(dtype=wp.vec3),
    pair_force: wp.array2d(dtype=wp.vec4),
    pair_grad_w: wp.array2d(dtype=wp.vec4),
    grad: wp.array(dtype=wp.vec3),
    diag: wp.array(dtype=float),
    sums: wp.array2d(dtype=wp.float64),
    chunks: int,
    chunk: int,
):
    """g_i = m/dt^2 (x_i - x*_i) + V0 [m sum_j (f'_i + f'_j) gradW_ij - f'_solid,i rho0 N_i] + surface, and D_i,
    from the pair sums of `gradient_pairs` (the surface terms' gradients come from the density pass).

    Also the sums the stopping rule needs, sum |z|^2 with z = g / D (the preconditioned step), and
    sum g, the net force the descent has not yet balanced (zero at the minimum)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    xi = x[i]
    pf = take_rows(pair_force, i)
    pg = take_rows(pair_grad_w, i)
    drho_i = P.mass * wp.vec3(pg[0], pg[1], pg[2]) - P.rho0 * normal_integral[i]
    g = inertia_gradient(xi, x_pred[i], P.inertia_weight) + wp.vec3(pf[0], pf[1], pf[2]) - bulk_solid_force(
        fp_solid[i], P.rho0, P.volume, normal_integral[i])
    if P.surface != 0:
        g += cohesion_grad[i] - adhesion_gradient(adhesion_n[i], P.volume)
    dii = inertia_curvature(P.inertia_weight) + P.volume * (fpp[i] * wp.dot(drho_i, drho_i) + P.mass * P.mass * pf[3])
    grad[i] = g
    diag[i] = dii
    z = g / dii
    row = chunk_row(wp.tid(), chunk, chunks, sums.shape[0])
    wp.atomic_add(sums, row, SUM_STEP_SQ, wp.float64(wp.dot(z, z)))
    for c in range(3):
        wp.atomic_add(sums, row, SUM_FORCE + c, wp.float64(g[c]))


@wp.kernel
def commit_trial(
    accept: wp.array(dtype=wp.int32),
    x_trial: wp.array(dtype=wp.vec3),
    rho_trial: wp.array(dtype=float),
    n_trial: wp.array(dtype=wp.vec3),
    fp_trial: wp.array(dtype=float),
    fp_solid_trial: wp.array(dtype=float),
    fpp_trial: wp.array(dtype=float),
    adh_trial: wp.array(dtype=wp.vec3),
    coh_trial: wp.array(dtype=wp.vec3),
    pull_trial: wp.array(dtype=wp.vec3),
    x: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    n: wp.array(dtype=wp.vec3),
    fp: wp.array(dtype=float),
    fp_solid: wp.array(dtype=float),
    fpp: wp.array(dtype=float),
    adh: wp.array(dtype=wp.vec3),
    coh: wp.array(dtype=wp.vec3),
    pull: wp.array(dtype=wp.vec3),
    chunks: int,
    chunk: int,
):
    """Copy the accepted trial's fields into the current iterate (nothing when rejected)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    if accept[0] == 0:
        return
    x[i] = x_trial[i]
    rho[i] = rho_trial[i]
    n[i] = n_trial[i]
    fp[i] = fp_trial[i]
    fp_solid[i] = fp_solid_trial[i]
    fpp[i] = fpp_trial[i]
    adh[i] = adh_trial[i]
    coh[i] = coh_trial[i]
    pull[i] = pull_trial[i]
