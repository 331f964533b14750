"""A step's device work captured once as a Warp graph and replayed (CUDA graphs; Warp's CPU graphs too).

Why: a step is 50-400 launches (a few per descent iteration, up to `solver.max_iterations`). On
CUDA each eager launch costs the host several microseconds, more than a small scene's kernel
takes, and the descent's early exit would need the host to read a flag. Captured, the step is one
graph launch and the descent's loop and exit are conditional nodes (Warp's capture_while and
capture_if, CUDA 12.4+), so the host never waits inside a step.

A graph replays the launches of the step it was captured from, with the same arguments, so it is
kept per `key`: the particle count and whatever host state decides which launches a step makes.
The first step with a new key runs eagerly (any allocation a launch needs, such as the sort's scratch,
happens then, never inside a capture); the next one is captured and every later one replays it
(where the CPU shares launches between threads, after more eager steps: StepGraphs).
If a capture fails (an older driver without conditional nodes, an operation Warp cannot record),
graphs are switched off with one warning and the step runs eagerly, as with `simulation.graph =
"off"`.

On the CPU Warp replays a graph's launches in order, in native code, on the calling thread. A
launch shared between threads (meniscus.backend.parallel) is captured as the caller's share between two
native kernels: one gives each helper its share (`parallel.give`), the other, after the caller's
own, waits for it, or runs it if the helper has not taken it (`parallel.finish`). So a replayed
step shares its launches as an eager one does, with none of Python's cost per launch (about 1.2 ms
of a droplet step: 1.10-1.16x on 2 threads, BENCHMARKS.md), and gives the same bits. "auto" and
"on" both capture, on every device.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import warp as wp

from meniscus.backend.parallel import Launcher


EAGER_STEPS_SHARED = 3  # eager steps with a key before its capture where launches are shared out
REPLAYS_SHARED = 240  # replays of such a graph before it is captured anew


@dataclass
class Captured:
    graph: wp.Graph
    shares: list  # the helpers' shares it calls by address (meniscus.backend.parallel.DirectCall), kept alive
    replays: int = 0


class StepGraphs:
    """Captured steps by key, for one device.

    Where the CPU's launches are shared between threads, each kernel's choice of sharing it or not
    (meniscus.backend.parallel.ShareChoice) is fixed in the graph, so a key is captured after
    EAGER_STEPS_SHARED eager steps, in which every kernel has been timed both ways, and captured
    again after REPLAYS_SHARED replays, with eager steps between, so the choices follow costs that
    change as the liquid moves (the boundary integrals when it reaches a wall)."""

    def __init__(self, launch: Launcher, mode: str) -> None:
        self.launch = launch
        self.mode = mode
        self.failure: str | None = None  # why the capture failed, once it has
        self.graphs: dict[tuple, Captured] = {}
        self.streak: tuple[tuple | None, int] = (None, 0)  # the key of the last eager steps, and how many
        self.eager_steps = EAGER_STEPS_SHARED if launch.crew is not None else 1
        self.captures = 0
        self.replays = 0

    def clear(self) -> None:
        """Forget every graph (the particle count changed: their launches cover the old one)."""
        self.graphs.clear()
        self.streak = (None, 0)

    def enabled(self) -> bool:
        """Whether steps are captured."""
        return self.failure is None and self.mode != "off"

    def run(self, key: tuple, body: Callable[[], None], undo: Callable[[], None]) -> None:
        """Run `body` (the step's device work) for `key`, whose first entry is the particle count:
        replayed from its graph, captured now and launched, or eagerly. `undo` resets the host state
        a failed capture may have left half-changed."""
        use = self.enabled()
        captured = self.graphs.get(key) if use else None
        if captured is not None and self.launch.crew is not None and captured.replays >= REPLAYS_SHARED:
            del self.graphs[key]  # eager steps again, then a capture with the choices they learn
            captured = None
        if captured is not None:
            if self.launch.crew is not None:
                self.launch.crew.rouse()
            wp.capture_launch(captured.graph)
            captured.replays += 1
            self.replays += 1
            return
        seen, count = self.streak
        count = count + 1 if seen == key else 1
        if use and count > self.eager_steps and self._capture_and_launch(key, body, undo):
            self.streak = (None, 0)
            return
        self.streak = (key, count)
        body()

    def _capture_and_launch(self, key: tuple, body: Callable[[], None], undo: Callable[[], None]) -> bool:
        """Capture the step and launch it (a CUDA graph is instantiated at its first launch, where
        it can still fail); False, with graphs off from now on, if either fails."""
        self.launch.serial = True  # Warp's launches from this thread: what a capture records
        self.launch.captured_shares = []
        started = False
        try:
            with wp.ScopedCapture(device=self.launch.device, force_module_load=False) as capture:
                started = True
                body()
            if self.launch.crew is not None:
                self.launch.crew.rouse()
            wp.capture_launch(capture.graph)
        except Exception as error:  # noqa: BLE001 - any failure leaves the eager path, which always works
            self.failure = f"{type(error).__name__}: {error}"
            self.graphs.clear()
            if started:  # the step's host state may be half-changed
                undo()
            warnings.warn(f"simulation.graph: capturing a step failed ({self.failure}); stepping without graphs",
                          RuntimeWarning, stacklevel=4)
            return False
        finally:
            self.launch.serial = False
        self.graphs[key] = Captured(capture.graph, self.launch.captured_shares, 1)
        self.captures += 1
        self.replays += 1
        return True

    def report(self) -> dict:
        """For summary.json: how the steps ran."""
        return {"mode": self.mode, "captures": self.captures, "replays": self.replays, "failure": self.failure}
