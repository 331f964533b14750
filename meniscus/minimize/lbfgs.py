"""The descent's direction: limited-memory BFGS (Nocedal, Math. Comp. 35, 773, 1980), on the device.

The step is p = -H g, H the L-BFGS estimate of the inverse Hessian from the last MEMORY pairs
(s, y) = (x_new - x_old, g_new - g_old) of accepted moves, started from gamma D^-1 (D the diagonal
Gauss-Newton preconditioner at x, gamma = s.y / y.D^-1 y of the newest pair: Nocedal & Wright,
Numerical Optimization, 2nd ed., eqs. 7.19-7.20, with D^-1 for the identity). On CUDA the
two-loop recursion is one per-particle kernel per stored pair and loop: each thread reads the dot
product the previous kernel summed (in per-chunk rows, meniscus.backend.parallel) and adds its share of
the next, so a captured step runs it without the host. On the CPU one launch takes the particles
in turn (meniscus.backend.cpu_recursion, in C++: 2x Warp's loop) with the same bits; the bits do
not depend on the thread count.

Pairs are kept from step to step within a frame: x* moves between steps, but the curvature the
pairs sample (the bulk's stiffness, cohesion, the solids) barely changes, so a step starts with a
good estimate of it (BENCHMARKS.md). A pair is taken only within a step (across two steps the
gradients belong to different objectives). Its curvature is damped towards D's (Powell, Math.
Programming 14, 224, 1978, with D for the Hessian estimate): where s.y < DAMPING s.D s, y becomes
theta y + (1 - theta) D s with s.y = DAMPING s.D s. The energy is not convex (cohesion), and near
the minimum y, a difference of float32 gradients, is mostly rounding: undamped, such pairs claimed
almost no curvature, and H stretched single particles' steps 70-fold (a resting drop shot one
off); damped at Powell's 0.2, still 20-25-fold. At 0.5 the droplet needs 1-4% more iterations
than at 0.2 (BENCHMARKS.md).
"""

from __future__ import annotations

import warp as wp

from meniscus.backend.parallel import chunk_item, chunk_row, slot_total

MEMORY = wp.constant(4)  # pairs kept
SLOTS = wp.constant(5)  # their ring, with one slot more for a move waiting for its y (never a kept pair's)
COUNT = wp.constant(0)  # slots of the memory's state: pairs stored,
HEAD = wp.constant(1)  # the slot the next pair goes to,
PENDING = wp.constant(2)  # 1 while an accepted move waits for its gradient difference
DOT_SY = wp.constant(0)  # slots of the per-chunk dot products: s.y, y.D^-1 y and s.D s of the new pair,
DOT_YDY = wp.constant(1)
DOT_SDS = wp.constant(2)
DOT_DOWN = wp.constant(3)  # s_k.q of the first loop, k = 0 (newest) ... MEMORY - 1,
DOT_UP = wp.constant(3 + MEMORY)  # y_j.r of the second loop, j = 0 (oldest) ... MEMORY - 1
DAMPING = 0.5  # a pair's s.y is at least this times s.D s


@wp.func
def pair_slot(state: wp.array(dtype=wp.int32), newest_first: int) -> int:
    """The memory slot of the stored pair `newest_first` places back from the newest."""
    return (state[HEAD] - 1 - newest_first + 2 * SLOTS) % SLOTS


@wp.kernel
def take_pair(
    grad: wp.array(dtype=wp.vec3),
    grad_prev: wp.array(dtype=wp.vec3),
    diag: wp.array(dtype=float),
    memory_s: wp.array2d(dtype=wp.vec3),
    memory_y: wp.array2d(dtype=wp.vec3),
    state: wp.array(dtype=wp.int32),
    dots: wp.array2d(dtype=wp.float64),
    q: wp.array(dtype=wp.vec3),
    chunks: int,
    chunk: int,
):
    """After a new gradient: y = g - g_prev for the move waiting in memory_s (if any), its dot
    products, g kept as the next g_prev, and q = g to start the recursion."""
    i = chunk_item(wp.tid(), chunk, chunks)
    g = grad[i]
    if state[PENDING] != 0:
        slot = state[HEAD]
        y = g - grad_prev[i]
        s = memory_s[slot, i]
        memory_y[slot, i] = y
        row = chunk_row(wp.tid(), chunk, chunks, dots.shape[0])
        wp.atomic_add(dots, row, DOT_SY, wp.float64(wp.dot(s, y)))
        wp.atomic_add(dots, row, DOT_YDY, wp.float64(wp.dot(y, y) / diag[i]))
        wp.atomic_add(dots, row, DOT_SDS, wp.float64(wp.dot(s, s) * diag[i]))
    grad_prev[i] = g
    q[i] = g


