"""Runs that go wrong: unstable states stop with exit 3; killed runs resume bit-for-bit; runs repeat exactly."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import warp as wp

from meniscus.backend.parallel import chunk_item
from meniscus.health import SimulationUnstable
from meniscus.io.ply import read_particles
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from tests.helpers import meniscus

# a small drop with cohesion on a plate with adhesion: every term of the objective is exercised
DROP = """
[simulation]
frames = 8
device = "cpu"
[surface_tension]
cohesion = 0.05
[output]
checkpoint_every = 2
[[fluid]]
shape = "sphere"
particles = 150
center = [0.0, 0.0, 0.02]
[[solid]]
name = "plate"
shape = "plane"
size = [0.1, 0.1]
adhesion = 0.05
"""


@pytest.fixture()
def drop(tmp_path: Path) -> Path:
    path = tmp_path / "drop.toml"
    path.write_text(DROP)
    return path


def frame_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "particles").glob("*"))}


def test_a_free_fall_faster_than_the_longest_step_runs_on_shorter_steps(drop: Path, tmp_path: Path):
    """A drop falling at 300 m/s^2 moves more than a kernel support per step of 1/1020 s after 0.04 s:
    the step adapts (solver.cfl), the run completes with finite frames and lands them on the frame
    times, and each frame's steps are halved just as often as the fall's speed needs."""
    out = tmp_path / "fast"
    res = meniscus("run", str(drop), "--out", str(out), "--set", "simulation.gravity=[0.0, 0.0, -300.0]",
                   "--set", "solid=[]", "--set", "domain={min = [-1.0, -1.0, -3.0], max = [1.0, 1.0, 1.0]}",
                   "--frames", "6")
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["frames"] == 6 and summary["left_domain"] == 0
    h, dt = 0.012, summary["time_step"]
    assert summary["shortest_time_step"] < dt
    steps = 0
    for frame in range(6):  # the speed a frame may reach: 300 m/s^2 (frame + 1) / 60; cfl 0.4 h a step
        reach = 300.0 * (frame + 1) / 60.0
        level = 0
        while reach * dt / 2**level > 0.4 * h:
            level += 1
        steps += 17 * 2**level
    assert summary["steps"] == steps
    assert summary["shortest_time_step"] == pytest.approx(dt / 2**level)
    for name in frame_bytes(out):
        assert np.isfinite(read_particles(out / "particles" / name)["z"]).all()


def test_liquid_too_fast_for_the_smallest_step_stops_with_exit_3_and_keeps_its_frames(drop: Path, tmp_path: Path):
    out = tmp_path / "fast"
    res = meniscus("run", str(drop), "--out", str(out), "--set", "simulation.gravity=[0.0, 0.0, -300.0]",
                   "--set", "solid=[]", "--set", "solver.min_time_step=0.0004", "--frames", "6",
                   "--set", "domain={min = [-1.0, -1.0, -3.0], max = [1.0, 1.0, 1.0]}")
    assert res.returncode == 3, res.stderr
    said = [line for line in res.stderr.splitlines() if not line.startswith("frame ")]  # progress aside
    assert len(said) == 1 and said[0].startswith("error: ") and "solver.min_time_step" in said[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "unstable" and summary["problem"]["problem"] == "too fast for the smallest time step"
    # the second frame, reaching 10 m/s, needs steps of 0.245 ms (a quarter of 1/1020 s), below 0.4 ms
    assert summary["frames"] == 1 and summary["problem"]["frame"] == 2
    assert sorted(frame_bytes(out)) == ["00000.ply", "00001.ply"]


def test_a_run_whose_step_length_changes_resumes_to_the_same_frames(drop: Path, tmp_path: Path):
    """Frames computed on halved steps, continued from a checkpoint, repeat bit for bit."""
    fast = ["--set", "simulation.gravity=[0.0, 0.0, -300.0]", "--set", "solid=[]",
            "--set", "domain={min = [-1.0, -1.0, -3.0], max = [1.0, 1.0, 1.0]}"]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert meniscus("run", str(drop), "--out", str(whole), *fast, "--frames", "5").returncode == 0
    assert meniscus("run", str(drop), "--out", str(cut), *fast, "--frames", "2").returncode == 0
    assert meniscus("run", "--resume", str(cut), "--frames", "5").returncode == 0
    assert frame_bytes(cut) == frame_bytes(whole)
    assert json.loads((whole / "summary.json").read_text())["shortest_time_step"] < 0.0005


def test_particles_that_leave_the_domain_are_removed_counted_and_warned_of_once(drop: Path, tmp_path: Path):
    """A drop falling off a plate leaves the default domain (the box round the solids and the fluid,
    padded by its largest extent) through its floor: those particles are removed at a frame's end,
    counted in summary.json, one warning line says so, and [domain] sets the box."""
    out = tmp_path / "off"
    res = meniscus("run", str(drop), "--out", str(out), "--set", "fluid[0].center=[0.2, 0.0, 0.02]", "--frames", "20")
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert -0.3 < summary["domain"]["min"][2] < -0.2  # the plate at z = 0, less the box's largest extent
    assert summary["left_domain"] == 150 and summary["particles"] == 0
    assert res.stderr.count("left the simulation domain") == 1
    kept = tmp_path / "kept"
    res = meniscus("run", str(drop), "--out", str(kept), "--set", "fluid[0].center=[0.2, 0.0, 0.02]", "--frames", "20",
                   "--set", "domain={min = [-1.0, -1.0, -10.0], max = [1.0, 1.0, 1.0]}")
    assert res.returncode == 0 and "left the simulation domain" not in res.stderr
    assert json.loads((kept / "summary.json").read_text())["left_domain"] == 0


def test_non_finite_and_compressed_states_are_caught_within_one_step(drop: Path):
    sim = Simulation(Scene.load(drop))
    x = sim.positions()
    x[7] = np.nan
    sim.x.assign(x)
    with pytest.raises(SimulationUnstable) as err:
        sim.step()
        sim.advance(1)
    assert err.value.report["problem"] == "non-finite" and err.value.report["step"] == 1

    sim = Simulation(Scene.load(drop))
    centre = sim.positions().mean(axis=0)
    sim.x.assign(centre + 0.5 * (sim.positions() - centre))  # eight times the rest density
    with pytest.raises(SimulationUnstable) as err:
        sim.advance(1)
    assert err.value.report["problem"] == "compressed" and err.value.report["step"] == 1


def test_runs_repeat_bit_for_bit_on_the_cpu(drop: Path, tmp_path: Path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert meniscus("run", str(drop), "--out", str(out), "--frames", "3").returncode == 0
    assert frame_bytes(a) == frame_bytes(b) and len(frame_bytes(a)) == 4


def test_a_run_killed_mid_way_resumes_to_the_same_frames(drop: Path, tmp_path: Path):
    # 40 frames, so that the run is still going when the kill comes after frame 5 (with the scene's 8,
    # a fast machine or a late poll let it finish first now and then)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert meniscus("run", str(drop), "--out", str(whole), "--frames", "40").returncode == 0
    proc = subprocess.Popen([sys.executable, "-m", "meniscus.cli", "run", str(drop), "--out", str(killed), "--frames", "40"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not (killed / "particles" / "00005.ply").exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    written = frame_bytes(killed)
    assert "00040.ply" not in written, "the run ended before it could be killed"
    for name, data in written.items():  # whatever was left is whole: the same bytes as the finished run
        if name.endswith(".ply.tmp"):
            continue  # a frame the kill cut short: never renamed into place, removed by the resume
        assert name.endswith(".ply") and data == frame_bytes(whole)[name]
    res = meniscus("run", "--resume", str(killed))
    assert res.returncode == 0, res.stderr
    assert frame_bytes(killed) == frame_bytes(whole)
    assert not list(killed.rglob("*.tmp"))
    summary = json.loads((killed / "summary.json").read_text())
    assert summary["resumed_from_frame"] % 2 == 0 and summary["frames"] == 40
    assert summary["steps"] == json.loads((whole / "summary.json").read_text())["steps"]


def test_resume_refuses_a_folder_without_a_run(tmp_path: Path):
    res = meniscus("run", "--resume", str(tmp_path))
    assert res.returncode == 2 and res.stderr.startswith("error: ") and res.stderr.count("\n") == 1


def test_resolving_a_resolved_scene_changes_nothing(drop: Path):
    import tomli_w

    first = Scene.load(drop, ["surface_tension.cohesion=0.07"]).resolved_dict()
    path = drop.with_name("resolved.toml")
    path.write_text(tomli_w.dumps(first))
    assert Scene.load(path).resolved_dict() == first


def test_threads_split_the_work_and_repeat_exactly():
    """On the CPU, particles are split over threads (meniscus.backend.parallel): the same thread count repeats
    bit for bit, and so do 1, 2 and 4 threads, whose sums are kept in the same rows (chunk_row);
    3 threads keep 6 rows, so they round differently, and the descent may stop one iteration
    earlier or later (measured: 11 against 12 in the first step): they agree to within the
    descent's tolerance after a step, a difference that grows as the drop moves."""
    scene = Scene.from_dict({
        "simulation": {"device": "cpu"}, "surface_tension": {"cohesion": 0.05},
        "fluid": [{"shape": "sphere", "particles": 1100, "center": [0.0, 0.0, 0.02]}],
        "solid": [{"shape": "plane", "size": [0.1, 0.1], "adhesion": 0.05}],
    })
    runs, early = {}, {}
    for key, threads in (("one", 1), ("two", 2), ("two again", 2), ("four", 4), ("three", 3)):
        sim = Simulation(scene, threads=threads)
        assert sim.launch.chunks(sim.count) == threads
        for step in range(12):
            sim.step()
            if step == 0:
                early[key] = sim.positions()
        runs[key] = sim.positions()
    assert np.array_equal(runs["two"], runs["two again"])
    assert np.array_equal(runs["one"], runs["two"]) and np.array_equal(runs["one"], runs["four"])
    assert np.abs(early["one"] - early["three"]).max() < 1e-3 * 0.005


