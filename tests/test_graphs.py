"""Captured steps (meniscus.backend.graphs): a replayed graph gives the same bits as the eager step.

Warp captures and replays graphs on the CPU too, through the same capture_while / capture_if
calls that become conditional nodes on CUDA, so these run the code path CUDA uses."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from meniscus.scene import Scene
from meniscus.simulation import Simulation

D0 = 0.002


def busy_scene(graph: str, **solver) -> Scene:
    """What decides a step's launches, all at once: an emitter and a sink (the count changes), a
    plate that moves (outside the graph), wetness, viscosity, neighbour lists kept over steps; a
    drop of 700 particles, enough for the heavy launches to be shared between the two threads."""
    return Scene.from_dict({
        "simulation": {"particle_spacing": D0, "frames": 12, "device": "cpu", "threads": 2, "graph": graph},
        "solver": solver,
        "surface_tension": {"cohesion": 0.05},
        "fluid": [{"shape": "sphere", "center": [0.0, 0.0, 0.0122], "radius": 0.011}],
        "solid": [{"shape": "plane", "size": [0.06, 0.06], "segments": 6, "contact_angle": 70.0, "wetness": True,
                   "motion": [{"time": 0.0}, {"time": 0.2, "translation": [0.004, 0.0, 0.002]}]}],
        "emitter": [{"center": [0.01, 0.0, 0.02], "direction": [0.0, 0.0, -1.0], "radius": 0.002, "speed": 0.3,
                     "start": 0.02, "stop": 0.06}],
        "sink": [{"shape": "plane", "center": [0.0, 0.0, -0.01]}],
    })


def run(scene: Scene, frames: int) -> Simulation:
    sim = Simulation(scene)
    sim.advance(frames)
    return sim


@pytest.mark.parametrize("solver", [{}, {"boundary_update": 3}], ids=["exact", "anchored"])
def test_replayed_steps_give_the_bits_of_eager_ones(solver):
    eager, replayed = run(busy_scene("off", **solver), 6), run(busy_scene("on", **solver), 6)
    assert replayed.graphs.replays > 2 * replayed.graphs.captures > 0  # replayed far more often than captured
    assert eager.graphs.replays == 0
    assert replayed.count == eager.count > 0
    assert np.array_equal(replayed.positions(), eager.positions())
    assert np.array_equal(replayed.velocities(), eager.velocities())
    assert replayed.descent_report() == eager.descent_report()
    assert np.array_equal(replayed.wet.wetness.numpy(), eager.wet.wetness.numpy())


def test_a_new_particle_count_is_never_replayed_from_an_old_graph():
    sim = Simulation(busy_scene("on"))
    sim.advance(2)
    assert sim.graphs.graphs  # captured for the drop alone
    sim.advance(2)  # the emitter has started
    assert all(key[0] == sim.count for key in sim.graphs.graphs)


def test_a_replay_shares_its_launches_between_the_threads():
    """auto captures on the CPU whatever the threads; the graph gives the helper its shares in
    native code, and the launches found faster shared are recorded shared."""
    sim = run(busy_scene("auto"), 2)
    assert sim.launch.crew is not None and sim.graphs.replays > 0
    assert any(captured.shares for captured in sim.graphs.graphs.values())
    assert Simulation(busy_scene("off")).graphs.enabled() is False


def test_a_replay_whose_helper_sleeps_or_is_captured_again_gives_the_same_bits(monkeypatch):
    """A helper that sleeps when the graph gives it a share leaves the share to the caller
    (parallel.finish_share), and graphs captured anew with the choices learned meanwhile
    (graphs.REPLAYS_SHARED) change no bit."""
    from meniscus.backend import graphs as graph_module
    from meniscus.backend import parallel

    monkeypatch.setattr(graph_module, "REPLAYS_SHARED", 5)
    eager = run(busy_scene("off"), 4)
    monkeypatch.setattr(parallel, "default_threads", lambda: 1)  # more threads than cores: helpers never spin
    sim = Simulation(busy_scene("auto"))
    assert sim.launch.crew.turns == 0  # the helper sleeps as soon as it has no share
    monkeypatch.setattr(type(sim.launch.crew), "rouse", lambda self: None)  # and nothing wakes it for a replay
    sim.advance(4)
    assert sim.graphs.captures > 2
    assert np.array_equal(sim.positions(), eager.positions())
    assert np.array_equal(sim.velocities(), eager.velocities())


def test_a_failed_capture_warns_once_and_steps_eagerly(monkeypatch):
    def refuse(*args, **kwargs):
        raise RuntimeError("no conditional nodes here")

    monkeypatch.setattr(wp, "ScopedCapture", refuse)
    with pytest.warns(RuntimeWarning, match="capturing a step failed") as caught:
        failed = run(busy_scene("on"), 3)
    assert len([w for w in caught if "capturing" in str(w.message)]) == 1
    eager = run(busy_scene("off"), 3)
    assert failed.graphs.enabled() is False
    assert failed.graphs.report()["failure"] == "RuntimeError: no conditional nodes here"
    assert np.array_equal(failed.positions(), eager.positions())
