"""One time step (METHOD.md section 1): predict, descend on the total energy, collide, update.

The descent minimises E(x) = sum_i [ m/(2 dt^2) |x_i - x*_i|^2 + V0 f(rho_i) ] over all positions
(paper Eq. 8 in SI units; surface terms join in `meniscus.energies`). Each iteration:
  1. g = dE/dx, the gradient of the TOTAL energy (reaction terms of neighbours included), and a
     diagonal Gauss-Newton preconditioner D;
  2. the limited-memory BFGS direction p = -H g (meniscus.quasi_newton: its inverse-Hessian
     estimate from the last accepted moves, started from D^-1) and a trial x_t = x + alpha p,
     alpha = 1 first, kept within a trust region around x* (half the neighbour skin, so the lists
     built at x* stay exact for the whole step);
  3. x_t is kept out of the solids by continuous collision (a projected step);
  4. E(x_t) and the Armijo test E(x_t) <= E(x) - c * g.(x - x_t): accept, or reject and try the
     same direction again with alpha cut by the parabola through the two energies. So the
     objective never increases within a step.
It stops when the RMS preconditioned step is below `tolerance * d0` (converged), when the
possible decrease is below float resolution (stalled), or at `max_iterations` (capped).
All decisions are taken on the device. The loop and its early exit are Warp's capture_while and
capture_if on device flags: in a captured step (meniscus.graphs) they are the graph's conditional
nodes, so the host only launches the graph; outside one the host reads the flags.
"""

from __future__ import annotations

import warp as wp

from meniscus.boundary import BoundaryTerms, boundary_integrals
from meniscus.energies.bulk import bulk_curvature, bulk_energy, compression_derivative, expansion_derivative
from meniscus.energies.inertia import inertia_energy, inertia_gradient
from meniscus.kernels import kernel_w
from meniscus.parallel import chunk_item, chunk_row, slot_total
from meniscus.surface_kernel import PsiKernel

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

ARMIJO_C = 1.0e-4
ALPHA_MIN = 1.0 / 1024.0
# slots of the per-iteration sums
SUM_STEP_SQ = wp.constant(0)
SUM_DECREASE = wp.constant(1)
SUM_FORCE = wp.constant(2)  # 2, 3, 4: sum of g over all particles (x, y, z)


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
    expansion: float  # mu, its resistance to expansion, Pa (meniscus.energies.bulk)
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


@wp.func
def solid_integrals(x: wp.vec3, S: SolidParams, h: float) -> BoundaryTerms:
    if S.triangles == 0:
        return BoundaryTerms()
    return boundary_integrals(x, S.mesh, S.points, S.indices, S.two_sided, S.skip_edges, S.adhesion, h, S.psi)


EXACT = wp.constant(0)  # boundary_mode: integrate the triangles
RECORD = wp.constant(1)  # integrate, and keep the result as the step's model
MODEL = wp.constant(2)  # first-order model around the recorded point (solver.boundary_update "every_step" or K)
REFRESH = wp.constant(3)  # RECORD where the particle has moved model_reach from its recorded point, else MODEL
FREE_MARGIN = wp.constant(1.01)  # a query radius's margin over float rounding (predict)
FAR_AWAY = wp.constant(1.0e30)  # the distance to solids that no query reached (distance_within)
TRUST_GROWTH = wp.constant(4.0)  # a particle's trust radius over its previous step's correction (predict)


@wp.func
def boundary_terms(x: wp.vec3, i: int, S: SolidParams, h: float, mode: int, model_x: wp.array(dtype=wp.vec3),
                   model: wp.array(dtype=BoundaryTerms)) -> BoundaryTerms:
    """The solid's terms at x: exact, or Phi and the adhesion energy to first order around the
    point last recorded (the step's start, the latest anchor, or with REFRESH an earlier step's
    start), with their gradients (-N, -N_Psi) held there (so the energy and the gradient the descent
    uses stay consistent)."""
    if mode == REFRESH:
        moved = x - model_x[i]
        if wp.dot(moved, moved) > S.model_reach * S.model_reach:
            mode = RECORD
    if mode == EXACT or mode == RECORD:
        b = solid_integrals(x, S, h)
        if mode == RECORD:
            model_x[i] = x
            model[i] = b
        return b
    b = model[i]
    dx = x - model_x[i]
    b.phi = b.phi - wp.dot(b.n_w, dx)
    b.adhesion = b.adhesion - wp.dot(b.adhesion_n, dx)
    return b


