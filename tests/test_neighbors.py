"""Neighbour lists against brute force: the same pairs, in the three bands the pair loops rely on."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from meniscus.neighbors import NeighborLists
from meniscus.parallel import Launcher


@pytest.mark.parametrize("threads", [1, 2])
def test_lists_hold_every_pair_within_radius_in_three_bands(threads: int) -> None:
    rng = np.random.default_rng(7)
    n, radius, support, inner = 1500, 0.018, 0.015, 0.012
    x = rng.uniform(0.0, 0.09, size=(n, 3)).astype(np.float32)
    launch = Launcher("cpu", threads)
    lists = NeighborLists(n, radius, support, launch, max_neighbors=128, inner_support=inner)
    lists.build(wp.array(x, dtype=wp.vec3, device="cpu"), n)
    counts, indices = lists.counts.numpy(), lists.indices.numpy().reshape(n, 128)
    assert lists.overflow.numpy().sum() == 0
    xd = x.astype(np.float64)
    for i in range(0, n, 7):
        dist = np.linalg.norm(xd - xd[i], axis=1)
        expected = set(np.flatnonzero(dist < radius)) - {i}
        row = indices[i, :counts[i]]
        assert sorted(row) == sorted(expected)
        band = np.digitize(dist[row], [inner, support])  # 0 within inner, 1 within support, 2 skin
        assert np.all(np.diff(band) >= 0), f"particle {i}: bands out of order {band}"
