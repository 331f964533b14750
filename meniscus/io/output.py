"""A run's output folder: resolved scene, one particle frame per frame, solids, summary."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import tomli_w

from meniscus import __version__
from meniscus.io.ply import write_mesh, write_particles
from meniscus.simulation import Simulation


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class RunOutput:
    """Writes DIR/scene.toml, DIR/solids/NAME.ply, DIR/particles/NNNNN.ply and DIR/summary.json."""

    def __init__(self, folder: str | Path, sim: Simulation) -> None:
        self.folder = Path(folder)
        self.sim = sim
        self.seconds_per_frame: list[float] = []

    def start(self) -> None:
        (self.folder / "particles").mkdir(parents=True, exist_ok=True)
        (self.folder / "solids").mkdir(exist_ok=True)
        for old in (self.folder / "particles").glob("*.ply"):  # a new run replaces an old one's frames
            old.unlink()
        _write_text(self.folder / "scene.toml", tomli_w.dumps(self.sim.scene.resolved_dict()))
        for solid in self.sim.solids.solids:
            write_mesh(self.folder / "solids" / f"{solid.name}.ply", solid.vertices, solid.faces)
        self.write_frame()

    def write_frame(self) -> None:
        sim = self.sim
        rho = sim.densities()
        write_particles(self.folder / "particles" / f"{sim.frame:05d}.ply", sim.positions(), sim.velocities(), rho)

    def finish(self, status: str = "completed", message: str | None = None) -> dict:
        sim = self.sim
        summary = {
            "status": status,
            "particles": sim.count,
            "frames": sim.frame,
            "frame_dt": sim.scene.frame_dt,
            "time_step": sim.dt,
            "steps": sim.descent_report()["steps"],
            "device": sim.device,
            "version": __version__,
            "machine": platform.machine(),
            "triangles": sim.solids.triangle_count,
            "seconds_per_frame": self.seconds_per_frame,
            "descent": sim.descent_report(),
            **sim.health(),
        }
        if message:
            summary["message"] = message
        _write_text(self.folder / "summary.json", json.dumps(summary, indent=2))
        return summary


def run_to_folder(sim: Simulation, folder: str | Path, frames: int,
                  on_frame: Callable[[Simulation, float], None] | None = None) -> dict:
    """Advance `sim` by `frames`, writing every frame into `folder`; returns the summary."""
    output = RunOutput(folder, sim)
    output.start()
    for _ in range(frames):
        t0 = time.perf_counter()
        sim.advance(1)
        output.write_frame()
        seconds = time.perf_counter() - t0
        output.seconds_per_frame.append(seconds)
        if on_frame is not None:
            on_frame(sim, seconds)
    return output.finish()