@wp.kernel
def keep_pair(state: wp.array(dtype=wp.int32), dots: wp.array2d(dtype=wp.float64), rho: wp.array(dtype=wp.float64),
              gamma: wp.array(dtype=wp.float64), theta: wp.array(dtype=float)):
    """Store the waiting pair, damped (theta, for damp_pair; rho = 1 / s.y and gamma from the
    damped y), unless the move was nil; clear the dot products for the recursion."""
    theta[0] = 1.0
    if state[PENDING] != 0:
        state[PENDING] = 0
        sy = slot_total(dots, DOT_SY)
        ydy = slot_total(dots, DOT_YDY)
        sds = slot_total(dots, DOT_SDS)
        if sds > wp.float64(0.0):
            t = wp.float64(1.0)
            if sy < wp.float64(DAMPING) * sds:
                t = wp.float64(1.0 - DAMPING) * sds / (sds - sy)
            u = wp.float64(1.0) - t
            sy_damped = t * sy + u * sds
            ydy_damped = t * t * ydy + wp.float64(2.0) * t * u * sy + u * u * sds  # D^-1 (D s) = s
            slot = state[HEAD]
            theta[0] = float(t)
            rho[slot] = wp.float64(1.0) / sy_damped
            gamma[0] = sy_damped / ydy_damped
            state[HEAD] = (slot + 1) % SLOTS
            state[COUNT] = wp.min(state[COUNT] + 1, MEMORY)
    for r in range(dots.shape[0]):
        for slot in range(dots.shape[1]):
            dots[r, slot] = wp.float64(0.0)


@wp.kernel
def damp_pair(theta: wp.array(dtype=float), diag: wp.array(dtype=float), memory_s: wp.array2d(dtype=wp.vec3),
              memory_y: wp.array2d(dtype=wp.vec3), state: wp.array(dtype=wp.int32), chunks: int, chunk: int):
    """y = theta y + (1 - theta) D s for the pair keep_pair has just stored, when it damped it."""
    t = theta[0]
    if t == 1.0:
        return
    i = chunk_item(wp.tid(), chunk, chunks)
    slot = pair_slot(state, 0)
    memory_y[slot, i] = t * memory_y[slot, i] + (1.0 - t) * diag[i] * memory_s[slot, i]


@wp.func
def first_loop_coefficient(state: wp.array(dtype=wp.int32), rho: wp.array(dtype=wp.float64),
                           dots: wp.array2d(dtype=wp.float64), k: int) -> float:
    """a_k = rho_k s_k.q of the first loop (k newest first), from its summed dot product."""
    return float(rho[pair_slot(state, k)] * slot_total(dots, DOT_DOWN + k))


@wp.func
def first_loop_step_coefficient(k: int, state: wp.array(dtype=wp.int32), rho: wp.array(dtype=wp.float64),
                                dots: wp.array2d(dtype=wp.float64)) -> float:
    """What step k of the first loop takes y_{k-1} away with: a_{k-1} (0 at k = 0)."""
    if k == 0:
        return 0.0
    return first_loop_coefficient(state, rho, dots, k - 1)


@wp.func
def first_loop_item(k: int, i: int, count: int, a_prev: float, diag: wp.array(dtype=float),
                    memory_s: wp.array2d(dtype=wp.vec3), memory_y: wp.array2d(dtype=wp.vec3),
                    state: wp.array(dtype=wp.int32), gamma: wp.array(dtype=wp.float64), q: wp.array(dtype=wp.vec3)) -> wp.float64:
    """Particle i's part of step k = 0 ... count of the first loop: q -= a_{k-1} y_{k-1} (k >= 1;
    a_prev = first_loop_step_coefficient), and its share of s_k.q (slot DOT_DOWN + k); at k =
    count, r = gamma D^-1 q instead (D^-1 q with no pairs), and its share of y_0.r (slot DOT_UP;
    0: the oldest pair)."""
    v = q[i]
    if k >= 1:
        v = v - a_prev * memory_y[pair_slot(state, k - 1), i]
    share = wp.float64(0.0)
    if k < count:
        share = wp.float64(wp.dot(memory_s[pair_slot(state, k), i], v))
    elif count > 0:
        v = v * (float(gamma[0]) / diag[i])
        share = wp.float64(wp.dot(memory_y[pair_slot(state, count - 1), i], v))
    else:
        v = v / diag[i]
    q[i] = v
    return share


