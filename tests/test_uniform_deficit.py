"""The uniform liquid's deficit that the expansion side does not count (meniscus.objective.uniform_deficit):
its map against the half-space integral, the first moments and their gradient term against pair
sums and finite differences, and both backends' pair loops against them."""

import numpy as np
import pytest

from meniscus.kernels import SIGMA, spline_dw_numpy, spline_w_numpy
from meniscus.objective.uniform_deficit import EDGE_DEPTH, ROUNDING, deficit_numpy, deficit_table, half_space_map
from tests.test_descent import disordered_block


def first_moments(x: np.ndarray, h: float, volume: float) -> np.ndarray:
    """b_i = V sum_j W_ij (x_j - x_i) over all pairs."""
    d = x[None, :, :] - x[:, None, :]  # x_j - x_i
    w = volume * SIGMA / h**3 * spline_w_numpy(np.linalg.norm(d, axis=2) / h)
    np.fill_diagonal(w, 0.0)
    return (w[:, :, None] * d).sum(1)


def moment_gradient(x: np.ndarray, pull: np.ndarray, h: float, volume: float) -> np.ndarray:
    """sum_k c_k . db_k / dx_i written out pair by pair over all pairs (the pair term of the module's docstring)."""
    d = x[:, None, :] - x[None, :, :]  # x_i - x_j
    r = np.linalg.norm(d, axis=2)
    np.fill_diagonal(r, 1.0)
    w = SIGMA / h**3 * spline_w_numpy(r / h)
    grad_w = (SIGMA / h**4 * spline_dw_numpy(r / h) / r)[:, :, None] * d
    np.fill_diagonal(w, 0.0)
    grad_w[np.arange(len(x)), np.arange(len(x))] = 0.0
    dc = pull[None, :, :] - pull[:, None, :]  # c_j - c_i
    return volume * ((dc * d).sum(2)[:, :, None] * grad_w + w[:, :, None] * dc).sum(1)


def test_the_map_is_the_half_space_integral_of_w():
    """D and |b| at depths below a flat surface, down to the outermost layer's depth, against a direct
    quadrature of W over the liquid's side (a fine grid, independent of the map's plane integrals),
    and the map's slope h / depth there by a difference of two quadratures; D is 0 a support deep,
    rises with |b|, and goes on from the outermost layer's depth with that slope up to 1/2."""
    h, spacing = 1.0, 1.0 / 2.4
    moment, deficit = half_space_map(h, spacing)
    assert abs(deficit[-1] - 0.5) < 1e-9 and abs(deficit[0]) < 1e-6 and np.all(np.diff(deficit) >= -1e-12)
    g = np.linspace(-h, h, 161)
    cell = (g[1] - g[0]) ** 3
    gx, gy, gz = np.meshgrid(g, g, g, indexing="ij")
    w = SIGMA / h**3 * spline_w_numpy(np.sqrt(gx**2 + gy**2 + gz**2) / h) * cell

    def quadrature(depth):
        inside = gz <= depth  # the liquid lies below the surface at height `depth` above the point
        return w[~inside].sum(), abs((w * gz)[inside].sum()) / h

    for depth in (0.25, 0.5):
        missing, b = quadrature(depth)
        assert np.interp(b, moment, deficit) == pytest.approx(missing, abs=2e-3)
    (d1, b1), (d2, b2) = quadrature(0.25 + 0.5 * (g[1] - g[0])), quadrature(0.35 + 0.5 * (g[1] - g[0]))
    assert (d2 - d1) / (b2 - b1) == pytest.approx(h / 0.3, rel=0.02)
    edge = EDGE_DEPTH * spacing
    beyond = deficit > 0.3  # past the outermost layer's 0.23 (the half-space's own slope there exceeds 7)
    line = np.diff(deficit[beyond]) / np.diff(moment[beyond])
    assert np.allclose(line, h / edge, rtol=1e-6)
    at_edge = quadrature(edge + 0.5 * (g[1] - g[0]))
    assert np.interp(at_edge[1], moment, deficit) == pytest.approx(at_edge[0], abs=3e-3)


