"""Writing files so that a reader, or a run killed mid-write, never sees half a file."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomically(path: str | Path, payload: bytes | str, durable: bool = False) -> None:
    """Write to `path.tmp` and rename it to `path`; `durable` also flushes it to disk first (fsync).

    A rename within one folder is atomic, so `path` is either the old file or the whole new one;
    a `.tmp` left by a killed process is removed when a run resumes."""
    path = Path(path)
    data = payload.encode() if isinstance(payload, str) else payload
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        if durable:
            fh.flush()
            os.fsync(fh.fileno())
    os.replace(tmp, path)
