"""The L-BFGS direction of the descent (meniscus.minimize.lbfgs) against the two-loop recursion in numpy."""

import numpy as np
import pytest

from meniscus.backend.cpu_recursion import two_loops_in_turn
from meniscus.backend.parallel import Launcher
from meniscus.backend.warp_start import init_warp
from meniscus.minimize import lbfgs as QN
from meniscus.minimize.descent import Minimizer
from meniscus.params import SolidParams
from meniscus.scene import Scene
from meniscus.simulation import Simulation


def reference_direction(g: np.ndarray, d: np.ndarray, pairs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """H g by Nocedal & Wright's Algorithm 7.4, H0 = gamma D^-1, gamma from the newest pair (oldest first in pairs)."""
    q = g.copy()
    alphas = []
    for s, y in reversed(pairs):
        a = (s * q).sum() / (s * y).sum()
        alphas.append(a)
        q -= a * y
    gamma = 1.0
    if pairs:
        s, y = pairs[-1]
        gamma = (s * y).sum() / (y * y / d[:, None]).sum()
    r = gamma * q / d[:, None]
    for (s, y), a in zip(pairs, reversed(alphas)):
        r += s * (a - (y * r).sum() / (s * y).sum())
    return r


class Particles:
    """All the recursion asks of an objective: how many particles it covers."""

    def __init__(self, count: int) -> None:
        self.count = count


def minimizer(n: int, threads: int, in_turn: bool) -> Minimizer:
    """A minimiser on its own, without a simulation (no solids, nothing to evaluate)."""
    init_warp()
    m = Minimizer(Launcher("cpu", threads), n + 5, tolerance=1e-9, max_iterations=10, trust=1.0, gap=0.0,
                  solids=SolidParams(), recursion=two_loops_in_turn if in_turn else None)
    m._objective = Particles(n)
    return m


@pytest.mark.parametrize("in_turn", [True, False], ids=["one launch", "per-particle launches"])
@pytest.mark.parametrize("stored", [0, 2, QN.MEMORY + 2])  # more than MEMORY: the ring wraps and keeps the newest
def test_the_two_loop_recursion_matches_numpy(stored, in_turn):
    n = 300
    m = minimizer(n, threads=2, in_turn=in_turn)
    rng = np.random.default_rng(stored)
    d = rng.uniform(1.0, 3.0, n)
    g = rng.normal(size=(n, 3))
    m.diag[:n].assign(d.astype(np.float32))
    pairs = []
    for _ in range(stored):  # each as the descent makes it: an accepted move, then the next gradient
        s = rng.normal(size=(n, 3)) * 1e-3
        y = s * rng.uniform(0.5, 2.0, (n, 1)) + rng.normal(size=(n, 3)) * 1e-4  # a positive curvature
        head = int(m.memory_state.numpy()[QN.HEAD])
        ms = m.memory_s.numpy()
        ms[head, :n] = s
        m.memory_s.assign(ms)
        m.memory_state.assign(np.array([m.memory_state.numpy()[QN.COUNT], head, 1], dtype=np.int32))
        m.grad.assign(np.zeros((n + 5, 3), np.float32))
        m.grad_prev[:n].assign((-y).astype(np.float32))  # so that y = g - g_prev with g = 0
        m._take_pair()
        pairs.append((s.astype(np.float32).astype(np.float64), y.astype(np.float32).astype(np.float64)))
    # a move that waits for its y and is then dropped (a boundary anchor, or the next step) leaves the kept pairs be
    ms = m.memory_s.numpy()
    ms[int(m.memory_state.numpy()[QN.HEAD]), :n] = rng.normal(size=(n, 3))
    m.memory_s.assign(ms)
    m.memory_state.assign(np.array([*m.memory_state.numpy()[:2], 1], dtype=np.int32))
    m._drop_waiting_move()
    m.grad[:n].assign(g.astype(np.float32))
    m.grad_prev[:n].assign(g.astype(np.float32))
    m._take_pair()  # nothing waits: h_grad = g
    m._direction()
    expected = reference_direction(g.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64),
                                   pairs[-QN.MEMORY:])
    got = m.h_grad.numpy()[:n]
    assert int(m.memory_state.numpy()[QN.COUNT]) == min(stored, QN.MEMORY)
    np.testing.assert_allclose(got, expected, rtol=2e-4, atol=2e-5 * np.abs(expected).max())
    assert (got * g).sum() > 0.0  # -H g descends


def test_the_recursion_in_one_launch_repeats_the_per_particle_launches_bit_for_bit():
    """The CPU's single launch adds every share in the same row and order as the per-particle
    launches (the CUDA way) do on one chunk: a falling drop takes the same steps either way."""
    runs = []
    for in_turn in (True, False):
        sim = Simulation(Scene.from_dict({"fluid": [{"shape": "sphere", "particles": 400, "center": [0.0, 0.0, 0.012]}],
                                          "solid": [{"shape": "plane", "size": [0.1, 0.1], "adhesion": 0.03}],
                                          "surface_tension": {"cohesion": 0.07}}), threads=2)
        if not in_turn:
            sim.solver.minimizer.recursion = None  # the per-particle launches, as on CUDA
        for _ in range(30):
            sim.step()
        runs.append(sim.positions())
    assert int(sim.solver.minimizer.memory_state.numpy()[QN.COUNT]) > 0  # the pairs were used
    assert np.array_equal(runs[0], runs[1])