def test_a_kernel_is_shared_between_threads_only_where_that_is_faster():
    """meniscus.backend.parallel.ShareChoice on made-up timings (seconds per particle): both ways tried,
    the faster kept, the other tried every EXPLORE_EVERY launches; one slow launch (the machine
    took the thread away) moves the estimate by DRIFT only, a lasting rise within a few launches."""
    from meniscus.backend.parallel import DRIFT, EXPLORE_EVERY, ShareChoice

    choice = ShareChoice()
    cost = {True: 3.0, False: 2.0}  # alone is faster

    def launch() -> bool:
        way = choice.shared()
        choice.learn(way, cost[way])
        return way

    first = [launch() for _ in range(4)]
    assert first == [True, True, False, False]  # each way twice (the first not timed)
    ways = [launch() for _ in range(3 * EXPLORE_EVERY)]
    assert ways.count(True) == 3 and choice.seconds == {True: 3.0, False: 2.0}  # alone, shared now and then
    choice.learn(False, 100.0)  # one launch far slower than the rest
    assert choice.seconds[False] == pytest.approx(2.0 * (1.0 + DRIFT))
    cost[False] = 4.0  # alone became slower for good
    ways = [launch() for _ in range(40)]
    assert not ways[0] and ways[-10:] == [True] * 10


