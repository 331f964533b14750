"""Particle neighbour lists with a skin, kept over steps while the particles stay near.

A cell grid finds, for every particle, all others within h + skin + 2 slack of its predicted
position; the descent then loops over these compact lists. The particles are sorted by cell
(cells a little wider than the lists' radius, hashed into 2^18 buckets that wrap around, so any
domain fits), with their positions copied in that order, so a particle reads its candidates from
contiguous memory. Half lists (each pair once) look in 14 of the 27 cells around a particle: its
own, for particles of higher index, and the 13 on one side of it, so each pair of neighbouring
cells is searched from one of the two only; of those, only cells whose box comes within the
radius of the particle. A droplet's build is 1.3x faster than with Warp's hash grid, whose
query visits all 27 cells (BENCHMARKS.md). The lists stay exact for a step because
the descent keeps every particle within skin/2 of its predicted position (a trust region,
`meniscus.minimize.line_search.trial_positions`) and the predicted position lies within `slack` of where the
lists were built, or further where the particle's own trust radius is smaller than the region's
(`NeighborLists.refresh`): on the CPU they are rebuilt only when some particle has drifted past
that, and at the start of every frame (`Simulation.advance`, so that a resumed run rounds as an
unbroken one). The droplet's first 30 frames build 86 times in 510 steps (195 with the slack alone).
Most particles move far less than the trust region allows, so each step the lists are trimmed
(`NeighborLists.trim`) to the pairs that can come within the supports given each particle's own
trust radius (`meniscus.time_step.predict`): on the droplet 47 of 82 entries per particle for the
density pass and 26 of 54 for the gradient pass.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from meniscus.backend.parallel import Launcher, chunk_item

wp.set_module_options({"enable_backward": False})  # no adjoints: nothing is differentiated (half the compile time)

MAX_NEIGHBORS = 192
BATCH = 64  # entries or candidates per pass of the CPU's vectorised loops (their flags' stack buffers)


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


BUCKET_BITS = wp.constant(6)  # buckets per axis: 2^6, so 2^18 in all (the sort's key bits: 3 * BUCKET_BITS)
BUCKET_MASK = wp.constant((1 << BUCKET_BITS) - 1)
# cells of radius / CELL_REACH, so a particle's neighbours lie within CELL_REACH cells of its own
# (at 2, fewer candidates and more cells: no faster)
CELL_REACH = wp.constant(1)
STENCIL = wp.constant(2 * CELL_REACH + 1)  # cells along each axis
CELL_MARGIN = 1.001  # cell width over radius / CELL_REACH: whatever the rounding of a position to its cell


@wp.func
def cell_of(x: wp.vec3, inv_width: float) -> wp.vec3i:
    return wp.vec3i(int(wp.floor(x[0] * inv_width)), int(wp.floor(x[1] * inv_width)), int(wp.floor(x[2] * inv_width)))


@wp.func
def bucket_of(c: wp.vec3i) -> int:
    """The bucket of cell c: its coordinates modulo 2^BUCKET_BITS. Cells that share a bucket are at
    least 2^BUCKET_BITS - 2 cells apart, so of the 3^3 cells around a particle no two share one,
    and a particle found in a bucket within the lists' radius lies in the cell looked for."""
    return (((c[0] & BUCKET_MASK) << BUCKET_BITS | (c[1] & BUCKET_MASK)) << BUCKET_BITS) | (c[2] & BUCKET_MASK)


@wp.kernel
def bucket_keys(x: wp.array(dtype=wp.vec3), inv_width: float, keys: wp.array(dtype=wp.int32),
                ids: wp.array(dtype=wp.int32), chunks: int, chunk: int):
    i = chunk_item(wp.tid(), chunk, chunks)
    keys[i] = bucket_of(cell_of(x[i], inv_width))
    ids[i] = i


