"""Command line: `meniscus run SCENE --out DIR [--frames N] [--device D] [--set key=value]...`,
`meniscus run --resume DIR`, `meniscus scenes [NAME]`, `meniscus export DIR --format usd|vtk`, `meniscus render DIR`, `meniscus sweep`,
`meniscus contact-angle`, `meniscus view DIR`."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Optional

import typer
from typer.core import TyperGroup

from meniscus.extras import MissingExtra, require

# meniscus.scene and everything else are imported inside the commands that use them: the scene
# module brings the simulation's Warp code, which `meniscus --help` and `meniscus scenes` do not need


class _Commands(TyperGroup):
    """The commands, with a missing extra (meniscus.extras) turned into one line and exit code 2,
    wherever in a command it is found."""

    def invoke(self, ctx):  # noqa: ANN001, ANN201
        try:
            return super().invoke(ctx)
        except MissingExtra as exc:
            asked = f"meniscus {ctx.invoked_subcommand}" + (f" {exc.needed_for}" if exc.needed_for else "")
            typer.echo(f"error: {asked}: {exc}", err=True)
            raise typer.Exit(2) from None


# plain help text: "[render]" and "[solver]" are names of scene tables, not markup
app = typer.Typer(cls=_Commands, add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Liquids with surface tension on triangle-mesh solids.")


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    typer.echo(f"warning: {message}", err=True)


def _print_version(value: bool) -> None:
    if value:
        from meniscus import __version__

        typer.echo(f"meniscus {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """meniscus: simulate liquids with surface tension and wetting on triangle-mesh solids."""
    warnings.showwarning = _one_line_warning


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
        else:  # progress is not output: stderr, so that stdout can be piped
            typer.echo(f"frame {frame}/{self.total} t={sim_time:.4f}s {ms:.1f} ms/frame particles={particles}", err=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@app.command()
def run(
    scene: Optional[Path] = typer.Argument(None, help="Scene file (TOML) or a built-in scene's name (`meniscus "
                                                      "scenes`); omitted with --resume."),
    out: Optional[Path] = typer.Option(None, "--out", help="Output folder (created; its old frames are replaced)."),
    frames: Optional[int] = typer.Option(None, "--frames", help="Number of frames (default: the scene's)."),
    device: Optional[str] = typer.Option(None, "--device", help="cpu, cuda or auto (default: the scene's)."),
    overrides: list[str] = typer.Option([], "--set", help="Override a scene key: key.path=value (repeatable)."),
    resume: Optional[Path] = typer.Option(None, "--resume", help="Continue the run in this folder from its newest checkpoint."),
    formats: list[str] = typer.Option([], "--format", help="Also write usd or vtk when the run ends (repeatable)."),
    view: bool = typer.Option(False, "--view", help="Show the run in the browser as it goes (the view extra); "
                                                    "the viewer stays after the run until Ctrl-C."),
    port: Optional[int] = typer.Option(None, "--port", help="With --view: the viewer's port (default 8080; 0: any free one)."),
    no_browser: bool = typer.Option(False, "--no-browser", help="With --view: only print the viewer's address."),
) -> None:
    """Simulate SCENE and write frames, solids, checkpoints and a summary to OUT.

    Exit codes: 0 done, 2 bad input, 3 the simulation went unstable (frames before it are intact),
    130 interrupted (resume with --resume OUT).

    --format exports the frames that exist, however the run ended, as `meniscus export OUT` does.
    With --view, the exit code is the run's, given when the viewer is closed with Ctrl-C."""
    from meniscus.io.output import resume_in_folder, run_to_folder
    from meniscus.scene import Scene, SceneError
    from meniscus.simulation import Simulation

    if frames is not None and frames < 0:
        fail(f"--frames: expected a number >= 0, got {frames}")
    _check_device(device)
    _check_formats(formats)
    if view:
        require("view", needed_for="--view")
    elif port is not None or no_browser:
        fail("--port and --no-browser go with --view")
    report = lambda s, sec: progress.update(s.frame, s.time, sec * 1e3, s.count)  # noqa: E731
    viewer = None
    if resume is not None:
        if scene is not None or out is not None or overrides:
            fail("--resume DIR takes no SCENE, --out or --set: the run continues with the scene in DIR/scene.toml")
        if not (resume / "scene.toml").is_file():
            fail(f"--resume {resume}: not a run folder (no scene.toml)")
        try:
            total = frames if frames is not None else Scene.load(resume / "scene.toml").model.simulation.frames
            progress = Progress(total, sys.stderr.isatty())
            viewer = _start_viewer(port, no_browser) if view else None
            summary = resume_in_folder(resume, total, device, report, viewer and viewer.show)
        except SceneError as exc:
            _close(viewer)
            fail(str(exc))
        folder = resume
    else:
        if scene is None or out is None:
            fail("give a SCENE and --out DIR, or --resume DIR")
        overrides = [*overrides, *([f"simulation.frames={frames}"] if frames is not None else []),
                     *([f'simulation.device="{device}"'] if device is not None else [])]
        try:
            sim = Simulation(Scene.load(scene, overrides))  # everything is checked before the folder is touched
        except SceneError as exc:
            fail(str(exc))
        if out.exists() and not out.is_dir():
            fail(f"--out {out}: exists and is not a folder")
        viewer = _start_viewer(port, no_browser) if view else None  # a taken port is refused before the run
        progress = Progress(sim.scene.model.simulation.frames, sys.stderr.isatty())
        summary = run_to_folder(sim, out, sim.scene.model.simulation.frames, report, viewer and viewer.show)
        folder = out
    progress.close()
    if viewer is not None:
        try:
            if summary["status"] != "interrupted":  # a Ctrl-C during the run ends the viewer with it
                typer.echo(f"run {summary['status']}; the viewer stays at {viewer.url}: Ctrl-C to end", err=True)
                _sleep_forever()
        except KeyboardInterrupt:
            pass
        finally:
            viewer.close()
    if formats:
        _export(folder, formats, surfaces=False)
    if summary["status"] == "unstable":
        fail(f"{summary['message']}; frames 0-{summary['frames']} in {folder} are intact", 3)
    if summary["status"] == "interrupted":
        fail(f"{summary['message']}; continue with: meniscus run --resume {folder}", 130)
    typer.echo(
        f"wrote {_count(summary['frames'], 'frame')} of {_count(summary['particles'], 'particle')} to {folder} "
        f"(max density error {summary['max_density_error']:.4f})"
    )