@wp.func
def first_loop_slot(k: int, count: int) -> int:
    return wp.where(k < count, DOT_DOWN + k, DOT_UP)


@wp.func
def second_loop_coefficient(j: int, count: int, state: wp.array(dtype=wp.int32), rho: wp.array(dtype=wp.float64),
                            dots: wp.array2d(dtype=wp.float64)) -> float:
    """What step j of the second loop adds s_j with: a_j - rho_j y_j.r."""
    newest_first = count - 1 - j
    b = float(rho[pair_slot(state, newest_first)] * slot_total(dots, DOT_UP + j))
    return first_loop_coefficient(state, rho, dots, newest_first) - b


@wp.func
def second_loop_item(j: int, i: int, count: int, c: float, memory_s: wp.array2d(dtype=wp.vec3),
                     memory_y: wp.array2d(dtype=wp.vec3), state: wp.array(dtype=wp.int32),
                     r: wp.array(dtype=wp.vec3)) -> wp.float64:
    """Particle i's part of step j = 0 (oldest) ... count - 1 of the second loop: r += c s_j (c =
    second_loop_coefficient), and its share of y_{j+1}.r (slot DOT_UP + j + 1; 0 after the newest)."""
    newest_first = count - 1 - j
    v = r[i] + c * memory_s[pair_slot(state, newest_first), i]
    r[i] = v
    if j + 1 < count:
        return wp.float64(wp.dot(memory_y[pair_slot(state, newest_first - 1), i], v))
    return wp.float64(0.0)


@wp.kernel
def first_loop(
    k: int,
    diag: wp.array(dtype=float),
    memory_s: wp.array2d(dtype=wp.vec3),
    memory_y: wp.array2d(dtype=wp.vec3),
    state: wp.array(dtype=wp.int32),
    rho: wp.array(dtype=wp.float64),
    gamma: wp.array(dtype=wp.float64),
    dots: wp.array2d(dtype=wp.float64),
    q: wp.array(dtype=wp.vec3),
    chunks: int,
    chunk: int,
):
    """Launch k = 0 ... MEMORY of the first loop (first_loop_item); launches past the pairs stored do nothing."""
    count = state[COUNT]
    if k > count:
        return
    i = chunk_item(wp.tid(), chunk, chunks)
    share = first_loop_item(k, i, count, first_loop_step_coefficient(k, state, rho, dots), diag, memory_s, memory_y,
                            state, gamma, q)
    wp.atomic_add(dots, chunk_row(wp.tid(), chunk, chunks, dots.shape[0]), first_loop_slot(k, count), share)


@wp.kernel
def second_loop(
    j: int,
    memory_s: wp.array2d(dtype=wp.vec3),
    memory_y: wp.array2d(dtype=wp.vec3),
    state: wp.array(dtype=wp.int32),
    rho: wp.array(dtype=wp.float64),
    dots: wp.array2d(dtype=wp.float64),
    r: wp.array(dtype=wp.vec3),
    chunks: int,
    chunk: int,
):
    """Launch j = 0 ... MEMORY - 1 of the second loop (second_loop_item); launches past the pairs
    stored do nothing. r ends as H g."""
    count = state[COUNT]
    if j >= count:
        return
    i = chunk_item(wp.tid(), chunk, chunks)
    share = second_loop_item(j, i, count, second_loop_coefficient(j, count, state, rho, dots), memory_s, memory_y,
                             state, r)
    wp.atomic_add(dots, chunk_row(wp.tid(), chunk, chunks, dots.shape[0]), DOT_UP + j + 1, share)


@wp.kernel
def remember_move(accept: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3), x_trial: wp.array(dtype=wp.vec3),
                  memory_s: wp.array2d(dtype=wp.vec3), state: wp.array(dtype=wp.int32), chunks: int, chunk: int):
    """s = x_trial - x of an accepted trial, into the slot the next pair goes to (before x moves);
    its y follows from the next gradient (take_pair)."""
    if accept[0] == 0:
        return
    i = chunk_item(wp.tid(), chunk, chunks)
    memory_s[state[HEAD], i] = x_trial[i] - x[i]
    if i == 0:
        state[PENDING] = 1
