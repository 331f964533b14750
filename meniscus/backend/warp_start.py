"""Warp started once and quietly, for every part of meniscus that runs Warp code (the solver, and
Warp functions evaluated from Python, such as the expansion energy of meniscus.surface_units)."""

from __future__ import annotations

import os

import warp as wp


def init_warp() -> None:
    """Initialise Warp without its start-up banner or the native 'no CUDA driver' warning.

    The warning is printed by the native library on machines without a GPU; errors must stay
    one line, so stderr is silenced at the file-descriptor level for the duration of init only.
    """
    wp.config.log_level = 30  # warnings and errors only: no banner, no module-load lines
    if getattr(init_warp, "done", False):
        return
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            wp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    init_warp.done = True  # type: ignore[attr-defined]
