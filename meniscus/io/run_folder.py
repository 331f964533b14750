"""Reading a finished (or stopped) run folder back, for the exporters: frames, solids, frame rate."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from meniscus.io.ply import read_positions
from meniscus.scene import Scene, SceneError, SceneModel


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
    settings: SceneModel  # the run's scene.toml, checked (its input meshes need not exist any more)
    frames: dict[int, Path]  # frame number -> particles/NNNNN.ply, in frame order
    solids: list[SolidFiles]
    _surfaces: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False, compare=False)

    @property
    def frame_rate(self) -> float:
        return self.settings.simulation.frame_rate

    @property
    def particle_spacing(self) -> float:
        return self.settings.simulation.particle_spacing

    def time(self, frame: int) -> float:
        return frame / self.frame_rate

    def surface(self, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """The liquid's reconstructed surface at `frame` (vertices, triangles). Reconstructed once per
        frame and kept, so that every format of one export shares it (the reconstruction costs far
        more than writing it)."""
        if frame not in self._surfaces:
            from meniscus.render.surface import reconstruct_surface  # pysplashsurf loads only when asked

            self._surfaces[frame] = reconstruct_surface(read_positions(self.frames[frame]), self.particle_spacing)
        return self._surfaces[frame]


def numbered_plys(folder: Path) -> dict[int, Path]:
    """NNNNN.ply files in frame order; partial writes (*.ply.tmp) are not matched."""
    found = {int(p.stem): p for p in folder.glob("*.ply") if p.stem.isdigit()} if folder.is_dir() else {}
    return dict(sorted(found.items()))


def load_run(folder: str | Path) -> RunFolder:
    """Everything the exporters need from DIR; a folder that is not a run gets an ExportError."""
    path = Path(folder)
    scene = path / "scene.toml"
    if not scene.is_file():
        raise ExportError(f"{path}: not a run folder (no scene.toml)")
    try:
        settings = Scene.load(scene, check_files=False).model
    except SceneError as exc:
        raise ExportError(str(exc)) from None
    frames = numbered_plys(path / "particles")
    if not frames:
        raise ExportError(f"{path}: not a run folder (no particles/NNNNN.ply frames)")
    solids = [SolidFiles(mesh.stem, mesh, numbered_plys(path / "solids" / mesh.stem))
              for mesh in sorted((path / "solids").glob("*.ply"))]
    return RunFolder(path, settings, frames, solids)