@wp.kernel
def mark_buckets(keys: wp.array(dtype=wp.int32), ids: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3), count: int,
                 start: wp.array(dtype=wp.int32), end: wp.array(dtype=wp.int32), x_sorted: wp.array(dtype=wp.vec3),
                 chunks: int, chunk: int):
    """Each occupied bucket's range [start, end) of the particles sorted by bucket, and their
    positions in that order. Buckets left empty keep the ranges of earlier builds: a range counts
    only where it starts inside this build's particles at an entry of its own bucket (`occupied`)."""
    k = chunk_item(wp.tid(), chunk, chunks)
    key = keys[k]
    if k == 0 or keys[k - 1] != key:
        start[key] = k
    if k == count - 1 or keys[k + 1] != key:
        end[key] = k + 1
    x_sorted[k] = x[ids[k]]


@wp.func
def occupied(b: int, start: wp.array(dtype=wp.int32), keys: wp.array(dtype=wp.int32), count: int) -> bool:
    """Bucket b holds particles of this build: its recorded start is one of them and of its bucket
    (a bucket that holds any had its range written by this build)."""
    first = start[b]
    return first < count and keys[first] == b


@wp.func
def scan_cell(x_sorted: wp.array(dtype=wp.vec3), ids: wp.array(dtype=wp.int32), first: int, last: int, xi: wp.vec3,
              i: int, lower_too: int, r2: float, s2: float, indices: wp.array(dtype=wp.int32), base: int,
              max_neighbors: int, inner: int, skin: int) -> wp.vec3i:
    """The candidates [first, last) of the sorted particles within sqrt(r2) of xi (of higher index
    than i unless lower_too) entered in i's row: those within sqrt(s2) from the front, the others
    from the back. Returns the two counts and the pairs dropped for want of room."""
    dropped = int(0)
    for k in range(first, last):
        d = xi - x_sorted[k]
        d2 = wp.dot(d, d)
        j = ids[k]
        # taken or not, without a branch on it (which way it goes is close to random)
        take = wp.where(d2 < r2, 1, 0) * wp.where(j > i, 1, wp.where(j < i, lower_too, 0))
        if inner + skin < max_neighbors:
            # written to both ends, kept at one or neither
            indices[base + inner] = j
            indices[base + max_neighbors - 1 - skin] = j
            within = take * wp.where(d2 < s2, 1, 0)
            inner += within
            skin += take - within
        else:
            dropped += take
    return wp.vec3i(inner, skin, dropped)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec3i();
