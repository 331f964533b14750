"""Particle neighbour lists with a skin, kept over steps while the particles stay near.

A Warp hash grid finds, for every particle, all others within h + skin + 2 slack of its predicted
position; the descent then loops over these compact lists. The lists stay exact for a step because
the descent keeps every particle within skin/2 of its predicted position (a trust region,
`meniscus.solver.trial_positions`) and the predicted position lies within `slack` of where the
lists were built: on the CPU they are rebuilt only when some particle has drifted further, and
at the start of every frame (`Simulation.advance`, so that a resumed run rounds as an unbroken one).
"""

from __future__ import annotations

import warp as wp

from meniscus.parallel import Launcher, chunk_item

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

MAX_NEIGHBORS = 192


@wp.func
def split_band(xi: wp.vec3, x: wp.array(dtype=wp.vec3), indices: wp.array(dtype=wp.int32), base: int, count: int,
               r2: float) -> int:
    """Reorder indices[base, base + count) so that the particles within sqrt(r2) of xi come first;
    returns how many they are."""
    lo = int(0)
    hi = count - 1
    while lo <= hi:  # [0, lo) within, (hi, count) beyond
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
    return lo


@wp.kernel
def build_lists(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    radius: float,
    support: float,
    inner_support: float,
    count: int,
    max_neighbors: int,
    half: int,
    counts: wp.array(dtype=wp.int32),
    counts_inner: wp.array(dtype=wp.int32),
    indices: wp.array(dtype=wp.int32),
    overflow: wp.array(dtype=wp.int32),
    chunks: int,
    chunk: int,
):
    """Every other particle within `radius` (with `half`, only those of higher index) in bands by
    distance: within `inner_support`, then within `support`, then the skin; and counts_inner[i]
    entries from the start that hold every particle that can come within `inner_support` while
    the lists stay valid (those within inner_support + radius - support: the skin's width).

    The pair loops test each entry against the supports; with the list in that order each test goes
    the same way for long runs and the CPU predicts it (a pass over the droplet's lists: 1.9 -> 0.5 ms
    for the loop alone). A loop over pairs within `inner_support` alone stops at counts_inner. The
    skin entries are gathered at the end of the row and moved up after; the bands are then split
    by two-pointer partitions."""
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
        if j < count and (j > i or (half == 0 and j != i)):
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
    near = inner_support + radius - support
    near_count = inner + skin
    if near < support:
        near_count = split_band(xi, x, indices, base, inner, near * near)
    elif near < radius:
        near_count = inner + split_band(xi, x, indices, base + inner, skin, near * near)
    counts_inner[i] = near_count
    if inner_support < support:
        split_band(xi, x, indices, base, wp.min(inner, near_count), inner_support * inner_support)


@wp.kernel
def find_drift(x: wp.array(dtype=wp.vec3), x_built: wp.array(dtype=wp.vec3), slack: float,
               drifted: wp.array(dtype=wp.int32), chunks: int, chunk: int):
    """drifted[0] = 1 if some particle lies further than `slack` from where the lists were built
    (or is not finite: the lists are then rebuilt, as before any step, and the health check stops the run)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    d = x[i] - x_built[i]
    near = wp.dot(d, d) <= slack * slack
    if not near:
        drifted[0] = 1  # every writer writes the same value


class NeighborLists:
    """Per-particle lists of every other particle within `radius` (self excluded): those within
    `inner_support` first, then those within `support`, then the rest; the first counts_inner[i]
    entries of particle i hold all that can be within `inner_support` while the lists are valid
    (the pairs may shrink by radius - support until then). With `half`, each pair is
    listed once, under its lower index: pair loops then add each pair's mirror to the other
    particle (meniscus.solver), half the kernel evaluations; CPU loops do so (threads summing into
    their own rows: no two write the same value), CUDA keeps full lists and gathers.

    `refresh` keeps the lists while every particle is within `slack` of where they were built
    (`radius` must include twice the slack); on CUDA it rebuilds every step (no slack).
    `builds` counts the builds issued from the host: a captured step's replays are not counted."""

    def __init__(self, capacity: int, radius: float, support: float, launch: Launcher,
                 max_neighbors: int = MAX_NEIGHBORS, inner_support: float | None = None, slack: float = 0.0,
                 half: bool = False) -> None:
        device = launch.device
        self.half = half
        self.radius = radius
        self.slack = slack if device == "cpu" else 0.0
        self.support = support  # entries within it come first in each list
        self.inner_support = support if inner_support is None else inner_support  # and within it, first of all
        self.launch = launch
        self.max_neighbors = max_neighbors
        self.grid = wp.HashGrid(64, 64, 64, device=device)
        self.counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.counts_inner = wp.zeros(capacity, dtype=wp.int32, device=device)  # the entries that can be within inner_support
        self.indices = wp.zeros(capacity * max_neighbors, dtype=wp.int32, device=device)
        self.overflow = wp.zeros(launch.rows, dtype=wp.int32, device=device)  # pairs dropped, per chunk
        self.x_built = wp.zeros(capacity if self.slack > 0.0 else 0, dtype=wp.vec3, device=device)
        self.drifted = wp.zeros(1, dtype=wp.int32, device=device)
        self.current = False  # the lists were built for the particles the next refresh sees
        self.builds = 0

    def build(self, x: wp.array, count: int) -> None:
        """Lists at x, whatever they were; the next `refresh` rebuilds (x need not be a step's x*)."""
        self._build(x, count)
        self.current = False

    def invalidate(self) -> None:
        """The particles were renumbered, added or removed: the next `refresh` rebuilds."""
        self.current = False

    def refresh(self, x: wp.array, count: int) -> None:
        """Lists valid for positions within `slack` of x plus the trust region: kept if they are.
        The drift test's outcome stays on the device (a conditional node in a captured step)."""
        if self.current and self.slack > 0.0:
            self.drifted.zero_()
            self.launch(find_drift, count, [x, self.x_built, self.slack, self.drifted], light=True)
            wp.capture_if(self.drifted, on_true=self._rebuild, x=x, count=count)
        else:
            self._rebuild(x, count)
        self.current = True

    def _rebuild(self, x: wp.array, count: int) -> None:
        self._build(x, count)
        if self.slack > 0.0:
            wp.copy(self.x_built, x, count=count)

    def _build(self, x: wp.array, count: int) -> None:
        self.grid.build(x[:count], self.radius)
        self.launch(build_lists, count,
                    [self.grid.id, x, self.radius, self.support, self.inner_support, count, self.max_neighbors,
                     int(self.half), self.counts, self.counts_inner, self.indices, self.overflow])
        self.builds += 1
