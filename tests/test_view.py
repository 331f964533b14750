"""`meniscus view` and `run --view`: the server starts, serves its page and the run's frames as they
are on disk, follows frames a run adds, ends on Ctrl-C, and refuses bad input in one line.

The run folders are made here with the project's own writers (three frames of a few particles and a
floor that gets wet), so no simulation runs except in the one `run --view` test."""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from meniscus.cli import app
from meniscus.io.ply import read_positions, write_mesh, write_particles
from tests.helpers import SMALL_SCENE

viser = pytest.importorskip("viser", reason="the view extra is not installed")

from meniscus.view import RunWatch, Viewer, ramp  # noqa: E402  (after the skip: it needs viser)

FLOOR = (np.array([[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]]),
         np.array([[0, 1, 2], [0, 2, 3]]))


def write_frame(folder: Path, frame: int, count: int) -> np.ndarray:
    """Frame `frame` of `count` particles at made-up places; returns the positions written."""
    rng = np.random.default_rng(frame)
    positions = rng.uniform(-0.01, 0.01, (count, 3)) + [0.0, 0.0, 0.012]
    velocities = rng.normal(0.0, 0.1 * (frame + 1), (count, 3))
    write_particles(folder / "particles" / f"{frame:05d}.ply", positions, velocities, rng.uniform(990, 1010, count))
    wetness = np.clip(np.array([0.0, 0.3, 0.6, 1.0]) * frame / 2, 0, 1)
    write_mesh(folder / "solids" / "floor" / f"{frame:05d}.ply", *FLOOR, {"wetness": wetness})
    return positions


@pytest.fixture()
def run_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "run"
    (folder / "particles").mkdir(parents=True)
    (folder / "solids" / "floor").mkdir(parents=True)
    (folder / "scene.toml").write_text(SMALL_SCENE)
    write_mesh(folder / "solids" / "floor.ply", *FLOOR)
    for frame, count in enumerate((50, 50, 60)):  # the count changes, as with an emitter
        write_frame(folder, frame, count)
    return folder


@pytest.fixture()
def viewer(run_dir: Path, monkeypatch):
    """A viewer on `run_dir` that draws as if a browser were connected (the browser test has a real one)."""
    monkeypatch.setattr(Viewer, "_watched", lambda self: True)
    shown = Viewer(port=0)
    shown.show(run_dir)
    yield shown
    shown.close()


def _until(condition, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.05)
    return True


def test_serves_the_page_and_the_frames_on_disk(viewer: Viewer, run_dir: Path):
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+", viewer.url) and not viewer.url.endswith(":0")
    with urllib.request.urlopen(viewer.url, timeout=10) as page:
        assert page.status == 200 and b"<html" in page.read().lower()
    assert viewer.shown == 2  # a finished run opens at its newest frame
    for frame in (2, 0, 1):
        viewer.set_frame(frame)
        expected = read_positions(run_dir / "particles" / f"{frame:05d}.ply")
        assert viewer.shown == frame and viewer.points.points.shape == expected.shape
        np.testing.assert_array_equal(viewer.points.points, expected.astype(np.float32))
    assert len(viewer.points.points) == 50


def test_colours_follow_the_chosen_quantity(viewer: Viewer):
    by_speed = viewer.points.colors.copy()
    assert len(np.unique(by_speed, axis=0)) > 10  # a spread of colours, not one
    viewer.set_colour("density")
    assert not np.array_equal(viewer.points.colors, by_speed)
    viewer.set_colour("plain")
    assert len(np.unique(viewer.points.colors, axis=0)) == 1
    assert np.array_equal(ramp(np.array([0.0, 1.0]), 0.0, 1.0)[0], [40, 30, 110])


def test_solids_and_their_wetness(viewer: Viewer, run_dir: Path):
    watch = RunWatch(run_dir)
    (floor,) = watch.solids
    vertices, faces, wetness = watch.solid(floor, 2)
    np.testing.assert_allclose(vertices, FLOOR[0], atol=1e-7)
    np.testing.assert_allclose(wetness, [0.0, 0.3, 0.6, 1.0], atol=1e-6)
    assert "floor" in viewer._solid_handles
    assert viewer._solid_colour.options == ("wetness", "plain") and viewer._solid_colour.value == "wetness"


def test_new_frames_are_picked_up(viewer: Viewer, run_dir: Path):
    expected = write_frame(run_dir, 3, 70)
    assert _until(lambda: viewer.shown == 3), "frame 3 was not shown"  # it stood at the newest: it follows
    np.testing.assert_array_equal(viewer.points.points, expected.astype(np.float32))
    viewer.set_frame(1)
    write_frame(run_dir, 4, 70)
    assert _until(lambda: viewer._frame.max == 4)
    time.sleep(0.2)
    assert viewer.shown == 1  # looking at an older frame: the timeline grows, the view stays


def test_a_frames_solids_written_after_its_particles_are_listed_too(run_dir: Path):
    watch = RunWatch(run_dir)
    write_frame(run_dir, 3, 70)
    (run_dir / "solids" / "floor" / "00003.ply").unlink()  # as a listing between the two writes finds it
    assert watch.refresh() and watch.last == 3 and 3 not in watch.solids[0].frames
    np.testing.assert_allclose(watch.solid(watch.solids[0], 3)[2], [0.0, 0.3, 0.6, 1.0], atol=1e-6)  # frame 2's
    write_frame(run_dir, 3, 70)
    assert watch.refresh() and 3 in watch.solids[0].frames
    assert not watch.refresh()  # nothing new