#else
const float* xs = (const float*)(x_sorted.data);
const int* id = (const int*)(ids.data);
int* row = (int*)(indices.data) + base;
const float x0 = xi[0], x1 = xi[1], x2 = xi[2];
int taken[%(BATCH)d], near[%(BATCH)d];
int in = inner, out = skin, dropped = 0;
for (int start = first; start < last; start += %(BATCH)d) {
    const int m = last - start < %(BATCH)d ? last - start : %(BATCH)d;
#pragma clang loop vectorize(assume_safety)
    for (int k = 0; k < m; ++k) {
        const int c = start + k;
        const float dx = x0 - xs[3 * c], dy = x1 - xs[3 * c + 1], dz = x2 - xs[3 * c + 2];
        const float d2 = dx * dx + dy * dy + dz * dz;
        const int j = id[c];
        taken[k] = (d2 < r2) & ((j > i) | ((j < i) & (lower_too != 0)));
        near[k] = taken[k] & (d2 < s2);
    }
    for (int k = 0; k < m; ++k) {
        if (!taken[k])  // most candidates are not: the branch is well predicted
            continue;
        if (in + out >= max_neighbors) {
            ++dropped;
            continue;
        }
        const int j = id[start + k];
        if (near[k])
            row[in++] = j;
        else
            row[max_neighbors - 1 - out++] = j;
    }
}
return wp::vec3i(in, out, dropped);
#endif
""" % {"BATCH": BATCH})
def scan_cell_cpu(x_sorted: wp.array(dtype=wp.vec3), ids: wp.array(dtype=wp.int32), first: int, last: int, xi: wp.vec3,
                  i: int, lower_too: int, r2: float, s2: float, indices: wp.array(dtype=wp.int32), base: int,
                  max_neighbors: int, inner: int, skin: int) -> wp.vec3i:
    """`scan_cell` in C++ that LLVM vectorises: the distance tests eight wide over the sorted
    positions (contiguous: no gathers), then the entries of the few candidates taken."""
    ...


def make_build_lists(scan, bands: bool, name: str):
    """The list build with `scan` for each cell's candidates: Warp's loop (CUDA) or the CPU's C++ one.
    With `bands` the entries are ordered in three bands by distance, for Warp's pair loops (CUDA);
    without, in two (the CPU's pair loops are vectorised and run over lists trimmed each step,
    NeighborLists.trim): the counts_inner entries first, the others after (no partition pass)."""

    @wp.kernel(name=name)
    def build_lists(
        x: wp.array(dtype=wp.vec3),
        x_sorted: wp.array(dtype=wp.vec3),
        keys: wp.array(dtype=wp.int32),
        ids: wp.array(dtype=wp.int32),
        start: wp.array(dtype=wp.int32),
        end: wp.array(dtype=wp.int32),
        count: int,
        inv_width: float,
        radius: float,
        support: float,
        inner_support: float,
        max_neighbors: int,
        half: int,
        counts: wp.array(dtype=wp.int32),
        counts_inner: wp.array(dtype=wp.int32),
        indices: wp.array(dtype=wp.int32),
        overflow: wp.array(dtype=wp.int32),
        chunks: int,
        chunk: int,
    ):
        """Every other particle within `radius` (with `half`, each pair under one of its two particles),
        and counts_inner[i] entries from the start that hold every particle that can come within
        `inner_support` while the lists stay valid (those within inner_support + radius - support:
        the skin's width). With `bands`, in bands by distance: within `inner_support`, then within
        `support`, then the skin.

        Warp's pair loops test each entry against the supports; with the list in that order each test
        goes the same way for long runs and the processor predicts it (a pass over the droplet's lists:
        1.9 -> 0.5 ms for the loop alone on the CPU, when it ran them). A loop over pairs within
        `inner_support` alone stops at counts_inner. The back band's entries are gathered at the end of
        the row and moved up after; the bands are then split by two-pointer partitions."""
        i = chunk_item(wp.tid(), chunk, chunks)
        xi = x[i]
        r2 = radius * radius
        near = wp.min(inner_support + radius - support, radius)
        s2 = support * support
        if not wp.static(bands):
            s2 = near * near  # the front: what counts_inner counts
        base = i * max_neighbors
        inner = int(0)
        skin = int(0)
        cell = cell_of(xi, inv_width)  # as bucket_keys found it: the same float
        width = 1.0 / inv_width
        own = (STENCIL * STENCIL * STENCIL - 1) // 2
        first = wp.where(half != 0, own, 0)  # the cells in turn: `own` is the particle's, those after it one side of it
        for offset in range(first, STENCIL * STENCIL * STENCIL):
            o = wp.vec3i(offset // (STENCIL * STENCIL) - CELL_REACH, (offset // STENCIL) % STENCIL - CELL_REACH,
                         offset % STENCIL - CELL_REACH)
            gap = wp.vec3(0.0, 0.0, 0.0)  # from xi to the cell's box
            for a in range(3):
                lo = float(cell[a] + o[a]) * width
                gap[a] = wp.max(wp.max(lo - xi[a], xi[a] - (lo + width)), 0.0)
            if wp.dot(gap, gap) >= r2:
                continue
            b = bucket_of(cell + o)
            if not occupied(b, start, keys, count):
                continue
            lower_too = wp.where(offset != own or half == 0, 1, 0)  # in its own cell a half list takes higher indices only
            got = scan(x_sorted, ids, start[b], end[b], xi, i, lower_too, r2, s2, indices, base, max_neighbors, inner,
                       skin)
            inner = got[0]
            skin = got[1]
            if got[2] != 0:
                wp.atomic_add(overflow, chunk, got[2])
        for k in range(skin):  # forwards: each write lands below every entry still to be read
            indices[base + inner + k] = indices[base + max_neighbors - skin + k]
        counts[i] = inner + skin
        if wp.static(bands):
            near_count = inner + skin
            if near < support:
                near_count = split_band(xi, x, indices, base, inner, near * near)
            elif near < radius:
                near_count = inner + split_band(xi, x, indices, base + inner, skin, near * near)
            counts_inner[i] = near_count
            if inner_support < support:
                split_band(xi, x, indices, base, wp.min(inner, near_count), inner_support * inner_support)
        else:
            counts_inner[i] = inner

    return build_lists


build_lists = make_build_lists(scan_cell, True, "build_lists")  # Warp's: CUDA's
build_lists_cpu = make_build_lists(scan_cell_cpu, False, "build_lists_cpu")


@wp.kernel
def find_drift(x: wp.array(dtype=wp.vec3), x_built: wp.array(dtype=wp.vec3), reach: wp.array(dtype=float),
               budget: float, drifted: wp.array(dtype=wp.int32), chunks: int, chunk: int):
    """drifted[0] = 1 if some particle's distance from where the lists were built plus its reach
    exceeds `budget` (or is not finite: the lists are then rebuilt, as before any step, and the
    health check stops the run)."""
    i = chunk_item(wp.tid(), chunk, chunks)
    near = wp.length(x[i] - x_built[i]) + reach[i] <= budget
    if not near:
        drifted[0] = 1  # every writer writes the same value


@wp.func
def trim_row(indices: wp.array(dtype=wp.int32), base: int, count: int, count_inner: int, x: wp.array(dtype=wp.vec3),
             xi: wp.vec3, reach: wp.array(dtype=float), ri: float, support: float, inner_support: float,
             max_neighbors: int, step_indices: wp.array(dtype=wp.int32)) -> wp.vec2i:
    """One particle's trimmed row (see make_trim_lists): (the entries within the inner reach, the others kept)."""
    inner = int(0)
    outer = int(0)
    for k in range(count):
        j = indices[base + k]
        d = xi - x[j]
        d2 = wp.dot(d, d)
        r = ri + reach[j]
        a = inner_support + r
        b = support + r
        near = wp.where(k < count_inner, wp.where(d2 < a * a, 1, 0), 0)
        within = wp.where(d2 < b * b, 1, 0)
        # written to both ends, kept at one or neither (no branch on which)
        step_indices[base + inner] = j
        step_indices[base + max_neighbors - 1 - outer] = j
        inner += near
        outer += within - near
    for k in range(outer):  # forwards: each write lands below every entry still to be read
        step_indices[base + inner + k] = step_indices[base + max_neighbors - outer + k]
    return wp.vec2i(inner, outer)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::vec2i();
#else
const int* list = (const int*)(indices.data) + base;
int* out = (int*)(step_indices.data) + base;
const float* xs = (const float*)(x.data);
const float* rs = (const float*)(reach.data);
const float x0 = xi[0], x1 = xi[1], x2 = xi[2];
int inner = 0, outer = 0;
int near[%(BATCH)d], within[%(BATCH)d];
for (int start = 0; start < count; start += %(BATCH)d) {
    const int m = count - start < %(BATCH)d ? count - start : %(BATCH)d;
#pragma clang loop vectorize(assume_safety)
    for (int k = 0; k < m; ++k) {
        const int j = list[start + k];
        const float dx = x0 - xs[3 * j], dy = x1 - xs[3 * j + 1], dz = x2 - xs[3 * j + 2];
        const float d2 = dx * dx + dy * dy + dz * dz;
        const float r = ri + rs[j], a = inner_support + r, b = support + r;
        near[k] = (start + k < count_inner) & (d2 < a * a);
        within[k] = d2 < b * b;
    }
    for (int k = 0; k < m; ++k) {  // written to both ends, kept at one or neither (no branch on which)
        const int j = list[start + k];
        out[inner] = j;
        out[max_neighbors - 1 - outer] = j;
        inner += near[k];
        outer += within[k] - near[k];
    }
}
for (int k = 0; k < outer; ++k)  // forwards: each write lands below every entry still to be read
    out[inner + k] = out[max_neighbors - outer + k];
return wp::vec2i(inner, outer);
#endif
""" % {"BATCH": BATCH})
def trim_list_cpu(indices: wp.array(dtype=wp.int32), base: int, count: int, count_inner: int, x: wp.array(dtype=wp.vec3),
                  xi: wp.vec3, reach: wp.array(dtype=float), ri: float, support: float, inner_support: float,
                  max_neighbors: int, step_indices: wp.array(dtype=wp.int32)) -> wp.vec2i:
    """`trim_row` in C++ that LLVM vectorises (the distance tests eight wide, then the compaction)."""
    ...


def make_trim_lists(trim, name: str):
    """The step's trim with `trim` for each row: Warp's loop (CUDA) or the CPU's C++ one."""

    @wp.kernel(name=name)
    def trim_lists(
        x: wp.array(dtype=wp.vec3),
        reach: wp.array(dtype=float),
        counts: wp.array(dtype=wp.int32),
        counts_inner: wp.array(dtype=wp.int32),
        indices: wp.array(dtype=wp.int32),
        max_neighbors: int,
        support: float,
        inner_support: float,
        step_counts: wp.array(dtype=wp.int32),
        step_counts_inner: wp.array(dtype=wp.int32),
        step_indices: wp.array(dtype=wp.int32),
        chunks: int,
        chunk: int,
    ):
        """The entries of the built lists that can come within the supports in this step: the pair
        (i, j) when |x_i - x_j| < support + reach_i + reach_j, where reach is how far the step may move
        each particle from x (its x*); first those within inner_support + reach_i + reach_j (taken from
        the built lists' inner part, which holds them all), then the rest. The built lists allow for the
        largest reach and for drift since they were built; most particles move far less (BENCHMARKS.md)."""
        i = chunk_item(wp.tid(), chunk, chunks)
        kept = trim(indices, i * max_neighbors, counts[i], counts_inner[i], x, x[i], reach, reach[i], support,
                    inner_support, max_neighbors, step_indices)
        step_counts[i] = kept[0] + kept[1]
        step_counts_inner[i] = kept[0]

    return trim_lists


trim_lists = make_trim_lists(trim_row, "trim_lists")  # Warp's: CUDA's
trim_lists_cpu = make_trim_lists(trim_list_cpu, "trim_lists_cpu")


class NeighborLists:
    """Per-particle lists of every other particle within `radius` (self excluded); the first
    counts_inner[i] entries of particle i hold all that can be within `inner_support` while the
    lists are valid (the pairs may shrink by radius - support until then). On CUDA (Warp's build)
    those within `inner_support` come first, then those within `support`, then the rest. Each
    step `trim` keeps in step_* the entries the step can need (the pair passes read those). With `half`, each pair is
    listed once, under one of its particles: pair loops then add each pair's mirror to the other
    particle (meniscus.objective.pair_sums), half the kernel evaluations; CPU loops do so (threads summing into
    their own rows: no two write the same value), CUDA keeps full lists and gathers.

    `refresh` keeps the lists while every particle is within `slack` of where they were built
    (`radius` must include twice the slack); on CUDA it rebuilds every step (no slack).
    `builds` counts the builds issued from the host: a captured step's replays are not counted."""

    def __init__(self, capacity: int, radius: float, support: float, launch: Launcher,
                 max_neighbors: int = MAX_NEIGHBORS, inner_support: float | None = None, slack: float = 0.0,
                 half: bool = False) -> None:
        """radius: support + 2 (trust + slack), trust the largest reach `refresh` and `trim` are given."""
        device = launch.device
        self.half = half
        self.radius = radius
        self.slack = slack if device == "cpu" else 0.0
        self.trust = 0.5 * (radius - support) - slack  # the largest reach a particle may be given
        self.support = support  # the pair passes' reach (on CUDA entries within it come first in each list)
        self.inner_support = support if inner_support is None else inner_support  # the gradient pass's
        self.launch = launch
        self.max_neighbors = max_neighbors
        buckets = 1 << (3 * BUCKET_BITS)
        self.bucket_start = wp.zeros(buckets, dtype=wp.int32, device=device)
        self.bucket_end = wp.zeros(buckets, dtype=wp.int32, device=device)
        self.keys = wp.zeros(2 * capacity, dtype=wp.int32, device=device)  # the sort's room: twice the particles
        self.ids = wp.zeros(2 * capacity, dtype=wp.int32, device=device)
        self.x_sorted = wp.zeros(capacity, dtype=wp.vec3, device=device)
        self.inv_width = CELL_REACH / (CELL_MARGIN * radius)
        self.counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.counts_inner = wp.zeros(capacity, dtype=wp.int32, device=device)  # the entries that can be within inner_support
        self.indices = wp.zeros(capacity * max_neighbors, dtype=wp.int32, device=device)
        # the entries that can come within the supports in the current step (`trim`)
        self.step_counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.step_counts_inner = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.step_indices = wp.zeros(capacity * max_neighbors, dtype=wp.int32, device=device)
        self.trim_kernel = trim_lists_cpu if device == "cpu" else trim_lists
        self.build_kernel = build_lists_cpu if device == "cpu" else build_lists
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

    def refresh(self, x: wp.array, count: int, reach: wp.array) -> None:
        """Lists that hold every pair that can come within the supports while each particle i stays
        within reach[i] (at most `trust`) of x[i]: kept if they are. A pair left out was at least
        radius = support + 2 (trust + slack) apart where they were built, so they are while every
        particle's drift since then plus its reach stays within trust + slack (a particle with a
        small reach may drift further than the slack). The test's outcome stays on the device (a
        conditional node in a captured step)."""
        if self.current and self.slack > 0.0:
            self.recheck(x, count, reach)
        else:
            self._rebuild(x, count)
        self.current = True

    def recheck(self, x: wp.array, count: int, reach: wp.array) -> None:
        """Rebuild if the lists no longer hold for these reaches (refresh's test: after reaches grew
        within a step). Lists built every step (no slack) always hold."""
        if self.slack > 0.0:
            self.drifted.zero_()
            self.launch(find_drift, count, [x, self.x_built, reach, self.trust + self.slack, self.drifted], light=True)
            wp.capture_if(self.drifted, on_true=self._rebuild, x=x, count=count)

    def trim(self, x: wp.array, reach: wp.array, count: int) -> None:
        """step_counts, step_counts_inner and step_indices: the lists' entries that can come within
        the supports while each particle i stays within reach[i] of x[i] (at most the trust region
        the lists were built for)."""
        self.launch(self.trim_kernel, count,
                    [x, reach, self.counts, self.counts_inner, self.indices, self.max_neighbors, self.support,
                     self.inner_support, self.step_counts, self.step_counts_inner, self.step_indices])

    def state_dict(self, n: int) -> dict[str, np.ndarray]:
        """Pairs dropped from a list since the start (meniscus.state.StatePart)."""
        return {"overflow": self.overflow.numpy().sum(keepdims=True)}

    def load_state_dict(self, state: dict[str, np.ndarray], n: int) -> None:
        self.overflow.zero_()
        self.overflow[:1].assign(state["overflow"])

    def _rebuild(self, x: wp.array, count: int) -> None:
        self._build(x, count)
        if self.slack > 0.0:
            wp.copy(self.x_built, x, count=count)

    def _build(self, x: wp.array, count: int) -> None:
        self._sort(x, count)
        self.launch(self.build_kernel, count,
                    [x, self.x_sorted, self.keys, self.ids, self.bucket_start, self.bucket_end, count, self.inv_width,
                     self.radius, self.support, self.inner_support, self.max_neighbors, int(self.half), self.counts,
                     self.counts_inner, self.indices, self.overflow])
        self.builds += 1

    def _sort(self, x: wp.array, count: int) -> None:
        """The particles sorted by bucket, each bucket's range, and the positions in that order."""
        self.launch(bucket_keys, count, [x, self.inv_width, self.keys, self.ids], light=True)
        wp.utils.radix_sort_pairs(self.keys, self.ids, count, 0, 3 * BUCKET_BITS)
        self.launch(mark_buckets, count,
                    [self.keys, self.ids, x, count, self.bucket_start, self.bucket_end, self.x_sorted], light=True)
