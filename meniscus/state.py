"""The State: everything a later step depends on that the Model does not fix.

Per particle: positions x, velocities v and the previous step's correction (x - x* of its
descent, where the next descent starts); the clock (time, frame) and the descent's statistics;
and the state held by the parts that act on it over a run, each registered as a `StatePart`:
emitter counters (meniscus.emitters), wetness of the solids (meniscus.wetness), boundary models
kept over steps (meniscus.objective), the quasi-Newton memory (meniscus.minimize) and the
neighbour lists' overflow count. The solids' poses follow from the time (meniscus.motion).
`to_dict` and `from_dict` are what a checkpoint holds (meniscus.io.checkpoint): a run continued
from one repeats the original's steps bit for bit.

Arrays are allocated once for `capacity` particles; [0, count) are live.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import warp as wp


class StatePart(Protocol):
    """A part of a run that keeps state over steps."""

    def state_dict(self, n: int) -> dict[str, np.ndarray]:
        """Its state with n live particles, under keys no other part uses."""

    def load_state_dict(self, state: dict[str, np.ndarray], n: int) -> None:
        """Back to what `state_dict` gave (keys it does not find: as at the start of a run)."""


class State:
    """The device arrays of the particles and the clock; `parts` add their own state."""

    BASE = ("x", "v", "correction", "time", "frame", "stats")

    def __init__(self, x: np.ndarray, v: np.ndarray, capacity: int, stat_slots: int, device: str) -> None:
        self.device, self.capacity = device, capacity
        self.count = len(x)
        self.x = wp.zeros(capacity, dtype=wp.vec3, device=device)
        self.v = wp.zeros(capacity, dtype=wp.vec3, device=device)
        self.correction = wp.zeros(capacity, dtype=wp.vec3, device=device)  # x - x* of the last step
        self.x[: self.count].assign(x)
        self.v[: self.count].assign(v)
        self.time = 0.0
        self.frame = 0
        self.stats = wp.zeros(stat_slots, dtype=wp.int32, device=device)  # meniscus.time_step.STAT_KEYS
        self.parts: list[StatePart] = []

    def to_dict(self) -> dict[str, np.ndarray]:
        """Everything a later step depends on (the rest is rebuilt from the scene or within a step);
        copies: on the CPU .numpy() is a view of the live array."""
        n = self.count
        out = {"x": self.x[:n].numpy().copy(), "v": self.v[:n].numpy().copy(),
               "correction": self.correction[:n].numpy().copy(),
               "time": np.float64(self.time), "frame": np.int64(self.frame), "stats": self.stats.numpy().copy()}
        for part in self.parts:
            out.update(part.state_dict(n))
        return out

    def from_dict(self, state: dict[str, np.ndarray]) -> None:
        """The arrays and the parts as `to_dict` left them; the count must already be len(state["x"])."""
        n = len(state["x"])
        for name in ("x", "v", "correction"):
            getattr(self, name)[:n].assign(state[name])
        self.stats.assign(state["stats"])
        for part in self.parts:
            part.load_state_dict(state, n)
        self.time = float(state["time"])
        self.frame = int(state["frame"])
