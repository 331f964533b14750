"""Per-particle kernels on every CPU core, from the same kernels that run on CUDA.

Warp runs a CPU launch on one thread; launches from several threads run at once (measured:
1.84-2.1x on 2 cores for the droplet's density pass, shares handed over natively, `Crew`).
The particles are dealt to `chunks` launches in blocks of BLOCK, round-robin, so that each chunk
gets a share of every region of the fluid (particles are seeded in order, e.g. a sphere from its
centre outwards, and cost differs between the inside, the surface and the walls). Every
per-particle kernel takes two last parameters, `chunks` and `chunk`, and finds its particle with
`chunk_item`. Floating-point sums that many particles add to (the objective, the descent's sums,
and the pair passes' per-particle sums: each pair is listed once and adds to both of its
particles, meniscus.objective.pair_sums) are kept in `rows` rows, one per block modulo `rows` (`chunk_row`), and added up
in a fixed order by the kernel that reads them. The number of chunks always divides `rows`, so
each row is written by one thread only, in the order of its blocks, whatever the number of
chunks: runs on 1, 2 and 4 threads (any count dividing ROWS) give the same bits, and never depend
on thread timing. On CUDA there is one chunk and one row.

Handing a share to a thread that sleeps on a lock and waiting for it costs 100-130 us on a 2-core
virtual machine (measured with a kernel that touches every particle): the operating system takes that long to wake
a thread. A helper that spins in Python's world still pays for Python's lock: it must take the lock
to launch its share and again to report it done, 80-100 us a shared launch measured. So the helper
threads (`Crew`) never touch Python while they work: each waits in a native loop, without the lock,
for the caller to publish a share (a kernel's compiled entry point and its packed arguments,
`DirectCall`), calls it, and reports it done; the caller waits for it the same way. A shared
launch then costs about 17 us, against 3 us for one on the calling thread alone. A helper sleeps after
about a millisecond without work. Even so a hand-off costs more than a cheap kernel over a few
thousand particles takes on one thread, so each kernel's launches are timed, shared and unshared
(`ShareChoice`), and the faster way is taken; the bits are the same either way, as above. Where
there are more threads than cores, nothing spins (a spinning thread would take a core from one
with work). A captured step (meniscus.backend.graphs) hands out its shares from native kernels
(`give`, `finish`), with the choices ShareChoice had made when it was captured.
"""

from __future__ import annotations

import ctypes
import os
import threading
import time
import warnings
import weakref
from dataclasses import dataclass, field

import warp as wp

MIN_PARTICLES_PER_CHUNK = 256  # below this a thread costs more than it saves
BLOCK = 64  # particles dealt at a time (whole cache lines per thread: no false sharing)
ROW_WIDTH = 16  # float64 slots per row of a per-chunk sum: two cache lines, never shared by two threads
ROWS = 4  # rows of the floating-point sums on the CPU (more where more threads run, a multiple of their count)
EXPLORE_EVERY = 64  # launches of a kernel between two tries of the way it is not launched now
SPIN_SECONDS = 0.001  # how long a waiting helper spins before it sleeps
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


# The native side of the helpers. Per helper w, 16 int64 slots of `Crew.flags` (two cache lines):
# the caller writes the share (FN, BOUNDS, ARGS: its entry point and arguments, DirectCall) and
# NEXT, then publishes NEXT as GIVEN with a release store. Whoever takes share g first moves
# CLAIMED from g - 1 to g (a compare-and-swap), runs it and stores DONE: the helper, spinning on
# GIVEN, or, in a replayed graph, the caller once its own share is done (`finish_share`), so a
# helper that sleeps or was descheduled never holds a step up. CLAIMED and DONE sit on the second
# line, so the caller's spin on DONE never fights over the line the caller writes. TARGET is what
# the caller's own wait spins for. The snippets are for the CPU (GCC/Clang atomics): compiled for
# CUDA, where nothing launches them, their bodies are empty.
GIVEN, FN, BOUNDS, ARGS, STOP, TARGET, NEXT, DONE, CLAIMED, SPINNING = 0, 1, 2, 3, 4, 5, 6, 8, 9, 10

_PAUSE = """
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#elif defined(__aarch64__)
        __asm__ __volatile__("yield");
#endif
"""


_SLOTS = {"GIVEN": GIVEN, "FN": FN, "BOUNDS": BOUNDS, "ARGS": ARGS, "STOP": STOP, "TARGET": TARGET, "NEXT": NEXT,
          "DONE": DONE, "CLAIMED": CLAIMED, "SPINNING": SPINNING,
          "PAUSE": _PAUSE}