@wp.func
def distance_within(x: wp.vec3, radius: float, S: SolidParams) -> float:
    """The distance from x to the nearest triangle where one lies within `radius`; beyond it, FAR."""
    if S.triangles == 0:
        return FAR_AWAY
    q = wp.mesh_query_point_no_sign(S.mesh, x, radius)
    if not q.result:
        return FAR_AWAY
    return wp.length(wp.mesh_eval_position(S.mesh, q.face, q.u, q.v) - x)


@wp.func
def nothing_within(x: wp.vec3, radius: float, S: SolidParams) -> bool:
    """No triangle within `radius` of x."""
    if S.triangles == 0:
        return True
    return not wp.mesh_query_point_no_sign(S.mesh, x, radius).result


@wp.kernel
def predict(
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    x_start: wp.array(dtype=wp.vec3),
    x_pred: wp.array(dtype=wp.vec3),
    gravity: wp.vec3,
    dt: float,
    S: SolidParams,
    gap: float,
    correction: wp.array(dtype=wp.vec3),
    warm_start: float,
    trust: float,
    trust_min: float,
    carry: wp.array(dtype=wp.vec3),
    reach: float,
    clear: wp.array(dtype=wp.int32),
    trust_radius: wp.array(dtype=float),
    solid_reach: float,
    solid_far: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """v += dt g; x* = x + dt v, kept out of the solids (an inelastic contact). A particle that a
    moving solid carried this step (meniscus.motion) started the step `carry` behind its x.

    The descent starts from x* plus the previous step's correction c = x - x* (times warm_start),
    within the trust region: the pressure that holds a resting fluid up changes little from step
    to step. For the same reason each particle's trust radius is TRUST_GROWTH |c| (within
    [trust_min, trust]): the neighbour pairs that can matter in the step are those within the
    supports plus the two trust radii (NeighborLists.trim). A trial that would take a particle
    beyond its own radius widens it to the whole trust radius and is made again (trial_positions),
    so the radii change no trial. One without a previous step (c = 0: the run's first step, or
    just emitted) gets the whole trust radius.
    clear = 1 where no triangle lies within `reach` (the trust radius plus the gap) of x*: every
    point of the step's trust region is then free, so its trials need no collision test
    (reach <= 0: always test). Where no triangle lies within reach of both moves and of that
    region (one query around x), the moves are taken as they are, with the same bits as the
    collision tests give there (the teardrops scene: most particles off the face's film).
    The same query sets solid_far = 1 where no triangle lies within solid_reach (h plus the trust
    radius) of every point the step can take the particle to: its boundary terms are zero for the
    whole step, and density_energy skips their mesh query (the droplet: most of the drop)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    vi = v[i] + dt * gravity
    v[i] = vi
    x0 = x[i]
    x_start[i] = x0 - carry[i]
    c = correction[i]
    size = wp.length(c)
    trust_radius[i] = wp.where(size > 0.0, wp.clamp(TRUST_GROWTH * size, trust_min, trust), trust)
    cap = trust * warm_start
    c = c * warm_start
    if size > trust:
        c = c * (trust / size)
    move = dt * vi
    free = FREE_MARGIN * (wp.length(move) + wp.max(reach, cap + gap))
    apart = FREE_MARGIN * (wp.length(move) + solid_reach)
    nearest = distance_within(x0, wp.max(free, apart), S)
    solid_far[i] = wp.where(nearest > apart, 1, 0)
    if nearest > free:
        xp = x0 + move
        x_pred[i] = xp
        clear[i] = wp.where(reach > 0.0, 1, 0)
        x[i] = xp + c
        return
    xp = constrained_move(x0, x0 + move, S, gap)
    x_pred[i] = xp
    far = 1
    if reach <= 0.0:
        far = 0
    elif not nothing_within(xp, reach, S):
        far = 0
    clear[i] = far
    x[i] = constrained_move(xp, xp + c, S, gap)


@wp.kernel
def store_correction(x: wp.array(dtype=wp.vec3), x_pred: wp.array(dtype=wp.vec3), correction: wp.array(dtype=wp.vec3),
                     chunks: int, chunk: int):
    """What the descent moved each particle from x*: the next step starts from it (see predict)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    correction[i] = x[i] - x_pred[i]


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
    pair_energy: wp.array(dtype=float),
    rho: wp.array(dtype=float),
    normal_integral: wp.array(dtype=wp.vec3),
    fp: wp.array(dtype=float),
    fp_solid: wp.array(dtype=float),
    fpp: wp.array(dtype=float),
    adhesion_n: wp.array(dtype=wp.vec3),
    cohesion_grad: wp.array(dtype=wp.vec3),
    energy: wp.array2d(dtype=wp.float64),
    boundary_mode: wp.array(dtype=wp.int32),
    model_x: wp.array(dtype=wp.vec3),
    model: wp.array(dtype=BoundaryTerms),
    solid_far: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """Density (fluid sum + rho0 Phi), N, f' (df/drho_fluid: what the pairs see), its compression
    part (what the solid's term sees), f'', the adhesion and cohesion gradients, and the energy
    sum, from the pair sums of `meniscus.pair_passes.density_pairs`. Where solid_far (predict)
    the boundary terms are zero without a query."""
    i = chunk_item(wp.tid(), chunk, chunks)
    if done[0] != 0:
        return
    xi = x[i]
    pairs = take_rows(pair_sums, i)
    b = BoundaryTerms()
    if solid_far[i] == 0:
        b = boundary_terms(xi, i, S, P.h, boundary_mode[0], model_x, model)
    r_fluid = P.mass * (kernel_w(0.0, P.h) + pairs[0])
    r = r_fluid + P.rho0 * b.phi
    rho[i] = r
    normal_integral[i] = b.n_w
    f_solid = compression_derivative(r, P.rho0, P.stiffness)
    fp_solid[i] = f_solid
    fp[i] = f_solid + expansion_derivative(r_fluid, P.rho0, P.expansion)
    fpp[i] = bulk_curvature(r, r_fluid, P.rho0, P.stiffness, P.expansion)
    e = inertia_energy(xi, x_pred[i], P.inertia_weight) + P.volume * bulk_energy(r, r_fluid, P.rho0, P.stiffness,
                                                                                 P.expansion)
    if P.surface != 0:
        adhesion_n[i] = b.adhesion_n
        cohesion_grad[i] = wp.vec3(pairs[1], pairs[2], pairs[3])
        e += pair_energy[i] + P.volume * b.adhesion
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
    g = inertia_gradient(xi, x_pred[i], P.inertia_weight) + wp.vec3(pf[0], pf[1], pf[2]) - (
        P.volume * fp_solid[i] * P.rho0) * normal_integral[i]
    if P.surface != 0:
        g += cohesion_grad[i] - P.volume * adhesion_n[i]
    dii = P.inertia_weight + P.volume * (fpp[i] * wp.dot(drho_i, drho_i) + P.mass * P.mass * pf[3])
    grad[i] = g
    diag[i] = dii
    z = g / dii
    row = chunk_row(wp.tid(), chunk, chunks, sums.shape[0])
    wp.atomic_add(sums, row, SUM_STEP_SQ, wp.float64(wp.dot(z, z)))
    for c in range(3):
        wp.atomic_add(sums, row, SUM_FORCE + c, wp.float64(g[c]))


@wp.kernel
def trial_positions(
    x: wp.array(dtype=wp.vec3),
    x_pred: wp.array(dtype=wp.vec3),
    grad: wp.array(dtype=wp.vec3),
    h_grad: wp.array(dtype=wp.vec3),
    alpha: wp.array(dtype=float),
    trust_radius: wp.array(dtype=float),
    S: SolidParams,
    gap: float,
    done: wp.array(dtype=wp.int32),
    clear: wp.array(dtype=wp.int32),
    x_trial: wp.array(dtype=wp.vec3),
    sums: wp.array2d(dtype=wp.float64),
    trust: float,
    pressed: wp.array(dtype=wp.int32),
    widen: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """x_t = x + alpha p, p = -H g (h_grad, meniscus.quasi_newton), within each particle's trust
    region around x* (trust_radius, set by predict), out of the solids.

    The limits are projections; Armijo checks that the step still descends. x and x_t both lie in
    the trust region, and so does the segment between them: where no solid comes near it (clear,
    see predict) the move cannot meet one, and the collision test is skipped (teardrops: the
    test was a sixth of a step).
    """
    i = chunk_item(wp.tid(), chunk, chunks)
    if done[0] != 0:
        return
    g = grad[i]
    target = x[i] - alpha[0] * h_grad[i]
    off = target - x_pred[i]
    dist = wp.length(off)
    t = trust_radius[i]
    held = dist > t
    if held:
        target = x_pred[i] + off * (t / dist)
    xt = target
    if clear[i] == 0:
        xt = constrained_move(x[i], target, S, gap)
    if wp.length(xt - x_pred[i]) > t:  # a slide left the region: keep this particle still
        xt = x[i]
        held = True
    if held and t < trust:  # by its own radius, not the trust region's: widened, and the trial made again
        pressed[i] = 1
        widen[0] = 1
    x_trial[i] = xt
    wp.atomic_add(sums, chunk, SUM_DECREASE, wp.float64(-wp.dot(g, xt - x[i])))


@wp.kernel
def widen_trust(pressed: wp.array(dtype=wp.int32), trust: float, trust_radius: wp.array(dtype=float),
                chunks: int, chunk: int):
    """The whole trust radius for the particles a trial held at their own (trial_positions)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    if pressed[i] != 0:
        trust_radius[i] = trust
        pressed[i] = 0


@wp.kernel
def forget_decrease(sums: wp.array2d(dtype=wp.float64)):
    """Before a trial is made again: the decrease its first making added is not counted twice."""
    for r in range(sums.shape[0]):
        sums[r, SUM_DECREASE] = wp.float64(0.0)


@wp.kernel
def start_iteration(sums: wp.array2d(dtype=wp.float64), keep_gradient: wp.array(dtype=wp.int32)):
    """Clear the per-iteration sums; after a rejected trial x has not moved, so the gradient and its
    sums are kept (not evaluated again), and so is the direction."""
    for r in range(sums.shape[0]):
        if keep_gradient[0] == 0:
            for slot in range(sums.shape[1]):
                sums[r, slot] = wp.float64(0.0)
        else:
            sums[r, SUM_DECREASE] = wp.float64(0.0)


@wp.kernel
def check_converged(
    sums: wp.array2d(dtype=wp.float64),
    count: int,
    tolerance: float,
    done: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
    iterations: wp.array(dtype=wp.int32),
    residual: wp.array(dtype=wp.float64),
):
    """After each gradient: stop (status 1, converged) when the RMS preconditioned step is below
    tolerance, before a trial is made and evaluated for nothing; the iteration counts as one.

    residual keeps the net unbalanced force of the latest gradient (see remove_momentum_residual)."""
    if done[0] != 0:
        return
    for c in range(3):
        residual[c] = slot_total(sums, SUM_FORCE + c)
    if wp.sqrt(slot_total(sums, SUM_STEP_SQ) / wp.float64(count)) < wp.float64(tolerance):
        done[0] = 1
        status[0] = 1
        iterations[0] = iterations[0] + 1


@wp.kernel
def next_iteration(done: wp.array(dtype=wp.int32), loop: wp.array(dtype=wp.int32), max_iterations: int,
                   anchor_every: int, running: wp.array(dtype=wp.int32), anchor: wp.array(dtype=wp.int32)):
    """After an iteration: running = 1 while the descent is not done and below max_iterations
    iterations; anchor = 1 before every anchor_every-th (> 1) iteration (Simulation._descend)."""
    k = loop[0] + 1
    loop[0] = k
    go = int(1)
    if done[0] != 0 or k >= max_iterations:
        go = 0
    running[0] = go
    anchor[0] = 0
    if go == 1 and anchor_every > 1 and k % anchor_every == 0:
        anchor[0] = 1


@wp.kernel
def line_search_decide(
    energy: wp.array2d(dtype=wp.float64),
    energy_trial: wp.array2d(dtype=wp.float64),
    sums: wp.array2d(dtype=wp.float64),
    max_iterations: int,
    alpha: wp.array(dtype=float),
    accept: wp.array(dtype=wp.int32),
    done: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
    iterations: wp.array(dtype=wp.int32),
    keep_gradient: wp.array(dtype=wp.int32),
):
    """Armijo accept/reject and the other stopping rules. status: 2 stalled, 3 capped.
    An accepted trial's successor starts at alpha = 1, the quasi-Newton step's own length; a
    rejected one is tried again along the same direction, alpha cut to the parabola's minimiser
    (within 0.1-0.5 of it). keep_gradient = 1 when x stays where it is (rejected, or done): its
    gradient and direction need not be evaluated again."""
    keep_gradient[0] = 1
    if done[0] != 0:
        accept[0] = 0
        return
    it = iterations[0] + 1
    iterations[0] = it
    decrease = slot_total(sums, SUM_DECREASE)
    e0 = slot_total(energy, 0)
    e_trial = slot_total(energy_trial, 0)
    # the parabola through E(0), its slope -decrease and E(trial), in units of the trial step
    curvature = e_trial - e0 + decrease
    best = wp.float64(1.0)
    if curvature > wp.float64(0.0):
        best = decrease / (wp.float64(2.0) * curvature)
    if e_trial <= e0 - wp.float64(ARMIJO_C) * wp.max(decrease, wp.float64(0.0)):
        accept[0] = 1
        keep_gradient[0] = 0
        for r in range(energy.shape[0]):
            energy[r, 0] = wp.float64(0.0)
        energy[0, 0] = e_trial
        alpha[0] = 1.0
    else:
        accept[0] = 0
        alpha[0] = alpha[0] * float(wp.clamp(best, wp.float64(0.1), wp.float64(0.5)))
    if alpha[0] < ALPHA_MIN or wp.abs(decrease) <= wp.float64(1.0e-9) * wp.abs(e0):
        done[0] = 1
        status[0] = 2
    elif it >= max_iterations:
        done[0] = 1
        status[0] = 3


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
    x: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    n: wp.array(dtype=wp.vec3),
    fp: wp.array(dtype=float),
    fp_solid: wp.array(dtype=float),
    fpp: wp.array(dtype=float),
    adh: wp.array(dtype=wp.vec3),
    coh: wp.array(dtype=wp.vec3),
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


@wp.func
def face_normal(S: SolidParams, face: int) -> wp.vec3:
    """Unit normal of triangle `face` as the solids are now (its winding's orientation)."""
    a = S.points[S.indices[3 * face]]
    return wp.normalize(wp.cross(S.points[S.indices[3 * face + 1]] - a, S.points[S.indices[3 * face + 2]] - a))


@wp.func
def keep_gap(x0: wp.vec3, x1: wp.vec3, S: SolidParams, gap: float) -> wp.vec3:
    """A move that ends within `gap` of a triangle it approached is lifted back to `gap` from it.

    The ray test stops a move a gap short of a face only along the move; a grazing move (along the
    face, slightly towards it) passes the extended ray and may end closer. Repeated, such moves
    crept to within float precision of the face (1e-9 m on a 0.3 m plane, measured), and the next
    move went through it. The lift is along the face's normal, by at most `gap`; if that meets
    another face (a corner) the particle does not move at all."""
    q = wp.mesh_query_point_no_sign(S.mesh, x1, gap)
    if not q.result:
        return x1
    p = wp.mesh_eval_position(S.mesh, q.face, q.u, q.v)
    n = face_normal(S, q.face)
    if wp.dot(x0 - p, n) < 0.0:  # the start's side
        n = -n
    depth = gap - wp.dot(x1 - p, n)
    if depth <= 0.0 or wp.dot(x1 - x0, n) >= 0.0:  # far enough, or moving away from it
        return x1
    if wp.mesh_query_ray(S.mesh, x1, n, depth).result:
        return x0
    return x1 + depth * n


@wp.func
def constrained_move(x0: wp.vec3, x1: wp.vec3, S: SolidParams, gap: float) -> wp.vec3:
    """Continuous collision along x0 -> x1: stop a gap off any triangle crossed, slide along it.

    x0 is on the allowed side (by induction from the seeding: predictions and every descent
    move go through here), so a particle never ends inside a closed solid or behind a shell.
    The stop is taken back along the path (by gap / cos of the incidence, at most to where the
    segment started), never off the hit point along its normal: the part of the path before the
    hit crosses nothing, whereas a point pushed off one face can land on or behind another where
    two meet (a particle in a box's corner left it that way).
    """
    if S.triangles == 0:
        return x1
    a = x0
    b = x1
    for it in range(4):
        d = b - a
        length = wp.length(d)
        if length <= 0.0:
            break
        direction = d / length
        hit = wp.mesh_query_ray(S.mesh, a, direction, length + gap)
        if not hit.result:
            break
        nrm = wp.normalize(hit.normal)
        cos_in = wp.dot(direction, nrm)
        if cos_in > 0.0:
            nrm = -nrm
            cos_in = -cos_in
        back = wp.min(hit.t, gap / wp.max(-cos_in, 1.0e-6))  # a gap off the face, on the free path
        contact = a + direction * (hit.t - back)
        rest = b - contact
        a = contact
        b = contact + rest - wp.min(wp.dot(rest, nrm), 0.0) * nrm
        if it == 3:
            b = contact
    return keep_gap(x0, b, S, gap)


@wp.kernel
def update_velocity(
    x_start: wp.array(dtype=wp.vec3), x: wp.array(dtype=wp.vec3), inv_dt: float, v: wp.array(dtype=wp.vec3),
    chunks: int, chunk: int,
):
    i = chunk_item(wp.tid(), chunk, chunks)
    v[i] = (x[i] - x_start[i]) * inv_dt


@wp.kernel
def gradient_is_current(status: wp.array(dtype=wp.int32), current: wp.array(dtype=wp.int32)):
    """current = 1 when the descent converged (its last gradient is at the final x), else 0."""
    current[0] = wp.where(status[0] == 1, 1, 0)


@wp.kernel
def take_residual(current: wp.array(dtype=wp.int32), sums: wp.array2d(dtype=wp.float64),
                  residual: wp.array(dtype=wp.float64)):
    """After a stalled or capped descent: the net force of the gradient just evaluated at the final x."""
    if current[0] != 0:
        return
    for c in range(3):
        residual[c] = slot_total(sums, SUM_FORCE + c)


@wp.kernel
def remove_momentum_residual(v: wp.array(dtype=wp.vec3), residual: wp.array(dtype=wp.float64), scale: float,
                             chunks: int, chunk: int):
    """v_i -= dt sum_j g_j / (N m): the momentum a descent stopped short of its minimum would create.

    E is translation invariant inside the fluid, so sum_j g_j is the unbalanced force (zero at the
    minimum); without this, the stopping tolerance makes a drop at rest random-walk (measured: 0.5 mm/s
    after 700 steps for 600 particles). scale = dt / (N m). Exact in the total, not per separate body."""
    i = chunk_item(wp.tid(), chunk, chunks)
    f = wp.vec3(float(residual[0]), float(residual[1]), float(residual[2]))
    v[i] = v[i] - scale * f


@wp.kernel
def xsph_viscosity(v: wp.array(dtype=wp.vec3), factor: float, pair_sums: wp.array2d(dtype=wp.vec4), chunks: int,
                   chunk: int):
    """v_i += c sum_j 2m / (rho_i + rho_j) (v_j - v_i) W_ij: symmetric, so momentum is conserved. In
    place: xsph_pairs has read every v_j (and a captured step keeps one velocity array)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    a = take_rows(pair_sums, i)
    v[i] = v[i] + factor * wp.vec3(a[0], a[1], a[2])


@wp.kernel
def accumulate_stats(iterations: wp.array(dtype=wp.int32), status: wp.array(dtype=wp.int32), stats: wp.array(dtype=wp.int32)):
    """stats: [steps, iterations, converged, stalled, capped, most iterations in one step]."""
    it = iterations[0]
    stats[0] += 1
    stats[1] += it
    st = status[0]
    if st == 1:
        stats[2] += 1
    elif st == 2:
        stats[3] += 1
    else:
        stats[4] += 1
    stats[5] = wp.max(stats[5], it)