def _start_viewer(port: int | None, no_browser: bool):  # noqa: ANN202
    """The viewer's server, on `port` (8080 when not given); the run folder is put on it later, by
    `show` (for `run --view`, once the run has written its first frame)."""
    from meniscus.view import Viewer, ViewError

    port = 8080 if port is None else port
    if not 0 <= port <= 65535:
        fail(f"--port: expected a number from 0 to 65535, got {port}")
    try:
        viewer = Viewer(port)
    except ViewError as exc:
        fail(str(exc))
    typer.echo(f"viewer at {viewer.url}", err=True)
    if not no_browser:
        viewer.open_browser()
    return viewer


def _sleep_forever() -> None:
    """The main thread's part while the viewer's threads serve: waiting for Ctrl-C."""
    import time

    while True:
        time.sleep(3600)


def _close(viewer) -> None:  # noqa: ANN001
    if viewer is not None:
        viewer.close()


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _known_render_key(key: str) -> None:
    """One line for a key the [render] table does not have, with the nearest one it has."""
    import difflib

    from meniscus.scene import RenderSettings

    if key not in RenderSettings.model_fields:
        close = difflib.get_close_matches(key, list(RenderSettings.model_fields), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        fail(f"--set {key}: the [render] table has no key {key!r}{hint}")


def _check_device(device: str | None) -> None:
    """--device is the command line's: its error names the option, not the scene file."""
    from meniscus.scene import DEVICES, is_device

    if device is not None and not is_device(device):
        fail(f"--device: expected {DEVICES}, got {device!r}")


def _check_formats(formats: list[str]) -> None:
    from meniscus.io.export import ExportError, check_formats

    try:
        check_formats(formats)
    except ExportError as exc:
        fail(str(exc))


def _export(folder: Path, formats: list[str], surfaces: bool) -> None:
    from meniscus.io.export import ExportError, export_run

    try:
        written = export_run(folder, formats, surfaces)
    except (ExportError, OSError) as exc:
        fail(str(exc))
    for path in written:
        typer.echo(f"wrote {path}")


@app.command()
def scenes(
    name: Optional[str] = typer.Argument(None, help="Print this built-in scene's file (e.g. to start your own: "
                                                    "meniscus scenes droplet > mine.toml)."),
) -> None:
    """List the built-in scenes, which `meniscus run NAME` runs from any folder, each with what it shows."""
    from meniscus.scene import SceneError, built_in_scenes, find_scene, scene_description

    shipped = built_in_scenes()
    if name is not None:
        if name not in shipped:
            try:
                find_scene(name)  # the one-line error, with the names and a did-you-mean
            except SceneError as exc:
                fail(str(exc))
            fail(f"{name}: not a built-in scene (the built-in ones: {', '.join(shipped)})")
        typer.echo(shipped[name].read_text(), nl=False)
        return
    width = max(map(len, shipped))
    for scene_name, path in shipped.items():
        typer.echo(f"{scene_name:<{width}}  {scene_description(path)}")


@app.command()
def export(
    run_dir: Path = typer.Argument(..., help="Output folder of `meniscus run` (finished, unstable or interrupted)."),
    formats: list[str] = typer.Option([], "--format", help="usd or vtk (repeatable; default both, or vtk alone "
                                                            "without the usd extra)."),
    surfaces: bool = typer.Option(False, "--surfaces", help="Also reconstruct the liquid's surface mesh per frame."),
) -> None:
    """Write RUN_DIR's frames for other tools: usd -> RUN_DIR/meniscus.usdc (Houdini, Blender,
    usdview, Omniverse), vtk -> RUN_DIR/vtk/*.pvd and .vtp (ParaView). Prints the files to open."""
    if not formats:  # the core alone still exports something: VTK needs no extra
        try:
            require("usd", needed_for="--format usd")
            formats = ["usd", "vtk"]
        except MissingExtra as exc:
            typer.echo(f"warning: only vtk written: usd {exc}", err=True)
            formats = ["vtk"]
    _export(run_dir, formats, surfaces)


@app.command()
def sweep(
    scene: Path = typer.Argument(..., help="Scene file (TOML) or a built-in scene's name."),
    vary: list[str] = typer.Option(..., "--vary", help="key.path=v1,v2,... (repeatable: the grid of all combinations)."),
    out: Path = typer.Option(..., "--out", help="Output folder: one sub-folder per run, plus sweep.csv / sweep.json."),
    frames: Optional[int] = typer.Option(None, "--frames", help="Frames per run (default: the scene's)."),
    overrides: list[str] = typer.Option([], "--set", help="Override applied to every run: key.path=value."),
    jobs: int = typer.Option(0, "--jobs", help="Local worker processes (default: one per core)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler (the dask extra)."),
) -> None:
    """Run a grid of variations of SCENE and collect their results (contact angle included) in one table."""
    from meniscus.scene import SceneError
    from meniscus.sweep import SweepError, run_sweep

    try:
        rows = run_sweep(scene, vary, out, frames=frames, overrides=overrides, jobs=jobs, scheduler=scheduler)
    except (SceneError, SweepError) as exc:
        fail(str(exc))
    for row in rows:
        typer.echo("  ".join(f"{k}={_rounded(v)}" for k, v in row.items() if k in row.get("varied", []) or k in
                             ("run", "status", "contact_angle", "settled")))


def _rounded(value: object) -> object:
    """Floats as people read them (4 significant digits); the files keep every digit."""
    return f"{value:.4g}" if isinstance(value, float) else value


@app.command("contact-angle")
def contact_angle(
    run_dir: Path = typer.Argument(..., help="Output folder of `meniscus run` with a drop on a flat solid."),
    first_frame: Optional[int] = typer.Option(None, "--from", help="First frame to average (default: last third)."),
) -> None:
    """Print a resting drop's contact angle in degrees and write RUN_DIR/contact_angle.json."""
    import json

    from meniscus.analysis.contact_angle import measure_run

    if not (run_dir / "scene.toml").is_file():
        fail(f"{run_dir}: not a run folder (no scene.toml)")
    try:
        result = measure_run(run_dir, first_frame)
    except ValueError as exc:
        fail(str(exc))
    (run_dir / "contact_angle.json").write_text(json.dumps(result, indent=2))
    cap, hb = result["spherical_cap"], result["height_base"]
    typer.echo(f"{result['contact_angle']:.1f}")
    cap_text = f"spherical cap {cap['mean']:.1f} +- {cap['std']:.1f} deg" if cap else "too flat for a spherical cap"
    corrected = result["gravity_corrected"]
    gravity_text = f"; {corrected:.1f} deg corrected for gravity (Young-Laplace)" if corrected is not None else ""
    typer.echo(f"{cap_text}, 2 atan(height/base) {hb['mean']:.1f} +- {hb['std']:.1f} deg "
               f"over {_count(len(result['frames']), 'frame')}{gravity_text}", err=True)
    if result["settled"] is False:
        typer.echo(f"warning: the drop has not settled over these frames (angle {result['angle_drift']:+.1f} deg, "
                   f"base radius {100 * result['base_drift']:+.1f}% from their first half to their second; the "
                   f"angle spread {result['angle_spread']:.1f} deg): the angle is not a resting one; run more frames",
                   err=True)
    elif result["settled"] is None:
        typer.echo("warning: fewer than 4 frames read: whether the drop has settled cannot be told", err=True)


@app.command()
def render(
    run_dir: Path = typer.Argument(..., help="Output folder of `meniscus run`."),
    width: Optional[int] = typer.Option(None, "--width", help="Picture width in pixels (default: the scene's render.width, 960)."),
    height: Optional[int] = typer.Option(None, "--height", help="Picture height in pixels (default: render.height, 540)."),
    spp: Optional[int] = typer.Option(None, "--spp", help="Samples per pixel (default: render.spp, 64); noise falls as 1/sqrt(spp)."),
    frames: Optional[str] = typer.Option(None, "--frames", help="START:STOP[:STEP] (STOP excluded, parts optional) or N; default: all."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for the pictures (default: RUN_DIR/render)."),
    video: Optional[bool] = typer.Option(None, "--video/--no-video", help="Write movie.mp4 (default: when there is more than one frame)."),
    sheet: int = typer.Option(0, "--sheet", help="Also sheet.png: N evenly spaced frames in a grid, each with its time."),
    overrides: list[str] = typer.Option([], "--set", help="Override a [render] key: key=value, e.g. fov=40 (repeatable)."),
) -> None:
    """Draw RUN_DIR's liquid (its surface, reconstructed from the particles) and solids (darker where
    wet): OUT/NNNNN.png per frame, OUT/movie.mp4 and OUT/sheet.png.

    Camera, picture size, samples and colours come from the render table of the run's scene.toml;
    the options override them. The movie plays at the scene's frame rate divided by the frame step."""
    require("render", "mitsuba", "pysplashsurf", "imageio", "imageio_ffmpeg", "PIL")  # before meniscus.render loads them
    from meniscus.io.run_folder import ExportError
    from meniscus.render.frames import RenderError
    from meniscus.render.pipeline import plan, render_job
    from meniscus.scene import SceneError, parse_override

    try:
        keys = {}
        for text in overrides:
            path, value = parse_override(text)
            if len(path) != 1:
                raise RenderError(f"--set {text!r}: expected a key of the [render] table, e.g. fov=40")
            _known_render_key(str(path[0]))
            keys[str(path[0])] = value
        given = {k: v for k, v in (("width", width), ("height", height), ("spp", spp)) if v is not None}
        job = plan(run_dir, frames, out, video, sheet, **{**keys, **given})
    except (ExportError, SceneError, RenderError) as exc:
        fail(str(exc))
    progress = Progress(len(job.frames), sys.stderr.isatty())
    try:
        written = render_job(job, lambda done, t, sec, n: progress.update(done, t, sec * 1e3, n))
    except KeyboardInterrupt:
        progress.close()
        fail(f"interrupted; the pictures in {job.out} are whole, an older movie.mp4 is untouched", 130)
    progress.close()
    pictures = len(job.frames)
    typer.echo(f"wrote {pictures} picture{'s' * (pictures > 1)} to {job.out}"
               + "".join(f", {p.name}" for p in written if not p.stem.isdigit()))


@app.command()
def view(
    run_dir: Path = typer.Argument(..., help="Output folder of `meniscus run` (finished, stopped or still running)."),
    port: int = typer.Option(8080, "--port", help="Port of the viewer (0: any free one)."),
    no_browser: bool = typer.Option(False, "--no-browser", help="Only print the viewer's address."),
) -> None:
    """Show RUN_DIR in the browser (the view extra) until Ctrl-C: particles, solids, a timeline,
    colours by speed, density or wetness. Frames a run is still writing are added as they appear."""
    require("view")
    from meniscus.view import RunWatch, ViewError

    try:
        RunWatch(run_dir)  # a folder that is not a run is refused before a server starts
    except ViewError as exc:
        fail(str(exc))
    viewer = _start_viewer(port, no_browser=True)
    try:  # a Ctrl-C from here on, however soon it comes, ends the viewer cleanly
        viewer.show(run_dir)
        typer.echo(f"showing {run_dir}; Ctrl-C to end", err=True)
        if not no_browser:
            viewer.open_browser()
        _sleep_forever()
    except KeyboardInterrupt:
        pass
    except ViewError as exc:
        fail(str(exc))
    finally:
        viewer.close()


@app.command()
def bench(
    device: str = typer.Option("cpu", "--device", help="cpu, cuda or auto."),
    max_particles: int = typer.Option(100_000, "--max-particles", help="Largest case of the particle scaling (up to 1e6)."),
    max_triangles: int = typer.Option(1_000_000, "--max-triangles", help="Largest case of the triangle scaling."),
    steps: int = typer.Option(5, "--steps", help="Timed steps per case (after warm-up steps); with --against, per round."),
    only: Optional[str] = typer.Option(None, "--only", help="Run only the cases whose name starts with one of these "
                                                          "comma-separated prefixes ('droplet', 'teardrops', "
                                                          "'particles', 'triangles', 'teardrops when_moved', ...)."),
    graph: str = typer.Option("auto", "--graph", help="Steps captured as graphs: auto, on or off (simulation.graph)."),
    threads: Optional[int] = typer.Option(None, "--threads", help="CPU threads (default: one per usable core)."),
    against: Optional[Path] = typer.Option(None, "--against", help="Another checkout of meniscus: each case is run "
                                                                   "in both, alternated in one run, and the ratio "
                                                                   "of their times printed (other / this)."),
    rounds: int = typer.Option(6, "--rounds", help="With --against: blocks of --steps steps per tree and case."),
    out: Optional[Path] = typer.Option(None, "--out", help="Also write the results to this JSON file."),
) -> None:
    """Time a step: the droplet, drops on the teardrops face, and the cost against particle count and
    against triangle count; or compare with another checkout (--against)."""
    import json

    from meniscus.bench import BenchError, check_tree, compare, run as run_bench, select, cases
    from meniscus.scene import SceneError
    from meniscus.simulation import resolve_device

    if steps < 1:
        fail(f"--steps: expected a number >= 1, got {steps}")
    if rounds < 1:
        fail(f"--rounds: expected a number >= 1, got {rounds}")
    if threads is not None and threads < 1:
        fail(f"--threads: expected a number >= 1, got {threads}")
    if graph not in ("auto", "on", "off"):
        fail(f"--graph: expected auto, on or off, got {graph!r}")
    _check_device(device)
    if not select(cases(max_particles, max_triangles), only):
        fail(f"--only {only!r}: no case's name starts with it (see `meniscus bench --help`)")
    try:
        resolved = resolve_device(device)
        tree = None if against is None else check_tree(against)
    except (SceneError, BenchError) as exc:
        fail(str(exc))

    def report(row: dict) -> None:
        typer.echo(f"{row['case']:<34} {row['particles']:>8} particles {row['triangles']:>8} triangles "
                   f"{row['ms_per_step']:>9.2f} ms/step {row['ms_per_frame']:>9.1f} ms/frame "
                   f"{row['particle_steps_per_second']:>10} particle-steps/s  {row['iterations_per_step']:>5.2f} it/step "
                   f"{row['peak_rss_mib']:.0f} MiB")

    def report_ratio(row: dict) -> None:
        typer.echo(f"{row['case']:<34} this {row['this_ms_per_step']:>9.2f} ms/step ({row['this_iterations_per_step']:.2f} it) "
                   f"other {row['other_ms_per_step']:>9.2f} ms/step ({row['other_iterations_per_step']:.2f} it)  "
                   f"other/this {row['ratio']:.3f} (rounds {row['round_ratio_min']:.3f}-{row['round_ratio_max']:.3f})")

    if tree is None:
        rows = run_bench(resolved, max_particles, max_triangles, steps, only, report, graph, threads=threads)
    else:
        try:
            rows = compare(tree, resolved, max_particles, max_triangles, steps, only, report_ratio, graph,
                           threads=threads, rounds=rounds)
        except BenchError as exc:
            fail(str(exc), 1)
    if out is not None:
        out.write_text(json.dumps(rows, indent=2))


def main() -> None:
    app()


if __name__ == "__main__":
    main()
