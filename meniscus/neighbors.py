"""Particle neighbour lists, built once per step with a skin.

A Warp hash grid finds, for every particle, all others within h + skin of its predicted
position; the descent then loops over these compact lists. The lists stay exact for the whole
step because the descent keeps every particle within skin/2 of where the lists were built (a
trust region, `meniscus.solver.trial_positions`).
"""

from __future__ import annotations

import warp as wp

from meniscus.parallel import Launcher, chunk_item

MAX_NEIGHBORS = 192


@wp.kernel
def build_lists(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    radius: float,
    count: int,
    max_neighbors: int,
    counts: wp.array(dtype=wp.int32),
    indices: wp.array(dtype=wp.int32),
    overflow: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    i = chunk_item(wp.tid(), chunk, chunks)
    xi = x[i]
    r2 = radius * radius
    n = int(0)
    query = wp.hash_grid_query(grid, xi, radius)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if j != i and j < count:
            d = xi - x[j]
            if wp.dot(d, d) < r2:
                if n < max_neighbors:
                    indices[i * max_neighbors + n] = j
                    n += 1
                else:
                    wp.atomic_add(overflow, chunk, 1)
    counts[i] = n


class NeighborLists:
    """Per-particle lists of every other particle within `radius` (self excluded)."""

    def __init__(self, capacity: int, radius: float, launch: Launcher, max_neighbors: int = MAX_NEIGHBORS) -> None:
        device = launch.device
        self.radius = radius
        self.launch = launch
        self.max_neighbors = max_neighbors
        self.grid = wp.HashGrid(64, 64, 64, device=device)
        self.counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.indices = wp.zeros(capacity * max_neighbors, dtype=wp.int32, device=device)
        self.overflow = wp.zeros(launch.rows, dtype=wp.int32, device=device)  # pairs dropped, per chunk

    def build(self, x: wp.array, count: int) -> None:
        self.grid.build(x[:count], self.radius)
        self.launch(build_lists, count,
                    [self.grid.id, x, self.radius, count, self.max_neighbors, self.counts, self.indices, self.overflow])
