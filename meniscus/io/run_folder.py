"""Reading a finished (or stopped) run folder back, for the exporters: frames, solids, frame rate."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path


class ExportError(ValueError):
    """Bad input to an export: not a run folder, an unknown format. The message is one line."""


@dataclass(frozen=True)
class SolidFiles:
    """One solid: its static mesh and, when it moves or tracks wetness, one file per frame."""

    name: str
    mesh: Path
    frames: dict[int, Path] = field(default_factory=dict)


@dataclass(frozen=True)
class RunFolder:
    path: Path
    frame_rate: float
    particle_spacing: float
    frames: dict[int, Path]  # frame number -> particles/NNNNN.ply, in frame order
    solids: list[SolidFiles]

    def time(self, frame: int) -> float:
        return frame / self.frame_rate


def _numbered_plys(folder: Path) -> dict[int, Path]:
    """NNNNN.ply files in frame order; partial writes (*.ply.tmp) are not matched."""
    found = {int(p.stem): p for p in folder.glob("*.ply") if p.stem.isdigit()} if folder.is_dir() else {}
    return dict(sorted(found.items()))


def _setting(simulation: dict, key: str, scene: Path) -> float:
    value = simulation.get(key)
    if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
        raise ExportError(f"{scene}: simulation.{key}: expected a positive number, got {value!r}")
    return float(value)


def load_run(folder: str | Path) -> RunFolder:
    """Everything the exporters need from DIR; a folder that is not a run gets an ExportError."""
    path = Path(folder)
    scene = path / "scene.toml"
    if not scene.is_file():
        raise ExportError(f"{path}: not a run folder (no scene.toml)")
    try:
        simulation = tomllib.loads(scene.read_text()).get("simulation", {})
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ExportError(f"{scene}: not a readable scene ({exc})") from None
    frames = _numbered_plys(path / "particles")
    if not frames:
        raise ExportError(f"{path}: not a run folder (no particles/NNNNN.ply frames)")
    solids = [SolidFiles(mesh.stem, mesh, _numbered_plys(path / "solids" / mesh.stem))
              for mesh in sorted((path / "solids").glob("*.ply"))]
    return RunFolder(path, _setting(simulation, "frame_rate", scene), _setting(simulation, "particle_spacing", scene),
                     frames, solids)
