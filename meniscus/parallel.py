"""Per-particle kernels on every CPU core, from the same kernels that run on CUDA.

Warp runs a CPU launch on one thread, but releases Python's lock while it runs, so launches
from a pool of Python threads run at once (measured: 1.6x on 2 cores for a compute-bound kernel).
The particles are dealt to `chunks` launches in blocks of BLOCK, round-robin, so that each chunk
gets a share of every region of the fluid (particles are seeded in order, e.g. a sphere from its
centre outwards, and cost differs between the inside, the surface and the walls). Every
per-particle kernel takes two last parameters, `chunks` and `chunk`, and finds its particle with
`chunk_item`. Floating-point sums that many particles add to (the objective, the descent's sums,
and the pair passes' per-particle sums: each pair is listed once and adds to both of its
particles, meniscus.solver) are kept in `rows` rows, one per block modulo `rows` (`chunk_row`), and added up
in a fixed order by the kernel that reads them. The number of chunks always divides `rows`, so
each row is written by one thread only, in the order of its blocks, whatever the number of
chunks: runs on 1, 2 and 4 threads (any count dividing ROWS) give the same bits, and never depend
on thread timing. On CUDA there is one chunk and one row.

Handing a share to a pool thread and waiting for it costs 100-130 us on a 2-core virtual machine
(benchmarks/bench_thread_handoff.py), more than a cheap kernel over a few thousand particles takes
on one thread. So each kernel's launches are timed, shared and unshared (`ShareChoice`), and the
faster way is taken; the bits are the same either way, as above.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import warp as wp

MIN_PARTICLES_PER_CHUNK = 256  # below this a thread costs more than it saves
BLOCK = 64  # particles dealt at a time (whole cache lines per thread: no false sharing)
ROW_WIDTH = 16  # float64 slots per row of a per-chunk sum: two cache lines, never shared by two threads
ROWS = 4  # rows of the floating-point sums on the CPU (more where more threads run, a multiple of their count)
EXPLORE_EVERY = 64  # launches of a kernel between two tries of the way it is not launched now
DRIFT = 0.05  # how far a kernel's cost estimate may rise per launch (a slower launch counts only this much)


@wp.func
def chunk_item(tid: int, chunk: int, chunks: int) -> int:
    """The particle that launch thread `tid` of chunk `chunk` handles."""
    return ((tid // BLOCK) * chunks + chunk) * BLOCK + tid % BLOCK


@wp.func
def chunk_row(tid: int, chunk: int, chunks: int, rows: int) -> int:
    """The row of a sum that launch thread `tid` of chunk `chunk` adds to: its block's modulo `rows`
    (with chunks dividing rows, a row belongs to one chunk)."""
    return ((tid // BLOCK) * chunks + chunk) % rows


def chunk_size(n: int, chunk: int, chunks: int) -> int:
    """How many of n particles chunk_item gives to `chunk` (the inverse count of chunk_item)."""
    blocks, rest = divmod(n, BLOCK)
    full = blocks // chunks + (1 if chunk < blocks % chunks else 0)
    return full * BLOCK + (rest if rest and blocks % chunks == chunk else 0)


def default_threads() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@dataclass
class ShareChoice:
    """Whether one kernel runs faster shared between the threads or on the calling thread alone:
    an estimate of seconds per particle each way that follows a faster launch at once and a slower
    one by at most DRIFT (a thread that the machine took away for a moment must not decide; a
    cost that really grew, as the boundary integrals do when the liquid reaches a wall, is followed
    within a few launches). The first launch each way is not counted (it packs the arguments), and
    every EXPLORE_EVERY-th launch goes the other way, to see whether that has become faster."""

    seconds: dict[bool, float] = field(default_factory=dict)  # shared? -> estimated seconds per particle
    launches: dict[bool, int] = field(default_factory=lambda: {True: 0, False: 0})

    def shared(self) -> bool:
        for way in (True, False):  # each way tried twice (its first launch is not timed)
            if self.launches[way] < 2:
                return way
        best = self.seconds[True] <= self.seconds[False]
        total = self.launches[True] + self.launches[False]
        return (not best) if total % EXPLORE_EVERY == 0 else best

    def learn(self, shared: bool, seconds_per_particle: float) -> None:
        self.launches[shared] += 1
        if self.launches[shared] == 1:
            return
        old = self.seconds.get(shared)
        self.seconds[shared] = seconds_per_particle if old is None else min(seconds_per_particle, old * (1.0 + DRIFT))


class Launcher:
    """Launches per-particle kernels over [0, n) as `chunks(n)` interleaved shares."""

    def __init__(self, device: str, threads: int) -> None:
        self.device = device
        self.threads = threads if device == "cpu" else 1
        self.rows = self.threads * -(-ROWS // self.threads) if device == "cpu" else 1  # rows of every sum
        self.pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="meniscus") if self.threads > 1 else None
        self.recorded: dict[tuple, tuple[wp.Launch, list]] = {}
        self.reuse = True  # False packs every launch afresh (benchmarks/bench_recorded_launches.py)
        self.serial = False  # True while a graph is captured (meniscus.graphs): one launch per kernel
        self.choices: dict[wp.Kernel, ShareChoice] = {}
        self.choose = True  # False shares every launch that can be shared (benchmarks/bench_share_choice.py)

    def chunks(self, n: int) -> int:
        """How many ranges n particles are split into: at most one per thread and at least
        MIN_PARTICLES_PER_CHUNK each, and a divisor of `rows` (chunk_row)."""
        parts = max(1, min(self.threads, n // MIN_PARTICLES_PER_CHUNK))
        while self.rows % parts:
            parts -= 1
        return parts

    def __call__(self, kernel: wp.Kernel, n: int, args: list, light: bool = False) -> None:
        """Launch over n particles: `light` kernels (a few ns per particle) as one chunk always, as a
        thread hand-off costs more than they do; the others shared between the threads or not,
        whichever their ShareChoice has found faster (the same bits either way)."""
        parts = 1 if light or self.serial else self.chunks(n)
        if parts == 1:
            self._command(kernel, n, args, 1, 0).launch()
            return
        choice = self.choices.setdefault(kernel, ShareChoice())
        shared = choice.shared() or not self.choose
        t0 = time.perf_counter()
        if shared:
            self._shared(kernel, n, args, parts)
        else:
            self._command(kernel, n, args, 1, 0).launch()
        choice.learn(shared, (time.perf_counter() - t0) / n)

    def _shared(self, kernel: wp.Kernel, n: int, args: list, parts: int) -> None:
        commands = [self._command(kernel, chunk_size(n, c, parts), args, parts, c) for c in range(parts)]
        futures = [self.pool.submit(cmd.launch) for cmd in commands[1:]]
        commands[0].launch()  # chunk 0 on the calling thread
        for f in futures:
            f.result()  # re-raises a launch error in the caller

    def forget(self) -> None:
        """Drop the recorded launches (the particle count changed: they would not be used again)."""
        self.recorded.clear()

    def single(self, kernel: wp.Kernel, args: list) -> None:
        """Launch a one-thread kernel (decisions and sums), recorded like the others."""
        self._command(kernel, 1, args, None, None).launch()

    def _command(self, kernel: wp.Kernel, dim: int, args: list, chunks: int | None, chunk: int | None) -> wp.Launch:
        """A recorded launch, packed once: a step repeats the same launches, and packing the
        arguments costs more than a light kernel (60-120 us). Arguments are taken as they are when
        first seen: arrays and structs by identity (kept alive here), numbers by value, so a struct
        must not be changed once it has been launched with."""
        key = (kernel, dim, chunks, chunk, tuple(a if isinstance(a, (int, float)) else id(a) for a in args))
        entry = self.recorded.get(key) if self.reuse else None
        if entry is None:
            full = list(args) if chunks is None else [*args, chunks, chunk]
            cmd = wp.launch(kernel, dim, full, device=self.device, record_cmd=True)
            if not self.reuse:
                return cmd
            entry = self.recorded[key] = (cmd, list(args))
        return entry[0]