def test_a_modelled_density_pass_learns_its_own_choice_of_threads():
    """With boundary models (solver.boundary_update other than every_iteration) the density pass
    integrates the triangles at a step's start and reads the models in its trials, a hundredth of
    the cost: the two learn their ways apart (parallel.Launcher's roles); exact throughout, one."""
    from meniscus.objective import total

    def roles(update: str) -> set[str]:
        sim = Simulation(Scene.load("droplet", [f'solver.boundary_update="{update}"']), threads=2)
        sim.advance(1)
        return {role for kernel, role in sim.launch.choices if kernel is total.density_energy}

    assert roles("every_step") == {"", "modelled"}
    assert roles("every_iteration") == {""}


@wp.kernel
def touch(a: wp.array(dtype=float), chunks: int, chunk: int):
    """Adds 1 to every particle's entry: a share run twice or not at all shows."""
    i = chunk_item(wp.tid(), chunk, chunks)
    a[i] = a[i] + 1.0


@pytest.mark.parametrize("spin", [True, False], ids=["spinning", "sleeping"])
@pytest.mark.parametrize("threads", [2, 4])
def test_helper_threads_run_every_share_once_also_after_sleeping(spin, threads, monkeypatch):
    """meniscus.backend.parallel.Crew: every share handed to a helper's native loop runs exactly once, also
    after the helper spun out and slept (a pause longer than its spin), and the launcher's helpers
    end when it is collected."""
    import gc

    from meniscus.backend import parallel

    # helpers spin where there is a core for each thread, else they sleep as soon as they are idle
    monkeypatch.setattr(parallel, "default_threads", lambda: threads if spin else 1)
    launch = parallel.Launcher("cpu", threads)
    assert (launch.crew.turns > 0) == spin
    n = 2196
    a = wp.zeros(n, dtype=float, device="cpu")
    for k in range(60):
        launch._shared(touch, n, [a], launch.chunks(n))  # every launch shared
        if k % 20 == 19:
            time.sleep(0.05)  # a spinning helper spins about 1 ms, then sleeps
    assert np.all(a.numpy() == 60.0)
    assert launch.crew.given[1:] == [60] * (threads - 1)
    helpers = launch.crew.helpers
    del launch
    gc.collect()
    for helper in helpers:
        helper.join(timeout=5.0)
        assert not helper.is_alive()


