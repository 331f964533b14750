"""A step's device work captured once as a Warp graph and replayed (CUDA graphs; Warp's CPU graphs too).

Why: a step is 50-400 launches (a few per descent iteration, up to `solver.max_iterations`). On
CUDA each eager launch costs the host several microseconds, more than a small scene's kernel
takes, and the descent's early exit would need the host to read a flag. Captured, the step is one
graph launch and the descent's loop and exit are conditional nodes (Warp's capture_while and
capture_if, CUDA 12.4+), so the host never waits inside a step.

A graph replays the launches of the step it was captured from, with the same arguments, so it is
kept per `key`: the particle count and whatever host state decides which launches a step makes.
The first step with a new key runs eagerly (any allocation a launch needs, such as the sort's scratch,
happens then, never inside a capture); the next one is captured and every later one replays it.
If a capture fails (an older driver without conditional nodes, an operation Warp cannot record),
graphs are switched off with one warning and the step runs eagerly, as with `simulation.graph =
"off"`. On the CPU a graph runs on one thread (its launches are replayed in order), so "auto"
captures there only where the launches would run on one thread anyway (one thread, or too few
particles to share out: meniscus.parallel), saving Python's part of each launch (droplet on one
thread 1.02-1.075x, BENCHMARKS.md); "on" captures on the CPU whatever the threads, which is how the
tests check that a replayed step gives the same bits as an eager one.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import warp as wp

from meniscus.parallel import Launcher


class StepGraphs:
    """Captured steps by key, for one device."""

    def __init__(self, launch: Launcher, mode: str) -> None:
        self.launch = launch
        self.mode = mode
        self.failure: str | None = None  # why the capture failed, once it has
        self.graphs: dict[tuple, wp.Graph] = {}
        self.seen: tuple | None = None  # the key of the last eager step
        self.captures = 0
        self.replays = 0

    def clear(self) -> None:
        """Forget every graph (the particle count changed: their launches cover the old one)."""
        self.graphs.clear()
        self.seen = None

    def enabled(self, particles: int) -> bool:
        """Whether steps over this many particles are captured."""
        if self.failure is not None or self.mode == "off":
            return False
        return self.mode == "on" or self.launch.device != "cpu" or self.launch.chunks(particles) == 1

    def run(self, key: tuple, body: Callable[[], None], undo: Callable[[], None], allowed: bool = True) -> None:
        """Run `body` (the step's device work) for `key`, whose first entry is the particle count:
        replayed from its graph, captured now and launched, or eagerly. `undo` resets the host state
        a failed capture may have left half-changed."""
        use = allowed and self.enabled(key[0])
        graph = self.graphs.get(key) if use else None
        if graph is not None:
            wp.capture_launch(graph)
            self.replays += 1
            return
        if use and self.seen == key and self._capture_and_launch(key, body, undo):
            return
        self.seen = key
        body()

    def _capture_and_launch(self, key: tuple, body: Callable[[], None], undo: Callable[[], None]) -> bool:
        """Capture the step and launch it (a CUDA graph is instantiated at its first launch, where
        it can still fail); False, with graphs off from now on, if either fails."""
        self.launch.serial = True  # one launch per kernel, from this thread: what a capture records
        try:
            with wp.ScopedCapture(device=self.launch.device, force_module_load=False) as capture:
                body()
            wp.capture_launch(capture.graph)
        except Exception as error:  # noqa: BLE001 - any failure leaves the eager path, which always works
            self.failure = f"{type(error).__name__}: {error}"
            self.graphs.clear()
            undo()
            warnings.warn(f"simulation.graph: capturing a step failed ({self.failure}); stepping without graphs",
                          RuntimeWarning, stacklevel=4)
            return False
        finally:
            self.launch.serial = False
        self.graphs[key] = capture.graph
        self.captures += 1
        self.replays += 1
        return True

    def report(self) -> dict:
        """For summary.json: how the steps ran."""
        return {"mode": self.mode, "captures": self.captures, "replays": self.replays, "failure": self.failure}