@wp.func_native("""
#if !defined(__CUDA_ARCH__)
long long* t = (long long*)(flags.data) + base;
long long seen = __atomic_load_n(&t[%(DONE)d], __ATOMIC_RELAXED);
int idle = 0;
__atomic_store_n(&t[%(SPINNING)d], 1, __ATOMIC_RELAXED);
for (;;) {
    const long long g = __atomic_load_n(&t[%(GIVEN)d], __ATOMIC_ACQUIRE);
    if (g > seen) {
        if (t[%(STOP)d] != 0) break;
        long long expected = g - 1;
        if (__atomic_compare_exchange_n(&t[%(CLAIMED)d], &expected, g, false, __ATOMIC_ACQ_REL, __ATOMIC_ACQUIRE)) {
            ((void (*)(void*, void*))t[%(FN)d])((void*)t[%(BOUNDS)d], (void*)t[%(ARGS)d]);
            __atomic_store_n(&t[%(DONE)d], g, __ATOMIC_RELEASE);
        }
        seen = g;
        idle = 0;
    } else if (idle >= turns) {
        break;
    } else {%(PAUSE)s
        idle += 1;
    }
}
__atomic_store_n(&t[%(SPINNING)d], 0, __ATOMIC_RELEASE);
#endif
""" % _SLOTS)
def run_shares(flags: wp.array(dtype=wp.int64), base: int, turns: int):
    """A helper's loop: claim and call each share published in its slots (unless the caller took it
    first), until `turns` turns pass without one (with 0: the shares already published); SPINNING
    is 1 while it runs."""
    ...


@wp.func_native("""
#if !defined(__CUDA_ARCH__)
long long* t = (long long*)(flags.data) + base;
__atomic_store_n(&t[%(GIVEN)d], t[%(NEXT)d], __ATOMIC_RELEASE);
#endif
""" % _SLOTS)
def publish_share(flags: wp.array(dtype=wp.int64), base: int):
    """GIVEN = NEXT, ordered after the caller's writes of the share's slots."""
    ...


@wp.func_native("""
#if !defined(__CUDA_ARCH__)
long long* t = (long long*)(flags.data) + base;
for (int k = 0; k < turns; ++k) {
    if (__atomic_load_n(&t[%(DONE)d], __ATOMIC_ACQUIRE) >= t[%(TARGET)d]) return;%(PAUSE)s
}
#endif
""" % _SLOTS)
def await_done(flags: wp.array(dtype=wp.int64), base: int, turns: int):
    """Spin until DONE reaches TARGET, for at most `turns` turns."""
    ...


@wp.func_native("""
#if !defined(__CUDA_ARCH__)
long long* t = (long long*)(flags.data) + base;
t[%(FN)d] = fn;
t[%(BOUNDS)d] = bounds;
t[%(ARGS)d] = args;
__atomic_store_n(&t[%(GIVEN)d], t[%(GIVEN)d] + 1, __ATOMIC_RELEASE);
#endif
""" % _SLOTS)
def give_share(flags: wp.array(dtype=wp.int64), base: int, fn: wp.int64, bounds: wp.int64, args: wp.int64):
    """Publish the share (fn, bounds, args) as the next one, all in native code (a replayed graph)."""
    ...


@wp.func_native("""
#if !defined(__CUDA_ARCH__)
long long* t = (long long*)(flags.data) + base;
const long long g = t[%(GIVEN)d];
long long expected = g - 1;
if (__atomic_compare_exchange_n(&t[%(CLAIMED)d], &expected, g, false, __ATOMIC_ACQ_REL, __ATOMIC_ACQUIRE)) {
    ((void (*)(void*, void*))t[%(FN)d])((void*)t[%(BOUNDS)d], (void*)t[%(ARGS)d]);
    __atomic_store_n(&t[%(DONE)d], g, __ATOMIC_RELEASE);
    return;
}
while (__atomic_load_n(&t[%(DONE)d], __ATOMIC_ACQUIRE) < g) {%(PAUSE)s
}
#endif
""" % _SLOTS)
def finish_share(flags: wp.array(dtype=wp.int64), base: int):
    """The latest share given: run it here if the helper has not claimed it, else wait until it is done."""
    ...


@wp.kernel
def give(flags: wp.array(dtype=wp.int64), base: int, fn: wp.int64, bounds: wp.int64, args: wp.int64):
    give_share(flags, base, fn, bounds, args)


@wp.kernel
def finish(flags: wp.array(dtype=wp.int64), base: int):
    finish_share(flags, base)


