"""Pictures to files: PNG frames, an H.264 movie (imageio-ffmpeg's own ffmpeg) and a contact sheet."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Self

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from meniscus.io.files import write_atomically


def write_png(path: Path, image: np.ndarray) -> None:
    write_atomically(path, iio.imwrite("<bytes>", image, extension=".png"))


class Movie:
    """An MP4 written frame by frame to a temporary name: renamed when whole, removed when the
    rendering stops early, so an older movie.mp4 is never damaged."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.tmp = path.with_name(path.stem + ".tmp" + path.suffix)  # ffmpeg picks the container by suffix
        self.writer = imageio.get_writer(self.tmp, format="FFMPEG", fps=fps, codec="libx264", quality=8,
                                         macro_block_size=2, pixelformat="yuv420p")

    def add(self, image: np.ndarray) -> None:
        """yuv420p needs even sides: an odd one repeats its last row or column."""
        pad = ((0, image.shape[0] % 2), (0, image.shape[1] % 2), (0, 0))
        self.writer.append_data(np.pad(image, pad, mode="edge"))

    def __enter__(self) -> Self:
        return self

    def __exit__(self, error: type[BaseException] | None, *_: object) -> None:
        self.writer.close()
        if error is None:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def sheet_frames(frames: list[int], count: int) -> list[int]:
    """`count` frames evenly spread over `frames`, the first and the last among them."""
    picks = np.linspace(0, len(frames) - 1, count).round().astype(int)
    return [frames[i] for i in picks]


def contact_sheet(images: list[np.ndarray], labels: list[str]) -> np.ndarray:
    """The pictures in a grid (3 x 2 for 6), each with its label small in the top-left corner."""
    columns = math.ceil(math.sqrt(len(images)))
    rows = math.ceil(len(images) / columns)
    h, w = images[0].shape[:2]
    sheet = Image.new("RGB", (columns * w, rows * h), (255, 255, 255))
    font = ImageFont.load_default(size=max(10, h // 18))
    for k, (image, label) in enumerate(zip(images, labels)):
        tile = Image.fromarray(image)
        ImageDraw.Draw(tile).text((max(3, w // 80), max(2, h // 80)), label, fill=(255, 255, 255), font=font,
                                  stroke_width=1, stroke_fill=(40, 40, 40))
        sheet.paste(tile, ((k % columns) * w, (k // columns) * h))
    return np.asarray(sheet)
