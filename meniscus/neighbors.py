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


@wp.func
def split_band(xi: wp.vec3, x: wp.array(dtype=wp.vec3), indices: wp.array(dtype=wp.int32), base: int, count: int,
               r2: float):
    """Reorder indices[base, base + count) so that the particles within sqrt(r2) of xi come first."""
    lo = int(0)
    hi = count - 1
    while lo < hi:
        a = indices[base + lo]
        da = xi - x[a]
        if wp.dot(da, da) < r2:
            lo += 1
        else:
            b = indices[base + hi]
            db = xi - x[b]
            if wp.dot(db, db) >= r2:
                hi -= 1
            else:
                indices[base + lo] = b
                indices[base + hi] = a
                lo += 1
                hi -= 1


@wp.kernel
def build_lists(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    radius: float,
    support: float,
    inner_support: float,
    count: int,
    max_neighbors: int,
    counts: wp.array(dtype=wp.int32),
    indices: wp.array(dtype=wp.int32),
    overflow: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """Every other particle within `radius` in three bands: within `inner_support`, then within
    `support`, then the skin.

    The pair loops test each entry against the supports; with the list in that order each test goes
    the same way for long runs and the CPU predicts it (a pass over the droplet's lists: 1.9 -> 0.5 ms
    for the loop alone). The skin entries are gathered at the end of the row and moved up after;
    the first band is then split off by a two-pointer partition."""
    i = chunk_item(wp.tid(), chunk, chunks)
    xi = x[i]
    r2 = radius * radius
    s2 = support * support
    base = i * max_neighbors
    inner = int(0)
    skin = int(0)
    query = wp.hash_grid_query(grid, xi, radius)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if j != i and j < count:
            d = xi - x[j]
            d2 = wp.dot(d, d)
            if d2 < r2:
                if inner + skin < max_neighbors:
                    # written to both ends, kept at one: no branch on which (it would go either way)
                    indices[base + inner] = j
                    indices[base + max_neighbors - 1 - skin] = j
                    within = wp.where(d2 < s2, 1, 0)
                    inner += within
                    skin += 1 - within
                else:
                    wp.atomic_add(overflow, chunk, 1)
    for k in range(skin):  # forwards: each write lands below every entry still to be read
        indices[base + inner + k] = indices[base + max_neighbors - skin + k]
    counts[i] = inner + skin
    if inner_support < support:
        split_band(xi, x, indices, base, inner, inner_support * inner_support)


class NeighborLists:
    """Per-particle lists of every other particle within `radius` (self excluded): those within
    `inner_support` first, then those within `support`, then the rest."""

    def __init__(self, capacity: int, radius: float, support: float, launch: Launcher,
                 max_neighbors: int = MAX_NEIGHBORS, inner_support: float | None = None) -> None:
        device = launch.device
        self.radius = radius
        self.support = support  # entries within it come first in each list
        self.inner_support = support if inner_support is None else inner_support  # and within it, first of all
        self.launch = launch
        self.max_neighbors = max_neighbors
        self.grid = wp.HashGrid(64, 64, 64, device=device)
        self.counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.indices = wp.zeros(capacity * max_neighbors, dtype=wp.int32, device=device)
        self.overflow = wp.zeros(launch.rows, dtype=wp.int32, device=device)  # pairs dropped, per chunk

    def build(self, x: wp.array, count: int) -> None:
        self.grid.build(x[:count], self.radius)
        self.launch(build_lists, count,
                    [self.grid.id, x, self.radius, self.support, self.inner_support, count, self.max_neighbors,
                     self.counts, self.indices, self.overflow])
