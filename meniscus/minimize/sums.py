"""Slots of the descent's per-iteration sums (kept per chunk: meniscus.backend.parallel), which the
objective's gradient kernel fills as it goes (the stopping rule's) and the trials add to."""

import warp as wp

SUM_STEP_SQ = wp.constant(0)  # sum |g / D|^2, the preconditioned step
SUM_DECREASE = wp.constant(1)  # -g.(x_t - x), the decrease a trial promises
SUM_FORCE = wp.constant(2)  # 2, 3, 4: sum of g over all particles (x, y, z)