def test_the_table_is_the_map_rounded_at_zero_and_shifted_beyond():
    step, table = deficit_table(2.4, 1.0)
    moment, deficit = half_space_map(2.4, 1.0)
    assert table[0] == 0.0 and abs(table[-1] - deficit[-1]) < 1e-6
    s = np.array([2.0, 4.0, 8.0]) * ROUNDING
    assert np.allclose(deficit_numpy(s, step, table)[0], np.interp(s - ROUNDING / 2, moment, deficit), atol=1e-4)
    slope = np.diff(table.astype(np.float64)) / step
    assert abs(slope[0]) < 0.01 * slope[len(table) // 4]  # no cone at b = 0
    near = slice(0, int(4 * ROUNDING / step))  # no jump in the slope where the rounding meets the map
    assert np.max(np.abs(np.diff(slope[near]))) < 0.02 * np.max(slope[near])
    value, rise = deficit_numpy(np.array([0.05, 0.05 + 1e-7]), step, table)
    assert rise[0] == pytest.approx((value[1] - value[0]) / 1e-7, rel=1e-3)  # the slope is the segment's


def test_the_moment_term_is_the_derivative_of_an_energy_of_the_moments():
    """E = sum_i Phi(b_i) with Phi(b) = a . b + |b|^2, so c_i = a + 2 b_i: the pair term against
    central differences in float64 (with c_i + c_j for c_j - c_i, a sign slip, it fails)."""
    rng = np.random.default_rng(5)
    x = rng.uniform(0.0, 3.0, (50, 3))
    h, volume, a = 1.3, 0.7, np.array([0.3, -0.2, 0.5])

    def energy(y):
        b = first_moments(y, h, volume)
        return float((b @ a).sum() + (b**2).sum())

    g = moment_gradient(x, a[None, :] + 2.0 * first_moments(x, h, volume), h, volume)
    e = 1e-6
    for k in rng.choice(len(x), 6, replace=False):
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[k, c] += e
            xm[k, c] -= e
            assert abs((energy(xp) - energy(xm)) / (2 * e) - g[k, c]) < 1e-6 * (1.0 + abs(g[k, c]))


@pytest.mark.parametrize("half", [True, False])
def test_both_loops_sum_the_moments_and_their_gradient_term(half: bool):
    """The density pass's b and the gradient pass's moment term (with f' = 0, so that the bulk's pair
    force is off, and random pulls), Warp's loop and the CPU's, against the pair sums above on a
    disordered block with half lists and full."""
    from meniscus.backend import cpu_pair_loops as passes

    sim = disordered_block(half, 0.07)
    nb, n, o, P = sim.neighbors, sim.count, sim.solver.objective, sim.params
    x = sim.x.numpy()[:n].astype(np.float64)
    want_b = first_moments(x, P.h, P.moment_volume)
    pull = np.zeros((o.fields.pull.shape[0], 3), np.float32)
    pull[:n] = np.random.default_rng(4).normal(size=(n, 3))
    want_g = moment_gradient(x, pull[:n].astype(np.float64), P.h, P.moment_volume)
    o.fields.pull.assign(pull)
    o.fields.fp.zero_()
    for density, gradient in ((passes.density_pairs, passes.gradient_pairs), (passes.density_pairs_cpu, passes.gradient_pairs_cpu)):
        o.pair_sums.zero_()
        o.moment_sums.zero_()
        sim.solver.minimizer.done.zero_()
        sim.launch(density, n, [nb.counts, nb.indices, sim.x, P, sim.solver.minimizer.done, o.pair_sums, o.moment_sums,
                                o.pair_energy])
        b = o.moment_sums.numpy()[:, :n, :3].sum(0)
        assert np.abs(b - want_b).max() < 1e-4 * np.abs(want_b).max()
        o.pair_sums.zero_()
        o.pair_grad_w.zero_()
        sim.launch(gradient, n, [nb.counts_inner, nb.indices, sim.x, P, o.fields.fp, o.fields.fpp, o.fields.pull,
                                 o.pair_sums, o.pair_grad_w])
        g = o.pair_sums.numpy()[:, :n, :3].sum(0)
        assert np.abs(g - want_g).max() < 1e-4 * np.abs(want_g).max()


def test_a_uniform_liquids_flat_face_is_not_pulled_by_the_expansion_side():
    """The premise of sigma's split (meniscus.surface_units.expansion_sigma): on a flat lattice face
    the outer layer misses less of its kernel sum (0.209) than a uniform liquid does at its first
    moment, so it keeps no expansion energy, and a layer a support deep reads no deficit."""
    from meniscus.kernels import lattice_weights

    spacing, h = 1.0, 2.4
    offsets, w = lattice_weights(spacing, h)
    step, table = deficit_table(h, spacing)
    for depth, (missing_lo, missing_hi) in ((0, (0.205, 0.212)), (3, (-1e-12, 1e-12))):
        present = offsets[:, 2] <= depth
        missing = w[~present].sum() / w.sum()
        b = abs((w * offsets[:, 2])[present].sum()) / w.sum() * spacing / h
        uniform = float(deficit_numpy(np.array([b]), step, table)[0][0])
        assert missing_lo < missing < missing_hi
        assert uniform >= missing
