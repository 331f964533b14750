"""What each picture shows: the chosen frames of a run folder, their liquid and solids, and the
box that holds all of them (so an automatic camera stays put for the whole movie)."""

from __future__ import annotations

import numpy as np

from meniscus.io.ply import read_mesh, read_positions
from meniscus.io.run_folder import RunFolder
from meniscus.render.picture import SolidMesh


class RenderError(ValueError):
    """Bad input to `meniscus render` (a frame range, an option); the message is one line."""


def parse_frames(text: str) -> slice:
    """START:STOP[:STEP] (STOP excluded, each part optional, as in Python) or one frame N."""
    parts = text.split(":")
    try:
        numbers: list[int | None] | None = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        numbers = None
    if numbers is None or len(parts) > 3 or numbers == [None] or any(n is not None and n < 0 for n in numbers):
        raise RenderError(f"--frames {text!r}: expected START:STOP[:STEP] or N, with numbers >= 0")
    if len(numbers) == 1:
        return slice(numbers[0], numbers[0] + 1, 1)
    start, stop, step = (numbers + [None])[:3]
    if step == 0:
        raise RenderError(f"--frames {text!r}: STEP must be >= 1")
    return slice(start or 0, stop, step or 1)


def select_frames(text: str | None, run: RunFolder) -> tuple[list[int], int]:
    """The run's frames that --frames TEXT picks (all when None), and its step; none is an error."""
    picked = parse_frames(":" if text is None else text)
    first, last = min(run.frames), max(run.frames)
    stop = last + 1 if picked.stop is None else min(picked.stop, last + 1)
    chosen = [f for f in range(picked.start, stop, picked.step) if f in run.frames]
    if not chosen:
        raise RenderError(f"--frames {text}: no such frames in {run.path} (it has frames {first}-{last})")
    return chosen, picked.step


def positions(run: RunFolder, frame: int) -> np.ndarray:
    return read_positions(run.frames[frame])


def solids(run: RunFolder, frame: int) -> dict[str, SolidMesh]:
    """Each solid as it stood at `frame`: its per-frame file when it has one (moving, wet), else its mesh."""
    out = {}
    for solid in run.solids:
        vertices, faces, fields = read_mesh(solid.frames.get(frame, solid.mesh))
        out[solid.name] = SolidMesh(vertices, faces, fields.get("wetness"))
    return out


def bounds(run: RunFolder) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corner of every solid and every particle of every frame."""
    boxes = []
    for solid in run.solids:
        for path in (solid.mesh, *solid.frames.values()):
            vertices = read_mesh(path)[0]
            boxes += [vertices.min(axis=0), vertices.max(axis=0)] if len(vertices) else []
    for frame in run.frames:
        x = positions(run, frame)
        boxes += [x.min(axis=0), x.max(axis=0)] if len(x) else []
    if not boxes:
        return np.full(3, -0.05), np.full(3, 0.05)
    stacked = np.array(boxes, dtype=np.float64)
    return stacked.min(axis=0), stacked.max(axis=0)