def test_play_runs_to_the_newest_frame_and_stops(viewer: Viewer):
    viewer.set_frame(0)
    viewer._toggle_play()  # the Play button
    assert _until(lambda: viewer.shown == 2 and viewer._play.label == "Play")


def test_an_unwatched_viewer_reads_no_frame(run_dir: Path):
    unwatched = Viewer(port=0)
    try:
        unwatched.show(run_dir)
        write_frame(run_dir, 3, 70)
        assert _until(lambda: unwatched._frame.max == 3)
        assert unwatched.shown is None and unwatched.points is None
    finally:
        unwatched.close()


def _error_line(result) -> str:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and len(result.stderr.splitlines()) == 1, result.stderr
    return result.stderr.strip()


def test_bad_input_is_one_line(run_dir: Path, tmp_path: Path):
    assert _error_line(CliRunner().invoke(app, ["view", str(tmp_path / "nothing")])) == \
        f"error: {tmp_path / 'nothing'}: not a run folder (no scene.toml)"
    result = CliRunner().invoke(app, ["run", str(run_dir / "scene.toml"), "--out", str(tmp_path / "out"), "--port", "9"])
    assert _error_line(result) == "error: --port and --no-browser go with --view"
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = CliRunner().invoke(app, ["view", str(run_dir), "--port", str(port), "--no-browser"])
        assert _error_line(result).startswith(f"error: --port {port}: already in use")
        result = CliRunner().invoke(app, ["run", str(run_dir / "scene.toml"), "--out", str(tmp_path / "out"),
                                          "--view", "--port", str(port), "--no-browser"])
        assert _error_line(result).startswith(f"error: --port {port}: already in use")
        assert not (tmp_path / "out").exists()  # refused before the run touched anything


def _start(*args: str) -> subprocess.Popen:
    """The command in a process of its own, Ctrl-C handled as in a terminal: a child inherits an
    ignored or blocked SIGINT (which a library loaded earlier in a full pytest run can leave), and
    Python then never raises KeyboardInterrupt."""
    return subprocess.Popen([sys.executable, "-m", "meniscus", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=_terminal_sigint)


def _terminal_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _read_until(process: subprocess.Popen, pattern: str, timeout: float = 300.0) -> re.Match:
    end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < end:
        line = process.stderr.readline()
        if not line and process.poll() is not None:
            break
        seen.append(line)
        if match := re.search(pattern, line):
            return match
    process.kill()
    raise AssertionError(f"no line matching {pattern!r}; got: {''.join(seen)}")


def test_view_ends_cleanly_on_ctrl_c(run_dir: Path):
    process = _start("view", str(run_dir), "--port", "0", "--no-browser")
    url = _read_until(process, r"viewer at (http://\S+)").group(1)
    _read_until(process, r"Ctrl-C to end")
    with urllib.request.urlopen(url, timeout=10) as page:
        assert page.status == 200
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 0 and out == "" and "Traceback" not in err, err


def test_run_with_view_serves_while_running_and_stays_until_ctrl_c(tmp_path: Path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL_SCENE)
    out = tmp_path / "out"
    process = _start("run", str(scene), "--out", str(out), "--view", "--port", "0", "--no-browser")
    url = _read_until(process, r"viewer at (http://\S+)").group(1)
    with urllib.request.urlopen(url, timeout=10) as page:
        assert page.status == 200
    _read_until(process, r"run completed; the viewer stays at http://")
    process.send_signal(signal.SIGINT)
    stdout, err = process.communicate(timeout=30)
    assert process.returncode == 0, err
    assert "Traceback" not in err and stdout.startswith("wrote 2 frames")
    assert sorted(p.name for p in (out / "particles").glob("*.ply")) == ["00000.ply", "00001.ply", "00002.ply"]


def test_the_page_draws_in_headless_chromium(run_dir: Path, tmp_path: Path):
    from tools import viewer_screenshot as shot

    if not shot.has_browser():
        pytest.skip("no Chromium for Playwright (e.g. apt-get install chromium; pip install playwright)")
    from PIL import Image

    viewer = Viewer(port=0)  # a real connection this time: nothing stands in for the browser
    try:
        viewer.show(run_dir)
        with shot.page(viewer.url, (800, 600)) as tab:
            shot.wait_drawn(viewer, tab)
            assert viewer.shown == 2 and tab.get_by_text("frame 2 of 2").is_visible()
            np.testing.assert_array_equal(viewer.points.points, read_positions(run_dir / "particles" / "00002.ply"))
            shot.capture(tab, tmp_path / "page.png")
    finally:
        viewer.close()
    pixels = np.asarray(Image.open(tmp_path / "page.png").convert("RGB")).astype(int)
    scene = pixels[:, : 800 - 340]  # left of the control panel
    # the ramp's colours (blue to yellow: far from grey) where the particles are drawn
    coloured = (scene.max(axis=2) - scene.min(axis=2)) > 60
    assert coloured.mean() > 0.002, f"only {coloured.mean():.4%} of the scene is coloured: nothing drawn?"