def test_a_launch_that_wakes_a_helper_teaches_the_share_choice_nothing():
    """Waking a sleeping helper costs more than most shares take (parallel.Crew): a shared launch
    that had to wake one is not timed (else a kernel launched alone for a while, whose helper then
    sleeps, would find sharing slow whenever it tried it again, and never share), and the next
    launch, with the helper spinning again, is. Whether a helper is still spinning when a launch
    comes depends on the machine's load, so outside the one launch after a long pause (when it has
    surely gone to sleep) the crew is made to report it spinning; every share runs on the real
    helper all the same."""
    from meniscus.backend.parallel import SPINNING, Launcher

    launch = Launcher("cpu", 2)
    hand, report = launch.crew.hand, {"awake": True}
    launch.crew.hand = lambda w, share: hand(w, share) if report["awake"] is None else (hand(w, share), True)[1]
    n = 2196
    a = wp.zeros(n, dtype=float, device="cpu")
    launch(touch, n, [a])  # the first launch packs the arguments: counted, not timed
    choice = next(iter(launch.choices.values()))
    assert choice.launches[True] == 1 and True not in choice.seconds
    time.sleep(0.05)  # the helper spins about 1 ms, then sleeps
    assert not launch.crew.view[16 + SPINNING]
    report["awake"] = None  # the crew's own answer: asleep
    launch(touch, n, [a])
    assert choice.launches[True] == 1  # woken: not learned
    report["awake"] = True
    launch(touch, n, [a])
    assert choice.launches[True] == 2 and True in choice.seconds
    assert np.all(a.numpy() == 3.0)


def test_an_unchecked_warp_version_runs_on_one_thread_with_a_warning(monkeypatch):
    """Helper threads call kernels at their entry points, whose layout is checked for some Warp
    versions only (parallel.DIRECT_CALL_VERSIONS): with another, one warning, one thread, and
    launches through Warp's own replay."""

    from meniscus.backend import parallel

    monkeypatch.setattr(parallel, "DIRECT_CALL_VERSIONS", ())
    with pytest.warns(RuntimeWarning, match="simulation.threads: helper threads need warp-lang"):
        launch = parallel.Launcher("cpu", 2)
    assert launch.threads == 1 and launch.crew is None and not launch.direct
    a = wp.zeros(300, dtype=float, device="cpu")
    launch(touch, 300, [a])
    assert np.all(a.numpy() == 1.0)


def test_chunks_cover_every_particle_once():
    from meniscus.backend.parallel import BLOCK, chunk_size

    for n in (1, BLOCK - 1, BLOCK, 3 * BLOCK + 5, 1000, 4097):
        for chunks in (1, 2, 3, 8):
            seen = [((t // BLOCK) * chunks + c) * BLOCK + t % BLOCK for c in range(chunks) for t in range(chunk_size(n, c, chunks))]
            assert sorted(seen) == list(range(n)), (n, chunks)
