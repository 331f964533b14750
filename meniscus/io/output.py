"""A run's output folder: resolved scene, one particle frame per frame, solids, checkpoints, summary.

Every file is written atomically (meniscus.io.files), so a run killed at any moment leaves only
whole frames; `resume_in_folder` continues such a run from its newest checkpoint.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import tomli_w

from meniscus import __version__
from meniscus.health import SimulationUnstable
from meniscus.io.checkpoint import (
    checkpoint_threads,
    latest_checkpoint,
    load_checkpoint,
    save_checkpoint,
    scene_digest,
)
from meniscus.io.files import write_atomically
from meniscus.io.ply import write_mesh, write_particles
from meniscus.scene import Scene, SceneError
from meniscus.simulation import Simulation

FrameCallback = Callable[[Simulation, float], None]
StartCallback = Callable[[Path], None]


def _finite_or_none(value: Any) -> Any:
    """JSON has no NaN or Infinity: such values (from an unstable state) are written as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


class RunOutput:
    """Writes DIR/scene.toml, DIR/solids/NAME.ply, DIR/particles/NNNNN.ply, DIR/checkpoints/, DIR/summary.json."""

    def __init__(self, folder: str | Path, sim: Simulation) -> None:
        self.folder = Path(folder)
        self.sim = sim
        self.scene_text = tomli_w.dumps(sim.scene.resolved_dict())
        self.digest = scene_digest(self.scene_text)
        self.seconds_per_frame: list[float] = []
        self.resumed_from: int | None = None

    @property
    def checkpoints(self) -> Path:
        return self.folder / "checkpoints"

    def _frame_path(self, frame: int) -> Path:
        return self.folder / "particles" / f"{frame:05d}.ply"

    def start(self) -> None:
        """A fresh run: replace whatever an older run left, write the set-up and frame 0."""
        (self.folder / "particles").mkdir(parents=True, exist_ok=True)
        (self.folder / "solids").mkdir(exist_ok=True)
        for old in [*(self.folder / "particles").glob("*.ply*"), *self.checkpoints.glob("*.npz*"),
                    *(self.folder / "solids").glob("*/*.ply*")]:
            old.unlink()
        write_atomically(self.folder / "scene.toml", self.scene_text)
        self._write_solids()
        self.write_frame()
        self.checkpoint()

    def resume(self) -> None:
        """Load the newest checkpoint into the simulation; drop later frames and partial files."""
        path = latest_checkpoint(self.checkpoints)
        if path is None:
            raise SceneError(f"{self.folder}: no checkpoint to resume from (checkpoints/ is empty)")
        try:
            state, self.seconds_per_frame = load_checkpoint(path, self.digest)
            self.sim.restore(state)
        except ValueError as exc:
            raise SceneError(f"{self.folder}: {exc}") from None
        self.resumed_from = self.sim.frame
        for stale in [*self.folder.rglob("*.tmp"), *(self.folder / "particles").glob("*.ply"),
                      *(self.folder / "solids").glob("*/*.ply")]:
            if stale.suffix == ".tmp" or int(stale.stem) > self.sim.frame:
                stale.unlink()
        self._write_solids()

    def _write_solids(self) -> None:
        for solid in self.sim.solids.solids:
            write_mesh(self.folder / "solids" / f"{solid.name}.ply", solid.vertices, solid.faces)

    def write_frame(self) -> None:
        """The particles, and each moving or wet solid as solids/NAME/NNNNN.ply (with its wetness)."""
        sim = self.sim
        write_particles(self._frame_path(sim.frame), sim.positions(), sim.velocities(), sim.densities())
        wet = sim.wet.per_solid() if sim.wet else {}
        for i, solid in enumerate(sim.solids.solids):
            moves = i in sim.motion.moving_solids
            if not moves and solid.name not in wet:
                continue
            (self.folder / "solids" / solid.name).mkdir(exist_ok=True)
            write_mesh(self.folder / "solids" / solid.name / f"{sim.frame:05d}.ply",
                       sim.motion.points_of(i) if moves else solid.vertices, solid.faces,
                       {"wetness": wet[solid.name]} if solid.name in wet else None)

    def checkpoint(self) -> None:
        save_checkpoint(self.checkpoints, self.sim.state(), self.seconds_per_frame, self.digest)

    def run(self, frames: int, on_frame: FrameCallback | None = None) -> dict:
        """Advance until frame `frames`, writing each one; stops cleanly when the run goes unstable."""
        every = self.sim.scene.model.output.checkpoint_every
        try:
            while self.sim.frame < frames:
                t0 = time.perf_counter()
                self.sim.advance(1)
                self.write_frame()
                seconds = time.perf_counter() - t0
                self.seconds_per_frame.append(seconds)
                if every and self.sim.frame % every == 0:
                    self.checkpoint()
                if on_frame is not None:
                    on_frame(self.sim, seconds)
        except SimulationUnstable as exc:
            return self.finish("unstable", exc.report)
        except KeyboardInterrupt:
            return self.finish("interrupted", {"message": f"interrupted while computing frame {self.sim.frame + 1}"})
        return self.finish()

    def finish(self, status: str = "completed", problem: dict | None = None) -> dict:
        sim = self.sim
        descent = sim.descent_report()
        summary: dict[str, Any] = {
            "status": status,
            "particles": sim.count,
            "frames": sim.frame,
            "frame_dt": sim.scene.frame_dt,
            "time_step": sim.model.dt,  # the longest step (simulation.time_step's split of a frame)
            "shortest_time_step": sim.solver.shortest_dt,
            "steps": descent["steps"],
            "left_domain": sim.sources.left_domain,  # particles removed for leaving the simulation domain
            "domain": {"min": sim.sources.domain[0].tolist(), "max": sim.sources.domain[1].tolist()},
            "device": sim.device,
            "threads": sim.launch.threads,
            "version": __version__,
            "machine": platform.machine(),
            "triangles": sim.solids.triangle_count,
            "device_triangles": sim.solids.device_triangles,
            "seconds_per_frame": self.seconds_per_frame,
            "descent": descent,
            "graphs": sim.graphs.report(),
            **sim.health(),
            "warnings": sim.warnings,
        }
        if self.resumed_from is not None:
            summary["resumed_from_frame"] = self.resumed_from
        if problem is not None:
            summary["message"] = problem["message"]
            summary["problem"] = problem
        write_atomically(self.folder / "summary.json", json.dumps(_finite_or_none(summary), indent=2))
        return summary


