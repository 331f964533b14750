"""The CUDA path against the CPU's, where a GPU is present (skipped elsewhere; benchmarks/cuda_check.py
runs them first on a machine with one).

CUDA keeps full neighbour lists and gathers, the CPU half lists and scatters into rows
(meniscus.neighbors), and their sums add up in other orders, so the two agree to rounding at the
same positions and stay close over a few steps; on CUDA alone, deterministic atomics make runs
repeat bit for bit, and a replayed graph gives the eager step's bits."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from meniscus.backend.warp_start import init_warp

init_warp()
GPU = "cuda:0"
pytestmark = pytest.mark.skipif(not wp.is_cuda_available(), reason="no CUDA device")
D0 = 0.005  # meniscus/scenes/droplet.toml's spacing


def droplet(device: str, graph: str = "auto") -> Simulation:
    return Simulation(Scene.load("droplet", [f'simulation.device="{device}"', f'simulation.graph="{graph}"']))


def test_densities_and_objective_match_the_cpu_at_the_same_positions(device: str = GPU):
    gpu, cpu = droplet(device), droplet("cpu")
    assert np.array_equal(gpu.positions(), cpu.positions())  # seeded alike
    assert gpu.densities() == pytest.approx(cpu.densities(), rel=1e-5)
    assert gpu.objective() == pytest.approx(cpu.objective(), rel=1e-5)


def test_a_few_frames_stay_close_to_the_cpu(device: str = GPU):
    gpu, cpu = droplet(device), droplet("cpu")
    gpu.advance(3)
    cpu.advance(3)
    assert np.abs(gpu.positions() - cpu.positions()).max() < 0.01 * D0  # descent tolerance 1e-4 d0 a step
    assert gpu.descent_report()["mean_iterations"] == pytest.approx(cpu.descent_report()["mean_iterations"], rel=0.1)


def test_runs_repeat_bit_for_bit_and_graphs_replay_the_eager_bits(device: str = GPU):
    runs = [droplet(device, graph) for graph in ("on", "on", "off")]
    for sim in runs:
        sim.advance(2)
    assert runs[0].graphs.replays > 0 and runs[0].graphs.failure is None
    assert np.array_equal(runs[0].positions(), runs[1].positions())
    assert np.array_equal(runs[0].positions(), runs[2].positions())