@wp.kernel
def serve(flags: wp.array(dtype=wp.int64), base: int, turns: int):
    run_shares(flags, base, turns)


@wp.kernel
def publish(flags: wp.array(dtype=wp.int64), base: int):
    publish_share(flags, base)


@wp.kernel
def wait_done(flags: wp.array(dtype=wp.int64), base: int, turns: int):
    await_done(flags, base, turns)


# Warp versions whose CPU kernels are entered as f(launch bounds*, argument struct*), the struct
# laid out as the recorded launch's parameters (Warp's own invoke does the same): DirectCall
# relies on it. pyproject.toml requires one; with another, the CPU runs on one thread.
DIRECT_CALL_VERSIONS = ((1, 20),)
_ENTRY = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)  # ctypes drops Python's lock during the call


def direct_calls_supported() -> bool:
    return tuple(int(v) for v in wp.config.version.split(".")[:2]) in DIRECT_CALL_VERSIONS


class DirectCall:
    """A recorded CPU launch called at its compiled entry point with arguments packed once: Warp's
    replay packs them afresh each time (about 6 us of Python a launch), and a helper's native loop
    can call it with no Python at all (`Crew`)."""

    def __init__(self, cmd: wp.Launch) -> None:
        fields = [(arg.label, type(value)) for arg, value in zip(cmd.kernel.adj.args, cmd.params[1:])]
        self.args = type("Arguments", (ctypes.Structure,), {"_fields_": fields})()
        for (name, _), value in zip(fields, cmd.params[1:]):
            setattr(self.args, name, value)
        self.cmd = cmd  # keeps the module and the bounds alive
        self.address = ctypes.cast(cmd.hooks.forward, ctypes.c_void_p).value
        self.bounds_address = ctypes.addressof(cmd.params[0])
        self.args_address = ctypes.addressof(self.args)
        self._entry = _ENTRY(self.address)

    def launch(self) -> None:
        self._entry(self.bounds_address, self.args_address)


def _direct(kernel: wp.Kernel, args: list) -> DirectCall:
    return DirectCall(wp.launch(kernel, 1, args, device="cpu", record_cmd=True))


class Crew:
    """Helper threads 1..count-1, each running the shares handed to it. A helper waits in a native
    loop (`serve`), without Python's lock, for the caller to publish a share in its slots, calls
    the share's entry point (DirectCall) and reports it done, all without Python; a hand-off then
    costs what two cores take to see each other's stores. After spinning `seconds` with nothing to
    do it returns to Python and sleeps until the next share (with 0, at once: where there are more
    threads than cores, nothing may spin). The caller waits for a share the same way."""

    def __init__(self, count: int, seconds: float) -> None:
        self.flags = wp.zeros(16 * count, dtype=wp.int64, device="cpu")
        self.view = self.flags.numpy()  # the same memory, written by the caller, read by the native loops
        self.given = [0] * count
        self.asleep = [False] * count
        self.wake = threading.Condition()
        self.stopped = False
        self.turns = self._turns_per_second() * seconds if seconds > 0.0 else 0
        self.turns = int(min(self.turns, 2**31 - 1))
        self.publish = {w: _direct(publish, [self.flags, 16 * w]) for w in range(1, count)}
        self.waits = {w: _direct(wait_done, [self.flags, 16 * w, self.turns]) for w in range(1, count)}
        self.helpers = [threading.Thread(target=self._serve, args=(w, _direct(serve, [self.flags, 16 * w, self.turns])),
                                         daemon=True, name=f"meniscus-{w}") for w in range(1, count)]
        for helper in self.helpers:
            helper.start()

    def _turns_per_second(self) -> float:
        """How many turns of the waiting loop take a second here (slot row 0 is the caller's, free)."""
        self.view[TARGET] = 2**62
        probe = _direct(wait_done, [self.flags, 0, 200_000])
        probe.launch()
        t0 = time.perf_counter()
        probe.launch()
        return 200_000 / max(time.perf_counter() - t0, 1e-6)

    def hand(self, w: int, share: DirectCall) -> bool:
        """Give helper w a share to run now; False if the helper was not spinning (waking it costs
        more than most shares take: ShareChoice must not learn from that launch)."""
        base = 16 * w
        awake = bool(self.view[base + SPINNING])
        self.view[base + FN] = share.address
        self.view[base + BOUNDS] = share.bounds_address
        self.view[base + ARGS] = share.args_address
        self.given[w] = int(self.view[base + GIVEN]) + 1  # a replayed graph gives shares too
        self.view[base + NEXT] = self.given[w]
        self.publish[w].launch()
        if self.asleep[w]:
            with self.wake:
                self.wake.notify_all()
        return awake

    def rouse(self) -> None:
        """Wake the helpers that sleep, before a replayed graph gives them shares (one that is not
        yet awake when its share comes leaves it to the caller: `finish_share`)."""
        if any(self.asleep):
            with self.wake:
                self.wake.notify_all()

    def record_give(self, w: int, share: DirectCall) -> None:
        """In a graph capture: give helper w the share."""
        wp.launch(give, 1, [self.flags, 16 * w, share.address, share.bounds_address, share.args_address], device="cpu")

    def record_finish(self, w: int) -> None:
        """In a graph capture, after the caller's own share: finish helper w's."""
        wp.launch(finish, 1, [self.flags, 16 * w], device="cpu")

    def wait(self, w: int) -> None:
        """Wait until helper w has run its share."""
        done = 16 * w + DONE
        if self.turns:
            self.view[16 * w + TARGET] = self.given[w]
            while self.view[done] < self.given[w]:
                self.waits[w].launch()
        else:
            with self.wake:
                while self.view[done] < self.given[w]:
                    self.wake.wait()

    def stop(self) -> None:
        """End the helpers (when their launcher is collected)."""
        self.stopped = True
        for w in self.publish:
            self.view[16 * w + STOP] = 1
            self.given[w] = int(self.view[16 * w + GIVEN]) + 1
            self.view[16 * w + NEXT] = self.given[w]
            self.publish[w].launch()
        with self.wake:
            self.wake.notify_all()

    def _serve(self, w: int, serve_w: DirectCall) -> None:
        view, given, done = self.view, 16 * w + GIVEN, 16 * w + DONE
        while True:
            serve_w.launch()  # returns after `turns` turns without a share, or at the stop
            with self.wake:
                self.wake.notify_all()  # a caller that waits by sleeping
                self.asleep[w] = True
                while view[given] <= view[done] and not self.stopped:
                    self.wake.wait()
                self.asleep[w] = False
            if self.stopped:
                return


