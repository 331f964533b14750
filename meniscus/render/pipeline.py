"""`meniscus render DIR`: each chosen frame's liquid surface and solids to a PNG, then a movie and a
contact sheet, with the camera and look of the run's [render] table and the command's options."""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from meniscus.io.run_folder import RunFolder, load_run
from meniscus.render import frames as run_frames
from meniscus.render.camera import frame_box
from meniscus.render.frames import RenderError
from meniscus.render.media import Movie, contact_sheet, sheet_frames, write_png
from meniscus.render.picture import render_picture
from meniscus.render.surface import reconstruct_surface
from meniscus.scene import RenderSettings, describe_error

FrameCallback = Callable[[int, float, float, int], None]  # pictures done, frame time, seconds, particles


@dataclass(frozen=True)
class RenderJob:
    run: RunFolder
    settings: RenderSettings
    frames: list[int]
    out: Path
    camera: tuple[np.ndarray, np.ndarray]  # position, target
    fps: float
    video: bool
    sheet: int  # frames on the contact sheet; 0: no sheet


def plan(run_dir: Path, frames: str | None = None, out: Path | None = None, video: bool | None = None,
         sheet: int = 0, **options: int | None) -> RenderJob:
    """Check everything the command was given before anything is drawn; bad input is a one-line error."""
    run = load_run(run_dir)
    settings = with_options(run.settings.render, **options)
    chosen, step = run_frames.select_frames(frames, run)
    if not 0 <= sheet <= len(chosen):
        raise RenderError(f"--sheet {sheet}: expected 0 to {len(chosen)}, the number of frames to render")
    out = run_dir / "render" if out is None else out
    if out.exists() and not out.is_dir():
        raise RenderError(f"--out {out}: exists and is not a folder")
    return RenderJob(run, settings, chosen, out, camera(run, settings), run.frame_rate / step,
                     len(chosen) > 1 if video is None else video, sheet)


def with_options(settings: RenderSettings, **options: int | None) -> RenderSettings:
    """The [render] settings with the command line's --width, --height, --spp and --set KEY=VALUE, checked by
    the same rules."""
    given = {k: v for k, v in options.items() if v is not None}
    try:
        return RenderSettings.model_validate({**settings.model_dump(), **given})
    except ValidationError as err:
        first = err.errors()[0]
        key = first["loc"][0]
        option = f"--{key}" if key in ("width", "height", "spp") else f"--set {key}"
        _, message = describe_error(first, ("render",))
        raise RenderError(f"{option}: {message} (got {first['input']!r})") from None


def camera(run: RunFolder, settings: RenderSettings) -> tuple[np.ndarray, np.ndarray]:
    """The camera of [render], or one placed to frame everything that any frame holds."""
    target = None if settings.camera_target is None else np.array(settings.camera_target)
    if settings.camera_position is not None:
        position = np.array(settings.camera_position)
        target = 0.5 * np.add(*run_frames.bounds(run)) if target is None else target
        if np.linalg.norm(target - position) < 1e-9:
            raise RenderError(f"render.camera_position: the camera stands on its target {target.tolist()}")
        return position, target
    lower, upper = run_frames.bounds(run)
    return frame_box(lower, upper, target, settings.fov, settings.width / settings.height)


def render_job(job: RenderJob, on_frame: FrameCallback | None = None) -> list[Path]:
    """Write OUT/NNNNN.png for each frame, OUT/movie.mp4 and OUT/sheet.png as asked; the files written."""
    job.out.mkdir(parents=True, exist_ok=True)
    on_sheet = set(sheet_frames(job.frames, job.sheet)) if job.sheet else set()
    written, tiles = [], []
    with Movie(job.out / "movie.mp4", job.fps) if job.video else nullcontext() as movie:
        for count, frame in enumerate(job.frames, start=1):
            t0 = time.perf_counter()
            x = run_frames.positions(job.run, frame)
            image = render_picture(reconstruct_surface(x, job.run.particle_spacing),
                                   run_frames.solids(job.run, frame), job.camera, job.settings)
            written.append(job.out / f"{frame:05d}.png")
            write_png(written[-1], image)
            if movie is not None:
                movie.add(image)
            if frame in on_sheet:
                tiles.append((image, f"t = {job.run.time(frame):.3f} s"))
            if on_frame is not None:
                on_frame(count, job.run.time(frame), time.perf_counter() - t0, len(x))
    if movie is not None:
        written.append(movie.path)
    if tiles:
        written.append(job.out / "sheet.png")
        write_png(written[-1], contact_sheet(*map(list, zip(*tiles))))
    return written
