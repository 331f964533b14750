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

Handing a share to a thread that sleeps on a lock and waiting for it costs 100-130 us on a 2-core
virtual machine (benchmarks/bench_thread_handoff.py): the operating system takes that long to wake
a thread. So the helper threads (`Crew`) wait by spinning inside a Warp kernel (which runs without
Python's lock) on a flag that the caller sets, for about a millisecond before they sleep, and the
caller waits for them the same way; a share then costs tens of microseconds. Even so it costs more
than a cheap kernel over a few thousand particles takes on one thread, so each kernel's launches are
timed, shared and unshared (`ShareChoice`), and the faster way is taken; the bits are the same
either way, as above. Where there are more threads than cores, nothing spins (a spinning thread
would take a core from one with work).
"""

from __future__ import annotations

import os
import threading
import time
import weakref
from dataclasses import dataclass, field

import warp as wp

MIN_PARTICLES_PER_CHUNK = 256  # below this a thread costs more than it saves
BLOCK = 64  # particles dealt at a time (whole cache lines per thread: no false sharing)
ROW_WIDTH = 16  # float64 slots per row of a per-chunk sum: two cache lines, never shared by two threads
ROWS = 4  # rows of the floating-point sums on the CPU (more where more threads run, a multiple of their count)
EXPLORE_EVERY = 64  # launches of a kernel between two tries of the way it is not launched now
SPIN = 4_000_000  # turns of wait_for's loop (a millisecond or so) before a waiting helper sleeps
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


@wp.func
def slot_total(sums: wp.array2d(dtype=wp.float64), slot: int) -> wp.float64:
    """A sum kept per chunk (one row per block modulo the rows, chunk_row), added up in a fixed order."""
    t = wp.float64(0.0)
    for r in range(sums.shape[0]):
        t += sums[r, slot]
    return t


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


@wp.kernel
def wait_for(flags: wp.array(dtype=wp.int32), watch: int, target_at: int, report_to: int, report_from: int,
             turns: int, scratch_at: int):
    """Spin until flags[watch] reaches flags[target_at], for at most `turns` turns; first, when
    report_to >= 0, copy flags[report_from] there (a helper reporting its last share done from
    here, where it holds no Python lock that the caller would wait for). The store into `flags`
    each turn makes the compiler load flags[watch] again (the two may alias)."""
    if report_to >= 0:
        flags[report_to] = flags[report_from]
    target = flags[target_at]
    k = int(0)
    while k < turns:
        flags[scratch_at] = k
        if flags[watch] >= target:
            break
        k += 1


class Crew:
    """Helper threads 1..count-1, each launching the shares handed to it. Per helper w, 16 int32
    slots of `flags` (a cache line): the number of shares handed to it, the number it has finished,
    where its wait_for reads its target and its report, and scratch; the caller's waits use the
    slots of row 0. With `turns` to spin, a helper reports each share done from the wait_for that
    follows it, and the caller spins until it has; with none, both sleep on `wake`."""

    GIVEN, DONE, TARGET, REPORT, SCRATCH = 0, 1, 2, 3, 4

    def __init__(self, count: int, turns: int) -> None:
        self.flags = wp.zeros(16 * count, dtype=wp.int32, device="cpu")
        self.view = self.flags.numpy()  # the same memory: writes here are seen by the spinning kernels
        self.turns = turns  # of wait_for before sleeping; 0: sleep at once
        self.given = [0] * count
        self.tasks: list[wp.Launch | None] = [None] * count
        self.errors: list[BaseException | None] = [None] * count
        self.asleep = [False] * count
        self.wake = threading.Condition()
        self.stopped = False
        self.caller_waits = {w: wp.launch(wait_for, 1, [self.flags, self.slot(w, self.DONE), self.TARGET, -1, 0, turns,
                                                        self.SCRATCH], device="cpu", record_cmd=True)
                             for w in range(1, count)}
        for w in range(1, count):
            threading.Thread(target=self._serve, args=(w,), daemon=True, name=f"meniscus-{w}").start()

    def slot(self, w: int, what: int) -> int:
        return 16 * w + what

    def hand(self, w: int, task: wp.Launch) -> None:
        """Give helper w a share to launch now."""
        self.tasks[w] = task
        self.given[w] += 1
        self.view[self.slot(w, self.GIVEN)] = self.given[w]
        if self.asleep[w]:
            with self.wake:
                self.wake.notify_all()

    def wait(self, w: int) -> None:
        """Wait until helper w has launched its share; re-raises its launch's error."""
        done = self.slot(w, self.DONE)
        if self.turns:
            self.view[self.TARGET] = self.given[w]
            while self.view[done] < self.given[w]:
                self.caller_waits[w].launch()
        else:
            with self.wake:
                while self.view[done] < self.given[w]:
                    self.wake.wait()
        if self.errors[w] is not None:
            error, self.errors[w] = self.errors[w], None
            raise error

    def stop(self) -> None:
        """End the helpers (when their launcher is collected)."""
        self.stopped = True
        for w in range(1, len(self.tasks)):
            self.given[w] += 1
            self.view[self.slot(w, self.GIVEN)] = self.given[w]
        with self.wake:
            self.wake.notify_all()

    def _serve(self, w: int) -> None:
        view, given, done = self.view, self.slot(w, self.GIVEN), self.slot(w, self.DONE)
        wait = wp.launch(wait_for, 1, [self.flags, given, self.slot(w, self.TARGET), done, self.slot(w, self.REPORT),
                                       self.turns, self.slot(w, self.SCRATCH)], device="cpu", record_cmd=True)
        count = 0
        while True:
            view[self.slot(w, self.REPORT)] = count  # the next wait reports it, from outside Python's lock
            count += 1
            view[self.slot(w, self.TARGET)] = count
            wait.launch()
            if view[given] < count:  # spun out: sleep until a share comes
                with self.wake:
                    self.asleep[w] = True
                    while view[given] < count:
                        self.wake.wait()
                    self.asleep[w] = False
            if self.stopped:
                return
            try:
                self.tasks[w].launch()
            except BaseException as exc:  # handed back to the caller by wait()
                self.errors[w] = exc
            if not self.turns:
                with self.wake:
                    view[done] = count
                    self.wake.notify_all()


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
        self.crew: Crew | None = None
        self.spin(self.threads <= default_threads())  # more threads than cores: no spinning
        self.recorded: dict[tuple, tuple[wp.Launch, list]] = {}
        self.reuse = True  # False packs every launch afresh (benchmarks/bench_recorded_launches.py)
        self.serial = False  # True while a graph is captured (meniscus.graphs): one launch per kernel
        self.choices: dict[wp.Kernel, ShareChoice] = {}
        self.choose = True  # False shares every launch that can be shared (benchmarks/bench_share_choice.py)

    def spin(self, on: bool) -> None:
        """(Re)start the helper threads, waiting by spinning or by sleeping (benchmarks compare the two)."""
        if self.crew is not None:
            self.crew.stop()
        if self.threads > 1:
            self.crew = Crew(self.threads, SPIN if on else 0)
            weakref.finalize(self, self.crew.stop)  # the helpers end with the launcher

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
        for c in range(1, parts):
            self.crew.hand(c, commands[c])
        commands[0].launch()  # chunk 0 on the calling thread
        for c in range(1, parts):
            self.crew.wait(c)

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
