"""The descent's decisions, on the device: a trial within the trust region and out of the solids,
the stopping tests, and the line search (Armijo acceptance, the step cut by the parabola through
two energies). Status codes (`status`) name how a descent stopped."""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import chunk_item, slot_total
from meniscus.collision import constrained_move
from meniscus.minimize.sums import SUM_DECREASE, SUM_FORCE, SUM_STEP_SQ
from meniscus.params import SolidParams

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

ARMIJO_C = 1.0e-4
ALPHA_MIN = 1.0 / 1024.0
RUNNING = wp.constant(0)  # status of a descent that has not stopped
CONVERGED = wp.constant(1)  # the RMS preconditioned step fell below the tolerance
STALLED = wp.constant(2)  # the possible decrease fell below float resolution (or the step below ALPHA_MIN)
CAPPED = wp.constant(3)  # max_iterations reached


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
    """x_t = x + alpha p, p = -H g (h_grad, meniscus.minimize.lbfgs), within each particle's trust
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
    """After each gradient: stop (CONVERGED) when the RMS preconditioned step is below
    tolerance, before a trial is made and evaluated for nothing; the iteration counts as one.

    residual keeps the net unbalanced force of the latest gradient (see remove_momentum_residual)."""
    if done[0] != 0:
        return
    for c in range(3):
        residual[c] = slot_total(sums, SUM_FORCE + c)
    if wp.sqrt(slot_total(sums, SUM_STEP_SQ) / wp.float64(count)) < wp.float64(tolerance):
        done[0] = 1
        status[0] = CONVERGED
        iterations[0] = iterations[0] + 1


@wp.kernel
def next_iteration(done: wp.array(dtype=wp.int32), loop: wp.array(dtype=wp.int32), max_iterations: int,
                   anchor_every: int, running: wp.array(dtype=wp.int32), anchor: wp.array(dtype=wp.int32)):
    """After an iteration: running = 1 while the descent is not done and below max_iterations
    iterations; anchor = 1 before every anchor_every-th (> 1) iteration (Minimizer._iteration)."""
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
    """Armijo accept/reject and the other stopping rules (STALLED, CAPPED).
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
        status[0] = STALLED
    elif it >= max_iterations:
        done[0] = 1
        status[0] = CAPPED


@wp.kernel
def keep_start_energy(energy: wp.array2d(dtype=wp.float64), start: wp.array(dtype=wp.float64)):
    """The energy a descent starts from (with `energy`, its final one: what it achieved)."""
    start[0] = slot_total(energy, 0)


@wp.kernel
def gradient_is_current(status: wp.array(dtype=wp.int32), current: wp.array(dtype=wp.int32)):
    """current = 1 when the descent converged (its last gradient is at the final x), else 0."""
    current[0] = wp.where(status[0] == CONVERGED, 1, 0)


@wp.kernel
def take_residual(current: wp.array(dtype=wp.int32), sums: wp.array2d(dtype=wp.float64),
                  residual: wp.array(dtype=wp.float64)):
    """After a stalled or capped descent: the net force of the gradient just evaluated at the final x."""
    if current[0] != 0:
        return
    for c in range(3):
        residual[c] = slot_total(sums, SUM_FORCE + c)