@dataclass
class ShareChoice:
    """Whether one kernel runs faster shared between the threads or on the calling thread alone:
    an estimate of seconds per particle each way that follows a faster launch at once and a slower
    one by at most DRIFT (a thread that the machine took away for a moment must not decide; a
    cost that really grew, as the boundary integrals do when the liquid reaches a wall, is followed
    within a few launches). The first launch each way is not counted (it packs the arguments), nor
    is a shared launch that had to wake a helper (Launcher._shared), and every EXPLORE_EVERY-th
    launch goes the other way, to see whether that has become faster."""

    seconds: dict[bool, float] = field(default_factory=dict)  # shared? -> estimated seconds per particle
    launches: dict[bool, int] = field(default_factory=lambda: {True: 0, False: 0})

    def shared(self) -> bool:
        for way in (True, False):  # each way tried twice (its first launch is not timed)
            if self.launches[way] < 2:
                return way
        best = self.seconds[True] <= self.seconds[False]
        total = self.launches[True] + self.launches[False]
        return (not best) if total % EXPLORE_EVERY == 0 else best

    def preferred(self) -> bool:
        """The faster way as far as known, without exploring (shared until both ways are timed)."""
        if len(self.seconds) < 2:
            return True
        return self.seconds[True] <= self.seconds[False]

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
        self.direct = device == "cpu" and direct_calls_supported()
        self.threads = threads if device == "cpu" else 1
        if self.threads > 1 and not self.direct:
            warnings.warn(f"simulation.threads: helper threads need warp-lang {' or '.join('%d.%d' % v for v in DIRECT_CALL_VERSIONS)} "
                          f"(found {wp.config.version}); running on one thread", RuntimeWarning, stacklevel=2)
            self.threads = 1
        self.rows = self.threads * -(-ROWS // self.threads) if device == "cpu" else 1  # rows of every sum
        self.crew: Crew | None = None
        if self.threads > 1:  # more threads than cores: no spinning
            self.crew = Crew(self.threads, SPIN_SECONDS if self.threads <= default_threads() else 0.0)
            weakref.finalize(self, self.crew.stop)  # the helpers end with the launcher
        self.recorded: dict[tuple, tuple[wp.Launch | DirectCall, list]] = {}
        self.serial = False  # True while a graph is captured (meniscus.backend.graphs): Warp's launches, recorded
        self.captured_shares: list[DirectCall] = []  # the helpers' shares of the graph being captured
        self.choices: dict[tuple[wp.Kernel, str], ShareChoice] = {}

    def chunks(self, n: int) -> int:
        """How many ranges n particles are split into: at most one per thread and at least
        MIN_PARTICLES_PER_CHUNK each, and a divisor of `rows` (chunk_row)."""
        parts = max(1, min(self.threads, n // MIN_PARTICLES_PER_CHUNK))
        while self.rows % parts:
            parts -= 1
        return parts

    def __call__(self, kernel: wp.Kernel, n: int, args: list, light: bool = False, role: str = "") -> None:
        """Launch over n particles: `light` kernels (a few ns per particle) as one chunk always, as a
        thread hand-off costs more than they do; the others shared between the threads or not,
        whichever their ShareChoice has found faster (the same bits either way). A kernel whose
        cost per particle differs by call site names the `role` of each, which learns its own choice."""
        parts = 1 if light or (self.serial and self.crew is None) else self.chunks(n)
        if parts == 1:
            self._command(kernel, n, args, 1, 0).launch()
            return
        choice = self.choices.setdefault((kernel, role), ShareChoice())
        if self.serial:  # captured as a graph: the way found faster so far, recorded
            if choice.preferred():
                self._record_shared(kernel, n, args, parts)
            else:
                self._command(kernel, n, args, 1, 0).launch()
            return
        shared = choice.shared()
        t0 = time.perf_counter()
        typical = True
        if shared:
            typical = self._shared(kernel, n, args, parts)
        else:
            self._command(kernel, n, args, 1, 0).launch()
        if typical:
            choice.learn(shared, (time.perf_counter() - t0) / n)

    def _shared(self, kernel: wp.Kernel, n: int, args: list, parts: int) -> bool:
        """Shared out; False if a helper that waits by spinning had to be woken first (untypical:
        it spins again for the launches that follow)."""
        commands = [self._command(kernel, chunk_size(n, c, parts), args, parts, c) for c in range(parts)]
        awake = all([self.crew.hand(c, commands[c]) for c in range(1, parts)])  # a list: every share handed
        commands[0].launch()  # chunk 0 on the calling thread
        for c in range(1, parts):
            self.crew.wait(c)
        return awake or not self.crew.turns

    def _record_shared(self, kernel: wp.Kernel, n: int, args: list, parts: int) -> None:
        """A shared launch in a graph capture: the helpers' shares given and finished by native
        kernels around the caller's own, so that a replay shares it without Python."""
        shares = [self._recorded(kernel, chunk_size(n, c, parts), args, parts, c) for c in range(1, parts)]
        self.captured_shares.extend(shares)  # the graph calls them by address: kept with it (meniscus.backend.graphs)
        for c, share in enumerate(shares, start=1):
            self.crew.record_give(c, share)
        self._command(kernel, chunk_size(n, 0, parts), args, parts, 0).launch()
        for c in range(1, parts):
            self.crew.record_finish(c)

    def forget(self) -> None:
        """Drop the recorded launches (the particle count changed: they would not be used again)."""
        self.recorded.clear()

    def single(self, kernel: wp.Kernel, args: list) -> None:
        """Launch a one-thread kernel (decisions and sums), recorded like the others."""
        self._command(kernel, 1, args, None, None).launch()

    def _command(self, kernel: wp.Kernel, dim: int, args: list, chunks: int | None,
                 chunk: int | None) -> wp.Launch | DirectCall:
        """A recorded launch, packed once: a step repeats the same launches, and packing the
        arguments costs more than a light kernel (60-120 us). On the CPU it is called directly
        (DirectCall), except while a graph is captured, which records Warp's own launches.
        Arguments are taken as they are when first seen: arrays and structs by identity (kept alive
        here), numbers by value, so a struct must not be changed once it has been launched with."""
        entry = self._recorded(kernel, dim, args, chunks, chunk)
        if self.serial and isinstance(entry, DirectCall):
            return entry.cmd
        return entry

    def _recorded(self, kernel: wp.Kernel, dim: int, args: list, chunks: int | None,
                  chunk: int | None) -> wp.Launch | DirectCall:
        key = (kernel, dim, chunks, chunk, tuple(a if isinstance(a, (int, float)) else id(a) for a in args))
        entry = self.recorded.get(key)
        if entry is None:
            full = list(args) if chunks is None else [*args, chunks, chunk]
            cmd = wp.launch(kernel, dim, full, device=self.device, record_cmd=True)
            entry = (DirectCall(cmd) if self.direct else cmd, list(args))
            self.recorded[key] = entry
        return entry[0]