def run_to_folder(sim: Simulation, folder: str | Path, frames: int, on_frame: FrameCallback | None = None,
                  on_start: StartCallback | None = None) -> dict:
    """Advance `sim` to frame `frames`, writing every frame into `folder`; returns the summary.

    summary["status"] is "completed", "unstable" (summary["message"] says why; every frame before
    the failing one is intact) or "interrupted". `on_start(folder)` is called once the folder holds
    this run's set-up and first frame and no older run's frames, e.g. to point a viewer at it."""
    output = RunOutput(folder, sim)
    output.start()
    if on_start is not None:
        on_start(output.folder)
    return output.run(frames, on_frame)


def resume_in_folder(folder: str | Path, frames: int | None = None, device: str | None = None,
                     on_frame: FrameCallback | None = None, on_start: StartCallback | None = None) -> dict:
    """Continue the run in `folder` from its newest checkpoint up to frame `frames` (default: the scene's);
    `on_start` as for run_to_folder, once the frames after the checkpoint are dropped."""
    folder = Path(folder)
    scene = Scene.load(folder / "scene.toml")
    newest = latest_checkpoint(folder / "checkpoints")
    threads = checkpoint_threads(newest) if newest is not None else None
    sim = Simulation(scene, device, threads)  # the same chunks as before: the same sums, bit for bit
    output = RunOutput(folder, sim)
    output.resume()
    if on_start is not None:
        on_start(output.folder)
    return output.run(scene.model.simulation.frames if frames is None else frames, on_frame)
