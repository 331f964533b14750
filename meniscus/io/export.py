"""Writing a run folder's frames into other tools' formats: `meniscus export`, `meniscus run --format`."""

from __future__ import annotations

from pathlib import Path

from meniscus.extras import require
from meniscus.io.run_folder import ExportError, RunFolder, load_run


def _usd(run: RunFolder, surfaces: bool) -> list[Path]:
    from meniscus.io.usd import write_usd  # pxr loads only when its format is asked for

    return [write_usd(run, surfaces=surfaces)]


def _vtk(run: RunFolder, surfaces: bool) -> list[Path]:
    from meniscus.io.vtk import write_vtk

    return write_vtk(run, surfaces=surfaces)


WRITERS = {"usd": _usd, "vtk": _vtk}  # usd: DIR/meniscus.usdc; vtk: DIR/vtk/ (numpy only)
EXTRA_OF_FORMAT = {"usd": "usd"}


def check_formats(formats: list[str], surfaces: bool = False) -> None:
    """Reject an unknown name, or a format whose extra is not installed, before any work (a run
    checks its --format before simulating). ExportError or meniscus.extras.MissingExtra."""
    unknown = [f for f in formats if f not in WRITERS]
    if unknown:
        raise ExportError(f"--format {unknown[0]}: unknown format, expected one of {', '.join(WRITERS)}")
    for name in dict.fromkeys(formats):
        if name in EXTRA_OF_FORMAT:
            require(EXTRA_OF_FORMAT[name], needed_for=f"--format {name}")
    if surfaces and formats:
        require("render", "pysplashsurf", needed_for="--surfaces")


def export_run(folder: Path, formats: list[str], surfaces: bool = False) -> list[Path]:
    """Write every frame of the run in `folder` in each of `formats`; returns the files to open.

    `surfaces` adds the liquid's reconstructed surface per frame to each. Bad input raises ExportError."""
    check_formats(formats, surfaces)
    run = load_run(folder)
    return [path for name in dict.fromkeys(formats) for path in WRITERS[name](run, surfaces)]
