"""Command line: `meniscus run SCENE --out DIR [--frames N] [--device D] [--set key=value]...`."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Optional

import typer

from meniscus.scene import Scene, SceneError

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Liquids with surface tension on triangle-mesh solids.")


@app.callback()
def _root() -> None:
    """meniscus: simulate liquids with surface tension and wetting on triangle-mesh solids."""


def fail(message: str, code: int = 2) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


class Progress:
    """A progress bar on a terminal, plain log lines otherwise."""

    def __init__(self, total: int, enabled_bar: bool) -> None:
        self.total = total
        self.bar = None
        if enabled_bar:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="frame", file=sys.stderr)

    def update(self, frame: int, sim_time: float, ms: float, particles: int) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"t={sim_time:.3f}s {ms:.0f} ms/frame {particles} particles")
            self.bar.update(1)
        else:
            typer.echo(f"frame {frame}/{self.total} t={sim_time:.4f}s {ms:.1f} ms/frame particles={particles}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@app.command()
def run(
    scene: Path = typer.Argument(..., help="Scene file (TOML)."),
    out: Path = typer.Option(..., "--out", help="Output folder (created; its old frames are replaced)."),
    frames: Optional[int] = typer.Option(None, "--frames", help="Number of frames (default: the scene's)."),
    device: Optional[str] = typer.Option(None, "--device", help="cpu, cuda or auto (default: the scene's)."),
    overrides: list[str] = typer.Option([], "--set", help="Override a scene key: key.path=value (repeatable)."),
) -> None:
    """Simulate SCENE and write frames, solids and a summary to OUT."""
    from meniscus.io.output import RunOutput
    from meniscus.simulation import Simulation

    if frames is not None and frames < 0:
        fail(f"--frames: expected a number >= 0, got {frames}")
    if device is not None:
        overrides = [*overrides, f'simulation.device="{device}"']
    try:
        sc = Scene.load(scene, overrides)
        sim = Simulation(sc)  # everything is checked before the output folder is touched
    except SceneError as exc:
        fail(str(exc))
    if out.exists() and not out.is_dir():
        fail(f"--out {out}: exists and is not a folder")
    total = sc.model.simulation.frames if frames is None else frames
    output = RunOutput(out, sim)
    output.start()
    progress = Progress(total, sys.stderr.isatty())
    for _ in range(total):
        t0 = time.perf_counter()
        sim.advance(1)
        output.write_frame()
        dt = time.perf_counter() - t0
        output.seconds_per_frame.append(dt)
        progress.update(sim.frame, sim.time, dt * 1e3, sim.count)
    progress.close()
    summary = output.finish()
    typer.echo(
        f"wrote {summary['frames']} frames of {summary['particles']} particles to {out} "
        f"(max density error {summary['max_density_error']:.4f})"
    )


def main() -> None:
    app()


if __name__ == "__main__":
    main()
