"""Timing a whole process, launch to exit: what the start-up and SPlisHSPlasH benchmarks compare."""

from __future__ import annotations

import resource
import subprocess
import time
from pathlib import Path


def timed(command: list[str], env: dict[str, str], timeout: float = 3600,
          cwd: Path | None = None) -> tuple[float, float, str]:
    """Wall and CPU seconds (user + system, all threads) of one process, launch to exit, and its
    stdout; RuntimeError with the end of its stderr where it fails. The CPU time comes from this
    process's finished children, so it moves less than the wall time on a machine shared with other work."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout, cwd=cwd)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        raise RuntimeError(f"{command[0]} failed (exit {res.returncode}): {res.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, res.stdout
