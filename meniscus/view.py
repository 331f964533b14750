"""The live viewer: a run folder in the browser (`meniscus view DIR`, `meniscus run ... --view`).

A viser server (the `view` extra) runs in background threads and shows the particles as round
points one particle spacing wide, the solids as meshes, a timeline over the frames with play, and
colours by speed or density (particles) and by wetness (solids written per frame with it). It reads
only the files of the run folder, so a finished run, an interrupted one and one still being written
are shown alike: the folder is listed again every `WATCH_SECONDS`, and frames that appear are put on
the timeline (followed when the timeline stands at the newest frame). Frames are read and sent only
while a browser is connected, so a run whose viewer nobody watches pays one folder listing per tick.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import threading
import webbrowser
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from meniscus.io.ply import columns, read_mesh, read_particles
from meniscus.io.run_folder import ExportError, SolidFiles, load_run, numbered_plys
from meniscus.scene import SceneModel

WATCH_SECONDS = 0.5  # how often the folder is listed for new frames
PLAY_FPS = 30.0  # playback rate cap: a frame sent per tick to every browser
STOP_SECONDS = 5.0  # the longest a Ctrl-C waits for the server to close its connections
SOLID_RGB = np.array([168, 161, 148], np.uint8)  # dry solids, the render's default albedo
WET_RGB = np.array([40, 70, 120], np.uint8)  # wetness 1: darker and bluer, as a wet surface looks
PLAIN_RGB = np.array([70, 130, 220], np.uint8)  # particles when not coloured by a quantity

# a dark-blue -> teal -> yellow ramp (lightness rises monotonically, so it reads in grey too)
_RAMP = np.array([[40, 30, 110], [35, 95, 170], [30, 155, 160], [110, 200, 100], [250, 225, 40]], float)


class ViewError(ValueError):
    """The viewer cannot start (not a run folder, the port taken); the message is one line."""


def ramp(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """Values mapped to RGB (uint8) on _RAMP, `low` the first colour and `high` the last."""
    t = np.clip((np.asarray(values, float) - low) / max(high - low, 1e-12), 0.0, 1.0) * (len(_RAMP) - 1)
    k = np.minimum(t.astype(int), len(_RAMP) - 2)
    f = (t - k)[:, None]
    return ((1 - f) * _RAMP[k] + f * _RAMP[k + 1]).round().astype(np.uint8)


def ramp_css() -> str:
    """The ramp as a CSS gradient, for the legend."""
    return ", ".join(f"rgb({r:.0f},{g:.0f},{b:.0f})" for r, g, b in _RAMP)


@dataclass(frozen=True)
class Frame:
    """One particle frame as the viewer uses it."""

    positions: np.ndarray  # (N, 3) float32
    speed: np.ndarray  # (N,) m/s
    density: np.ndarray  # (N,) kg/m^3


def read_frame(path: Path) -> Frame:
    data = read_particles(path)
    velocities = columns(data, ("vx", "vy", "vz"))
    return Frame(columns(data).astype(np.float32), np.linalg.norm(velocities, axis=1), data["density"].copy())


class RunWatch:
    """A run folder's frames and solids, listed again on `refresh` as a run adds frames."""

    def __init__(self, folder: Path) -> None:
        try:
            run = load_run(folder)  # the same checks, and lines, as export and render
        except ExportError as exc:
            raise ViewError(str(exc)) from None
        self.folder = run.path
        self.settings: SceneModel = run.settings
        self.frames: dict[int, Path] = run.frames
        self.solids: list[SolidFiles] = run.solids

    @property
    def last(self) -> int:
        return max(self.frames)

    def refresh(self) -> bool:
        """List the folder again; True when the files changed (frames added, or dropped by a resume).

        The solids are listed too: a frame's solid files are written just after its particles, so
        one listing can find the particles of the newest frame without its solids."""
        frames = numbered_plys(self.folder / "particles")
        solids = [SolidFiles(s.name, s.mesh, numbered_plys(self.folder / "solids" / s.name)) for s in self.solids]
        if not frames or (frames.keys() == self.frames.keys() and solids == self.solids):
            return False
        self.frames, self.solids = frames, solids
        return True

    def solid(self, solid: SolidFiles, frame: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The solid at `frame`: vertices, faces and its wetness (None when the run does not track it)."""
        per_frame = solid.frames.get(frame)
        if per_frame is None and solid.frames:  # written per frame but not (yet) at this one: the nearest before
            earlier = [k for k in solid.frames if k <= frame]
            per_frame = solid.frames[max(earlier)] if earlier else None
        vertices, faces, fields = read_mesh(per_frame or solid.mesh)
        return vertices, faces, fields.get("wetness")


def _has_display() -> bool:
    """Whether a graphical browser can open: without a display, Python's webbrowser falls back to a
    text browser in the terminal the run is printing to, which is worse than printing the address."""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Viewer:
    """The viser server and its controls; `show(folder)` puts a run folder on it.

    Made before the run folder is (re)written, so that `run --view` refuses a taken port before it
    simulates anything; the folder comes with `show` once the run has written its set-up and frame 0."""

    def __init__(self, port: int = 8080, host: str = "127.0.0.1") -> None:
        import viser

        with contextlib.redirect_stdout(io.StringIO()):  # viser's own lines: stdout is the command's output
            self.server = viser.ViserServer(host=host, port=port, label="meniscus", verbose=False)
        if port and self.server.get_port() != port:  # viser moves on to the next free port; here that would be a surprise
            self._stop_server()
            raise ViewError(f"--port {port}: already in use (another viewer or program); pick another with --port")
        self.url = f"http://{host}:{self.server.get_port()}"
        self.run: RunWatch | None = None
        self._lock = threading.RLock()  # one frame put on the scene at a time, from any thread
        self._stop = threading.Event()
        self._playing = threading.Event()
        self._threads: list[threading.Thread] = []
        self._shown: int | None = None
        self._newest: int | None = None  # the newest frame when the timeline was last updated
        self.points = None  # the particles' viser handle, once a frame is shown
        self._solid_handles: dict[str, object] = {}
        self._static_solids: set[str] = set()
        server = self.server
        server.gui.configure_theme(show_share_button=False, control_width="medium")
        server.scene.set_up_direction("+z")
        self._info = server.gui.add_markdown("waiting for the run's first frame")
        self._frame = server.gui.add_slider("frame", min=0, max=1, step=1, initial_value=0, disabled=True)
        self._play = server.gui.add_button("Play", disabled=True)
        self._fps = server.gui.add_slider("frames/s", min=1.0, max=60.0, step=1.0, initial_value=PLAY_FPS)
        self._colour = server.gui.add_dropdown("particles", ("speed", "density", "plain"), initial_value="speed")
        self._solid_colour = server.gui.add_dropdown("solids", ("plain",), initial_value="plain", visible=False)
        self._legend = server.gui.add_html("")
        self._frame.on_update(lambda _: self._show_frame(self._frame.value))
        self._colour.on_update(lambda _: self._show_frame(self._frame.value, force=True))
        self._solid_colour.on_update(lambda _: self._show_frame(self._frame.value, force=True, solids=True))
        self._play.on_click(lambda _: self._toggle_play())
        server.on_client_connect(lambda _: self._show_frame(self._frame.value, force=True, solids=True))

    # --- the run ------------------------------------------------------------------------------

    def show(self, folder: Path) -> None:
        """Put the run in `folder` on the page and follow it as frames are added."""
        run = RunWatch(folder)
        with self._lock:
            self.run = run
            self._shown = self._newest = None
            self._static_solids.clear()
            d0 = run.settings.simulation.particle_spacing
            first = read_frame(run.frames[min(run.frames)])
            self._place_camera(first.positions, d0)
            if any(s.frames and "wetness" in read_mesh(next(iter(s.frames.values())))[2] for s in run.solids):
                self._solid_colour.options = ("wetness", "plain")
                self._solid_colour.value = "wetness"
                self._solid_colour.visible = True
            self._update_timeline(jump=True)  # a finished run opens at its end, a running one follows
            self._frame.disabled = False
            self._play.disabled = False
        self._start(self._watch)
        self._start(self._player)
        self._show_frame(self._frame.value, force=True, solids=True)

    @property
    def shown(self) -> int | None:
        """The frame on the page now (None until a browser has connected)."""
        return self._shown

    def set_frame(self, frame: int) -> None:
        """Move the timeline to `frame`, as its slider does."""
        self._frame.value = frame

    def set_colour(self, mode: str) -> None:
        """Colour the particles by "speed", "density" or "plain", as the dropdown does."""
        self._colour.value = mode

    def _place_camera(self, positions: np.ndarray, d0: float) -> None:
        """Look at the liquid from the front (-y) and above, far enough that it fills about a third of the view.

        Set as the pose of browsers that connect later (and of Reset View), and moved to in those
        already connected: a page opened before the run started looks at viser's default place, metres off."""
        low, high = positions.min(axis=0), positions.max(axis=0)
        centre = 0.5 * (low + high)
        size = max(float(np.max(high - low)), 20 * d0)
        eye = centre + size * np.array([0.0, -2.0, 1.0])
        for camera in (self.server.initial_camera, *(c.camera for c in self.server.get_clients().values())):
            camera.look_at = tuple(centre)
            camera.position = tuple(eye)
            camera.near = 0.02 * size

    def _update_timeline(self, jump: bool) -> None:
        """The slider over the frames on disk; at the newest frame it moves on with the run."""
        run = self.run
        at_end = self._newest is None or self._frame.value >= self._newest
        self._newest = run.last
        self._frame.min, self._frame.max = min(run.frames), max(run.last, min(run.frames) + 1)
        if jump and at_end:
            self._frame.value = run.last
        elif self._frame.value not in run.frames:
            self._frame.value = min(run.frames, key=lambda k: abs(k - self._frame.value))

    # --- drawing ------------------------------------------------------------------------------

    def _watched(self) -> bool:
        return bool(self.server.get_clients())

    def _show_frame(self, frame: int, force: bool = False, solids: bool = False) -> None:
        """Put `frame` on the scene (skipped while no browser is connected: nothing would see it)."""
        with self._lock:
            run = self.run
            if run is None or frame not in run.frames or not self._watched():
                return
            if frame == self._shown and not force:
                return
            try:
                data = read_frame(run.frames[frame])
                self._draw_particles(data, run.settings.simulation.particle_spacing)
                self._draw_solids(frame, redraw=solids)
            except (OSError, ValueError):  # a file dropped by a resume or a re-run: the next listing sorts it out
                return
            self._shown = frame
            time_s = frame / run.settings.simulation.frame_rate
            self._info.content = (f"**{run.folder.resolve().name}**: frame {frame} of {run.last}, t = {time_s:.3f} s, "
                                  f"{len(data.positions)} particles")

    def _draw_particles(self, data: Frame, d0: float) -> None:
        mode = self._colour.value
        if mode == "plain" or len(data.positions) == 0:
            colours, legend = np.tile(PLAIN_RGB, (len(data.positions), 1)), ""
        else:  # the range of this frame, outliers aside: a few fast splashes would leave the rest one colour
            values, unit = (data.speed, "m/s") if mode == "speed" else (data.density, "kg/m³")
            low, high = (0.0 if mode == "speed" else float(np.percentile(values, 1))), float(np.percentile(values, 99))
            colours, legend = ramp(values, low, high), self._legend_html(mode, low, high, unit)
        with self.server.atomic():
            if self.points is not None and len(self.points.points) == len(data.positions):
                self.points.points = data.positions
                self.points.colors = colours
            else:  # first frame, or the count changed (emitters, sinks): a new node of the same name
                self.points = self.server.scene.add_point_cloud(
                    "/particles", data.positions, colours, point_size=d0,
                    point_shape="circle", precision="float32", point_shading="gradient")
        if self._solid_colour.value == "wetness":
            dry, wet = (f"rgb({r},{g},{b})" for r, g, b in (SOLID_RGB, WET_RGB))
            legend += (f'<div style="font-size:0.8em;padding:0.4em 0.5em 0">solids, wetness'
                       f'<div style="height:0.8em;border-radius:3px;background:linear-gradient(to right, {dry}, {wet})">'
                       f'</div><div style="display:flex;justify-content:space-between"><span>0 (dry)</span>'
                       f'<span>1</span></div></div>')
        self._legend.content = legend

    @staticmethod
    def _legend_html(name: str, low: float, high: float, unit: str) -> str:
        return (f'<div style="font-size:0.8em;padding:0 0.5em">{name}, {"0" if name == "speed" else "1st percentile"} '
                f'to 99th percentile of this frame'
                f'<div style="height:0.8em;border-radius:3px;background:linear-gradient(to right, {ramp_css()})"></div>'
                f'<div style="display:flex;justify-content:space-between"><span>{low:.4g}</span>'
                f'<span>{high:.4g} {unit}</span></div></div>')

    def _draw_solids(self, frame: int, redraw: bool) -> None:
        """Solids that move or get wet are sent each frame; the others once (or on a colour change)."""
        import trimesh

        wet_colours = self._solid_colour.value == "wetness"
        for solid in self.run.solids:
            if not solid.frames and solid.name in self._static_solids and not redraw:
                continue
            vertices, faces, wetness = self.run.solid(solid, frame)
            if wet_colours and wetness is not None:
                colours = ((1 - wetness[:, None]) * SOLID_RGB + wetness[:, None] * WET_RGB).round()
            else:
                colours = np.broadcast_to(SOLID_RGB, vertices.shape)
            mesh = trimesh.Trimesh(vertices, faces, vertex_colors=np.column_stack(
                [colours, np.full(len(vertices), 255)]).astype(np.uint8), process=False)
            self._solid_handles[solid.name] = self.server.scene.add_mesh_trimesh(f"/solids/{solid.name}", mesh)
            if not solid.frames:
                self._static_solids.add(solid.name)

    # --- threads ------------------------------------------------------------------------------

    def _start(self, target) -> None:  # noqa: ANN001
        thread = threading.Thread(target=target, daemon=True, name=f"meniscus-view-{target.__name__}")
        thread.start()
        self._threads.append(thread)

    def _watch(self) -> None:
        while not self._stop.wait(WATCH_SECONDS):
            with self._lock:
                try:
                    changed = self.run.refresh()
                except OSError:  # the folder is being replaced: try again next tick
                    continue
                if not changed:
                    continue
                before = self._shown
                self._update_timeline(jump=not self._playing.is_set())  # draws the newest frame when it follows
                if self._shown == before:  # drawn again: its solids' files may have come only now
                    self._show_frame(self._frame.value, force=True)

    def _toggle_play(self) -> None:
        if self._playing.is_set():
            self._playing.clear()
            self._play.label = "Play"
        else:
            if self._frame.value >= self.run.last:
                self._frame.value = min(self.run.frames)  # from the start again
            self._playing.set()
            self._play.label = "Pause"

    def _player(self) -> None:
        while not self._stop.is_set():
            if not self._playing.wait(0.2):
                continue
            with self._lock:
                later = [k for k in self.run.frames if k > self._frame.value]
                if later:
                    self._frame.value = min(later)
            if not later:  # at the newest frame: stop there
                self._toggle_play()
            self._show_frame(self._frame.value)
            self._stop.wait(1.0 / max(self._fps.value, 1.0))

    def open_browser(self) -> None:
        if _has_display():
            webbrowser.open(self.url)

    def close(self) -> None:
        """Stop the threads and the server (also from a Ctrl-C in the main thread)."""
        self._stop.set()
        self._playing.set()  # wake the player so that it sees the stop
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._stop_server()

    def _stop_server(self) -> None:
        """Stop the server, waiting at most STOP_SECONDS: its event loop runs on a daemon thread, so
        a stop that hangs on a connection closing (seen once on a loaded machine) does not keep the
        process from exiting."""
        def stop() -> None:
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()

        stopping = threading.Thread(target=stop, daemon=True)
        stopping.start()
        stopping.join(STOP_SECONDS)

