"""The kernels of a time step around the descent (METHOD.md section 1): the prediction x* and the
descent's start, the correction kept for the next step, the velocity update, the momentum a
stopped descent leaves, XSPH viscosity, and the descent's statistics."""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import chunk_item
from meniscus.collision import constrained_move, distance_within, nothing_within
from meniscus.minimize.line_search import CONVERGED, STALLED
from meniscus.objective.total import take_rows
from meniscus.params import SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

FREE_MARGIN = wp.constant(1.01)  # a query radius's margin over float rounding (predict)

TRUST_GROWTH = wp.constant(4.0)  # a particle's trust radius over its previous step's correction (predict)

# slots of the statistics kept over all steps (Simulation.descent_report)
STAT_KEYS = ("steps", "iterations", "stopped_converged", "stopped_stalled", "stopped_at_cap", "max_iterations_used")
STAT_STEPS = wp.constant(0)
STAT_ITERATIONS = wp.constant(1)
STAT_CONVERGED = wp.constant(2)
STAT_STALLED = wp.constant(3)
STAT_CAPPED = wp.constant(4)
STAT_MOST_ITERATIONS = wp.constant(5)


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

    The descent starts from x* plus the previous step's correction c = x - x*, within the trust
    region: the pressure that holds a resting fluid up changes little from step
    to step. For the same reason each particle's trust radius is TRUST_GROWTH |c| (within
    [trust_min, trust]): the neighbour pairs that can matter in the step are those within the
    supports plus the two trust radii (NeighborLists.trim). A trial that would take a particle
    beyond its own radius widens it to the whole trust radius and is made again (trial_positions),
    so the radii change no trial. One without a previous step (c = 0: the run's first step, or
    just emitted) gets the whole trust radius.
    clear = 1 where no triangle lies within `reach` (the trust radius plus the gap) of x*: every
    point of the step's trust region is then free, so its trials need no collision test. Where
    no triangle lies within reach of both moves and of that region (one query around x), the moves are taken as they are, with the same bits as the
    collision tests give there (the teardrops scene: most particles off the face's film).
    The same query sets solid_far = 1 where no triangle lies within solid_reach (the longer of h
    and Psi's support, plus the trust radius) of every point the step can take the particle to: its boundary terms are zero for the
    whole step, and density_energy skips their mesh query (the droplet: most of the drop)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    vi = v[i] + dt * gravity
    v[i] = vi
    x0 = x[i]
    x_start[i] = x0 - carry[i]
    c = correction[i]
    size = wp.length(c)
    trust_radius[i] = wp.where(size > 0.0, wp.clamp(TRUST_GROWTH * size, trust_min, trust), trust)
    if size > trust:
        c = c * (trust / size)
    move = dt * vi
    free = FREE_MARGIN * (wp.length(move) + wp.max(reach, trust + gap))
    apart = FREE_MARGIN * (wp.length(move) + solid_reach)
    nearest = distance_within(x0, wp.max(free, apart), S)
    solid_far[i] = wp.where(nearest > apart, 1, 0)
    if nearest > free:
        xp = x0 + move
        x_pred[i] = xp
        clear[i] = 1
        x[i] = xp + c
        return
    xp = constrained_move(x0, x0 + move, S, gap)
    x_pred[i] = xp
    clear[i] = wp.where(nothing_within(xp, reach, S), 1, 0)
    x[i] = constrained_move(xp, xp + c, S, gap)


@wp.kernel
def store_correction(x: wp.array(dtype=wp.vec3), x_pred: wp.array(dtype=wp.vec3), correction: wp.array(dtype=wp.vec3),
                     chunks: int, chunk: int):
    """What the descent moved each particle from x*: the next step starts from it (see predict)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    correction[i] = x[i] - x_pred[i]


@wp.kernel
def fastest_speed(v: wp.array(dtype=wp.vec3), out: wp.array(dtype=float), chunks: int, chunk: int):
    """out[0] = the largest |v| (a maximum: the same whatever the order)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    wp.atomic_max(out, 0, wp.length(v[i]))


@wp.kernel
def update_velocity(
    x_start: wp.array(dtype=wp.vec3), x: wp.array(dtype=wp.vec3), inv_dt: float, v: wp.array(dtype=wp.vec3),
    chunks: int, chunk: int,
):
    i = chunk_item(wp.tid(), chunk, chunks)
    v[i] = (x[i] - x_start[i]) * inv_dt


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
    stats[STAT_STEPS] += 1
    stats[STAT_ITERATIONS] += it
    st = status[0]
    if st == CONVERGED:
        stats[STAT_CONVERGED] += 1
    elif st == STALLED:
        stats[STAT_STALLED] += 1
    else:
        stats[STAT_CAPPED] += 1
    stats[STAT_MOST_ITERATIONS] = wp.max(stats[STAT_MOST_ITERATIONS], it)
