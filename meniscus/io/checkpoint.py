"""Checkpoints: a run's state every N frames, so that `meniscus run --resume DIR` can go on.

DIR/checkpoints/NNNNN.npz holds `Simulation.state()` at frame NNNNN, the timings of the frames
before it, and a digest of the resolved scene it belongs to. Files are written to a temporary
name, flushed to disk and renamed, so a checkpoint is either whole or absent; the two newest are
kept (the older one survives should the newest be lost with the disk cache).
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np

from meniscus.io.files import write_atomically

KEEP = 2


def scene_digest(resolved_toml: str) -> str:
    return hashlib.sha256(resolved_toml.encode()).hexdigest()


def save_checkpoint(folder: Path, state: dict[str, np.ndarray], seconds_per_frame: list[float], digest: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    np.savez(buffer, **state, seconds_per_frame=np.asarray(seconds_per_frame, np.float64), scene_digest=digest)
    path = folder / f"{int(state['frame']):05d}.npz"
    write_atomically(path, buffer.getvalue(), durable=True)
    for old in sorted(folder.glob("*.npz"))[:-KEEP]:
        old.unlink()
    return path


def latest_checkpoint(folder: Path) -> Path | None:
    found = sorted(folder.glob("[0-9]*.npz"))
    return found[-1] if found else None


def checkpoint_threads(path: Path) -> int | None:
    """The CPU thread count the checkpointed run used (its sums were added in that many chunks)."""
    try:
        with np.load(path) as data:
            return int(data["threads"]) if "threads" in data.files else None
    except (OSError, ValueError, EOFError):
        return None  # load_checkpoint reports the unreadable file


def load_checkpoint(path: Path, digest: str) -> tuple[dict[str, np.ndarray], list[float]]:
    """The state and the earlier frames' timings; ValueError if the file is unreadable or foreign."""
    try:
        with np.load(path) as data:
            stored = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{path}: unreadable checkpoint ({exc})") from None
    if str(stored.pop("scene_digest", "")) != digest:
        raise ValueError(f"{path}: the checkpoint belongs to another scene than {path.parents[1] / 'scene.toml'}")
    timings = stored.pop("seconds_per_frame").tolist()
    return stored, timings
