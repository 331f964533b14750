"""Writing a run folder's frames into other tools' formats: `meniscus export`, `meniscus run --format`."""

from __future__ import annotations

from pathlib import Path

from meniscus.io.run_folder import ExportError, RunFolder, load_run


def _usd(run: RunFolder, surfaces: bool) -> list[Path]:
    from meniscus.io.usd import write_usd  # pxr and vtk load only when their format is asked for

    return [write_usd(run, surfaces=surfaces)]


def _vtk(run: RunFolder, surfaces: bool) -> list[Path]:
    from meniscus.io.vtk import write_vtk

    return write_vtk(run, surfaces=surfaces)


WRITERS = {"usd": _usd, "vtk": _vtk}  # usd: DIR/meniscus.usdc; vtk: DIR/vtk/


def check_formats(formats: list[str]) -> None:
    """Reject an unknown name before any work (a run checks its --format before simulating)."""
    unknown = [f for f in formats if f not in WRITERS]
    if unknown:
        raise ExportError(f"--format {unknown[0]}: unknown format, expected one of {', '.join(WRITERS)}")


def export_run(folder: Path, formats: list[str], surfaces: bool = False) -> list[Path]:
    """Write every frame of the run in `folder` in each of `formats`; returns the files to open.

    `surfaces` adds the liquid's reconstructed surface per frame to each. Bad input raises ExportError."""
    check_formats(formats)
    run = load_run(folder)
    return [path for name in dict.fromkeys(formats) for path in WRITERS[name](run, surfaces)]
