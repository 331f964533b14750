"""Neighbour lists against brute force: the same pairs, in the three bands the pair loops rely on."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from meniscus.neighbors import NeighborLists
from meniscus.backend.parallel import Launcher
from meniscus.scene import Scene
from meniscus.simulation import Simulation


@pytest.mark.parametrize("threads, half, support", [(1, False, 0.015), (2, False, 0.015), (2, True, 0.015),
                                                    (2, True, 0.0165)])
@pytest.mark.parametrize("build", ["build_lists", "build_lists_cpu"])
def test_lists_hold_every_pair_within_radius_in_bands(threads: int, half: bool, support: float, build: str) -> None:
    """Full lists hold every neighbour; half lists each pair once, under one of its two particles.
    The first counts_inner entries are those within inner + (radius - support), which lies within
    the skin (support 0.015) or within the second band (0.0165). Warp's build (CUDA's) orders the
    entries in three bands by distance, for Warp's pair loops; the CPU's in those two."""
    from meniscus import neighbors

    rng = np.random.default_rng(7)
    n, radius, inner = 1500, 0.018, 0.012
    near = inner + radius - support
    x = rng.uniform(0.0, 0.09, size=(n, 3)).astype(np.float32)
    launch = Launcher("cpu", threads)
    lists = NeighborLists(n, radius, support, launch, max_neighbors=128, inner_support=inner, half=half)
    lists.build_kernel = getattr(neighbors, build)
    lists.build(wp.array(x, dtype=wp.vec3, device="cpu"), n)
    counts, indices = lists.counts.numpy(), lists.indices.numpy().reshape(n, 128)
    counts_inner = lists.counts_inner.numpy()
    assert lists.overflow.numpy().sum() == 0
    xd = x.astype(np.float64)
    partners = listed_partners(counts, indices) if half else [indices[i, :counts[i]] for i in range(n)]
    for i in range(0, n, 7):
        dist = np.linalg.norm(xd - xd[i], axis=1)
        expected = set(np.flatnonzero(dist < radius)) - {i}
        assert sorted(partners[i]) == sorted(expected)  # each once (half: in the two particles' lists together)
        row = indices[i, :counts[i]]
        if build == "build_lists":
            band = np.digitize(dist[row], [inner, support])  # 0 within inner, 1 within support, 2 skin
            assert np.all(np.diff(band) >= 0), f"particle {i}: bands out of order {band}"
        assert np.all(dist[row[:counts_inner[i]]] < near) and np.all(dist[row[counts_inner[i]:]] >= near)


def listed_partners(counts: np.ndarray, indices: np.ndarray, entries: np.ndarray | None = None) -> list[list[int]]:
    """Per particle, every particle whose list holds it or that its list holds (a pair listed
    twice appears twice): with half lists, its partners; of each list the first `entries` (all)."""
    n = len(indices)
    entries = counts[:n] if entries is None else entries[:n]
    partners: list[list[int]] = [[] for _ in range(n)]
    for i in range(n):
        for j in indices[i, :entries[i]]:
            partners[i].append(int(j))
            partners[int(j)].append(i)
    return partners


def pairs_within(x: np.ndarray, i: int, radius: float) -> set[int]:
    """The particles within `radius` of particle i."""
    dist = np.linalg.norm(x.astype(np.float64) - x[i], axis=1)
    return set(np.flatnonzero(dist < radius)) - {i}


def test_kept_lists_hold_every_pair_until_a_particle_drifts_past_the_slack() -> None:
    rng = np.random.default_rng(11)
    n, reach, slack = 1200, 0.015, 0.001
    x0 = rng.uniform(0.0, 0.08, size=(n, 3)).astype(np.float32)
    lists = NeighborLists(n, reach + 2 * slack, reach, Launcher("cpu", 2), max_neighbors=128, slack=slack)
    x = wp.array(x0, dtype=wp.vec3, device="cpu")
    still = wp.zeros(n, dtype=float, device="cpu")  # no trust region: every pair within `reach` of x
    lists.refresh(x, n, still)
    step = rng.normal(size=(n, 3))
    x1 = (x0 + 0.95 * slack * step / np.linalg.norm(step, axis=1, keepdims=True)).astype(np.float32)
    x.assign(x1)
    lists.refresh(x, n, still)
    assert lists.builds == 1  # every particle within the slack: kept
    counts, indices = lists.counts.numpy(), lists.indices.numpy().reshape(n, 128)
    for i in range(0, n, 5):
        assert pairs_within(x1, i, reach) <= set(indices[i, :counts[i]])
    x1[17] += np.float32(1.05 * slack)
    x.assign(x1)
    lists.refresh(x, n, still)
    assert lists.builds == 2  # one particle past it: rebuilt where the particles are now
    counts, indices = lists.counts.numpy(), lists.indices.numpy().reshape(n, 128)
    for i in range(0, n, 5):
        assert sorted(indices[i, :counts[i]]) == sorted(pairs_within(x1, i, reach + 2 * slack))
    x1[3] = np.nan  # a particle gone bad: rebuilt too (the health check stops the run after the step)
    x.assign(x1)
    lists.refresh(x, n, still)
    assert lists.builds == 3


def test_a_particle_with_a_small_trust_radius_may_drift_further_than_the_slack() -> None:
    """Lists built for trust radii up to `trust` hold every pair that can come within the support
    while each particle's drift plus its own radius stays within trust + slack
    (NeighborLists.refresh): kept then, with every such pair listed; rebuilt once one exceeds it."""
    rng = np.random.default_rng(5)
    n, support, trust, slack = 1200, 0.012, 0.0015, 0.00075
    x0 = rng.uniform(0.0, 0.07, size=(n, 3)).astype(np.float32)
    lists = NeighborLists(n, support + 2 * (trust + slack), support, Launcher("cpu", 2), max_neighbors=160, slack=slack)
    x = wp.array(x0, dtype=wp.vec3, device="cpu")
    radii = np.full(n, 0.25 * trust, dtype=np.float32)
    reach = wp.array(radii, dtype=float, device="cpu")
    lists.refresh(x, n, reach)
    step = rng.normal(size=(n, 3))
    drift = (trust + slack - radii[:, None]) * 0.97  # 2.3 slacks: within each particle's budget
    x1 = (x0 + drift * step / np.linalg.norm(step, axis=1, keepdims=True)).astype(np.float32)
    x.assign(x1)
    lists.refresh(x, n, reach)
    assert lists.builds == 1  # kept
    partners = listed_partners(lists.counts.numpy(), lists.indices.numpy().reshape(n, 160))
    r = radii.astype(np.float64)
    for i in range(0, n, 3):
        dist = np.linalg.norm(x1.astype(np.float64) - x1[i], axis=1)
        need = set(np.flatnonzero(dist < support + r[i] + r)) - {i}
        assert need <= set(partners[i]), i
    radii[40] = trust  # widened: its drift alone is now past the slack
    reach.assign(radii)
    lists.refresh(x, n, reach)
    assert lists.builds == 2


def test_a_falling_drop_keeps_its_lists_for_several_steps_and_misses_no_pair() -> None:
    """The invariant the step relies on, checked by brute force at each step's final positions:
    every pair within the pair loops' reach is in the lists (once: the CPU's lists are half), and
    every pair within h among the first counts_inner entries (the gradient pass's), though they are
    not rebuilt every step; and so do the step's trimmed lists (NeighborLists.trim)."""
    scene = Scene.from_dict({
        "simulation": {"device": "cpu", "gravity": [0.0, 0.0, -1.0]},
        "surface_tension": {"cohesion": 0.07102},
        "fluid": [{"shape": "sphere", "particles": 400, "center": [0.0, 0.0, 0.02]}],
        "solid": [{"shape": "plane", "size": [0.2, 0.2], "adhesion": 0.03551}],
    })
    sim = Simulation(scene, threads=2)
    lists = sim.neighbors
    assert lists.half
    reach = max(scene.support, scene.psi_support)
    steps = 40  # the fall and the landing
    for _ in range(steps):
        sim.step()
        x, n, width = sim.positions(), sim.count, lists.max_neighbors
        counts, indices = lists.counts.numpy(), lists.indices.numpy()[: n * width].reshape(n, width)
        counts_inner = lists.counts_inner.numpy()
        step_indices = lists.step_indices.numpy()[: n * width].reshape(n, width)
        for entries, entries_inner, rows in ((counts, counts_inner, indices),
                                             (lists.step_counts.numpy(), lists.step_counts_inner.numpy(), step_indices)):
            partners, inner_partners = listed_partners(entries, rows), listed_partners(entries, rows, entries_inner)
            for i in range(0, n, 3):
                assert len(set(partners[i])) == len(partners[i])  # no pair listed under both particles
                assert pairs_within(x, i, reach) <= set(partners[i])
                assert pairs_within(x, i, scene.support) <= set(inner_partners[i])
    assert 1 < lists.builds <= 0.75 * steps  # 23 of 40 when written


@pytest.mark.parametrize("half", [False, True])
def test_cells_that_share_a_bucket_give_no_false_pairs(half: bool) -> None:
    """Cells 64 apart share a bucket (neighbors.bucket_of wraps): clusters of particles at negative
    and positive coordinates, 64 and 128 cells apart along each axis, each find exactly their own
    neighbours, and a rebuild with fewer particles (earlier builds' ranges left in the buckets)
    does so too."""
    rng = np.random.default_rng(3)
    radius = 0.018
    width = 1.001 * radius  # the cell width (neighbors.CELL_MARGIN)
    centres = np.array([[a * 64 * width, b * 64 * width, c * 64 * width]
                        for a in (-2, -1, 0, 1) for b in (-1, 0) for c in (0, 2)]) + 0.3 * width
    x = (centres[:, None, :] + rng.normal(0.0, 0.6 * radius, (len(centres), 60, 3))).reshape(-1, 3).astype(np.float32)
    launch = Launcher("cpu", 2)
    lists = NeighborLists(len(x), radius, radius, launch, max_neighbors=128, half=half)
    for n in (len(x), len(x) - 200):
        lists.build(wp.array(x[:n], dtype=wp.vec3, device="cpu"), n)
        assert lists.overflow.numpy().sum() == 0
        counts, indices = lists.counts.numpy()[:n], lists.indices.numpy()[: n * 128].reshape(n, 128)
        partners = listed_partners(counts, indices) if half else [indices[i, :counts[i]] for i in range(n)]
        for i in range(0, n, 3):
            assert sorted(partners[i]) == sorted(pairs_within(x[:n], i, radius))


@pytest.mark.parametrize("half", [False, True])
def test_trimmed_lists_hold_exactly_the_pairs_that_can_come_within_the_supports(half: bool) -> None:
    """NeighborLists.trim keeps the pair (i, j) where |x*_i - x*_j| < support + t_i + t_j (and
    first, among the built lists' inner entries, those within inner + t_i + t_j), with x* within
    the slack of where the lists were built and t each particle's trust radius (0 to the largest):
    so at any positions within t of x* every pair within the supports is kept. The CPU's C++ loop
    and Warp's loop (CUDA's) give the same lists."""
    from meniscus import neighbors

    rng = np.random.default_rng(21)
    n, support, inner, trust, slack, width = 1500, 0.015, 0.012, 0.002, 0.001, 160
    radius = support + 2.0 * trust + 2.0 * slack
    x_built = rng.uniform(0.0, 0.09, size=(n, 3)).astype(np.float32)
    launch = Launcher("cpu", 2)
    lists = NeighborLists(n, radius, support, launch, max_neighbors=width, inner_support=inner, slack=slack, half=half)
    lists.build(wp.array(x_built, dtype=wp.vec3, device="cpu"), n)
    assert lists.overflow.numpy().sum() == 0
    drift = rng.normal(size=(n, 3))
    x_star = (x_built + 0.99 * slack * drift / np.linalg.norm(drift, axis=1, keepdims=True)).astype(np.float32)
    t = np.where(rng.uniform(size=n) < 0.1, 0.0, rng.uniform(0.1, 1.0, n) * trust).astype(np.float32)
    t[:50] = trust
    got = {}
    for kernel in (neighbors.trim_lists, neighbors.trim_lists_cpu):
        lists.trim_kernel = kernel
        lists.trim(wp.array(x_star, dtype=wp.vec3, device="cpu"), wp.array(t, dtype=float, device="cpu"), n)
        got[kernel.key] = (lists.step_counts.numpy()[:n].copy(), lists.step_counts_inner.numpy()[:n].copy(),
                           lists.step_indices.numpy()[: n * width].reshape(n, width).copy())
    (counts, counts_inner, rows), other = got.values()
    for i in range(n):
        assert np.array_equal(rows[i, :counts[i]], other[2][i, :other[0][i]]) and counts_inner[i] == other[1][i]
    away = rng.normal(size=(n, 3))
    y = x_star + (rng.uniform(0.9, 1.0, (n, 1)) * t[:, None]) * away / np.linalg.norm(away, axis=1, keepdims=True)
    partners = listed_partners(counts, rows) if half else [list(rows[i, :counts[i]]) for i in range(n)]
    inner_partners = listed_partners(counts, rows, counts_inner) if half else [
        list(rows[i, :counts_inner[i]]) for i in range(n)]
    xs = x_star.astype(np.float64)
    for i in range(0, n, 3):
        d = np.linalg.norm(xs - xs[i], axis=1)
        bound = t[i].astype(np.float64) + t
        assert sorted(partners[i]) == sorted(set(np.flatnonzero(d < support + bound)) - {i})
        assert sorted(inner_partners[i]) == sorted(set(np.flatnonzero(d < inner + bound)) - {i})
        assert pairs_within(y, i, support) <= set(partners[i])
        assert pairs_within(y, i, inner) <= set(inner_partners[i])


@pytest.mark.parametrize("half", [False, True])
def test_both_builds_list_the_same_pairs_and_count_the_same_overflow(half: bool) -> None:
    """Warp's build and the CPU's (its candidate scan in C++) enter the same pairs, each list in
    its own order, and when the rows are too short they drop the same ones and count them alike."""
    from meniscus import neighbors

    rng = np.random.default_rng(5)
    n, radius = 1200, 0.018
    x = wp.array(rng.uniform(0.0, 0.07, size=(n, 3)).astype(np.float32), dtype=wp.vec3, device="cpu")
    for width in (128, 24):
        got = []
        for build in (neighbors.build_lists, neighbors.build_lists_cpu):
            lists = NeighborLists(n, radius, 0.015, Launcher("cpu", 2), max_neighbors=width, inner_support=0.012,
                                  half=half)
            lists.build_kernel = build
            lists.build(x, n)
            rows = lists.indices.numpy().reshape(n, width)
            got.append(([sorted(rows[i, :c]) for i, c in enumerate(lists.counts.numpy())], lists.overflow.numpy().sum()))
        assert got[0][0] == got[1][0] and got[0][1] == got[1][1]
        assert (got[0][1] > 0) == (width == 24)
