"""Run health: a step's result is checked on the device; a bad one stops the run with a clear message.

Two problems are watched, each by the first step that shows it (kept on the device; the host
reads the flags after every step on the CPU, where that is free, and once per frame on a GPU):
  - a position, velocity or density that is NaN or infinite;
  - a density more than `max_compression` above rest (rho / rho0 - 1): the descent has lost hold.
A third is found before a frame: liquid too fast for the smallest time step (meniscus.solver).
Fast liquid by itself is not a failure: the time step adapts to it.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.backend.parallel import Launcher, chunk_item

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

NONE = 2**31 - 1  # "not seen yet" for the atomic minima
PROBLEMS = ("non-finite", "compressed")
_NONFINITE = wp.constant(0)
_COMPRESSED = wp.constant(1)
_PARTICLE = wp.constant(len(PROBLEMS))  # first[c, _PARTICLE + k]: the lowest particle showing problem k


class SimulationUnstable(RuntimeError):
    """The run went unstable; `report` says at which step, why, and an example particle."""

    def __init__(self, report: dict) -> None:
        super().__init__(report["message"])
        self.report = report


@wp.kernel
def check_health(
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    rho0: float,
    max_compression: float,
    stats: wp.array(dtype=wp.int32),
    first: wp.array2d(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """first[c, k]: the first step showing problem k in chunk c; first[c, _PARTICLE + k]: the lowest
    particle showing it."""
    i = chunk_item(wp.tid(), chunk, chunks)
    step = stats[0]
    if not (wp.isfinite(x[i]) and wp.isfinite(v[i]) and wp.isfinite(rho[i])):
        wp.atomic_min(first, chunk, _NONFINITE, step)
        wp.atomic_min(first, chunk, _PARTICLE + _NONFINITE, i)
        return
    if rho[i] > rho0 * (1.0 + max_compression):
        wp.atomic_min(first, chunk, _COMPRESSED, step)
        wp.atomic_min(first, chunk, _PARTICLE + _COMPRESSED, i)


class HealthMonitor:
    """Device flags of `check_health` and their translation into a `SimulationUnstable`."""

    def __init__(self, launch: Launcher, rho0: float, max_compression: float) -> None:
        self.launch = launch
        self.rho0 = rho0
        self.max_compression = max_compression
        self.first = wp.full((launch.rows, 2 * len(PROBLEMS)), NONE, dtype=wp.int32, device=launch.device)

    def check(self, n: int, x: wp.array, v: wp.array, rho: wp.array, stats: wp.array) -> None:
        """Launch the check of particles [0, n) for the step just taken (no host synchronisation)."""
        self.launch(check_health, n, [x, v, rho, self.rho0, self.max_compression, stats, self.first], light=True)

    def raise_if_unstable(self, frame: int, time: float, x_dev: wp.array, v_dev: wp.array, rho_dev: wp.array) -> None:
        """Read the flags; raise SimulationUnstable for the earliest problem seen (values as they are
        now). `time`: the simulated time now (the problem's step ended at most one frame before)."""
        first = self.first.numpy()
        steps = first[:, : len(PROBLEMS)].min(axis=0)
        if steps.min() == NONE:
            return
        kind = int(np.argmin(steps))
        rows = first[:, kind] == steps[kind]  # the chunks that saw it at that step: their lowest particle
        step, particle = int(steps[kind]), int(first[rows, len(PROBLEMS) + kind].min())
        x, v, rho = x_dev.numpy(), v_dev.numpy(), rho_dev.numpy()
        detail = {
            0: lambda: f"position {x[particle]}, velocity {v[particle]}, density {rho[particle]:g}",
            1: lambda: (f"its density is {rho[particle] / self.rho0 - 1.0:+.0%} from rest, beyond "
                        f"health.max_compression = {self.max_compression:g}: lower simulation.time_step or raise solver.bulk_stiffness"),
        }[kind]()
        report = {
            "problem": PROBLEMS[kind],
            "step": step,
            "time": time,
            "frame": frame,
            "particle": particle,
            "message": f"unstable at step {step} (t = {time:.4f} s, while computing frame {frame}): "
                       f"particle {particle} is {PROBLEMS[kind]}: {detail}",
        }
        raise SimulationUnstable(report)


def too_fast(frame: int, step: int, time: float, particle: int, speed: float, needed: float,
             smallest: float) -> SimulationUnstable:
    """The liquid would need a step below solver.min_time_step: the one failure of fast liquid."""
    return SimulationUnstable({
        "problem": "too fast for the smallest time step", "step": step, "time": time, "frame": frame,
        "particle": particle,
        "message": f"unstable before frame {frame} (t = {time:.4f} s): particle {particle} moves at {speed:.3g} m/s, "
                   f"which needs a time step of {needed:.3g} s, below solver.min_time_step = {smallest:g} s "
                   "(lower solver.min_time_step, or look for what throws the liquid)"})
