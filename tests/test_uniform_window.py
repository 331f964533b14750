"""The candidate-model study (validation.studies.uniform_window): its patch still applies to the
package, its half-space map is the kernel's, and its first moments are the pair sums."""

import numpy as np

from meniscus.kernels import SIGMA, spline_w_numpy
from validation.studies.uniform_window import first_moments, half_space_map, patched_package


def test_the_patch_applies_to_the_package_as_it_is(tmp_path):
    root = patched_package(tmp_path)
    assert "offset[i]" in (root / "meniscus/objective/total.py").read_text()
    assert "self.offset" in (root / "meniscus/objective/evaluate.py").read_text()


def test_a_uniform_liquid_misses_half_its_kernel_at_the_surface_and_nothing_a_support_deep():
    moment, deficit = half_space_map(2.4)
    assert abs(deficit[-1] - 0.5) < 1e-3 and moment[-1] > 0.1  # at the surface: the largest moment
    assert abs(deficit[0]) < 1e-6 and abs(moment[0]) < 1e-6  # a whole support deep
    assert np.all(np.diff(deficit) >= -1e-12)  # more moment, more deficit: D is a function of |b|


def test_first_moments_are_the_pair_sums():
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 4.0, (60, 3))
    h, volume = 1.3, 0.7
    d = x[None, :, :] - x[:, None, :]  # x_j - x_i
    w = volume * SIGMA / h**3 * spline_w_numpy(np.linalg.norm(d, axis=2) / h)
    np.fill_diagonal(w, 0.0)
    assert np.allclose(first_moments(x, h, volume), (w[:, :, None] * d).sum(1), atol=1e-12)


def test_a_lattice_slabs_outer_layer_reads_a_uniform_liquids_deficit_or_more():
    """The calibration's premise: the outer layer of a flat lattice face misses 0.209 of its kernel
    sum, less than the 0.25 a uniform liquid misses at its first moment, so the candidate's
    expansion side pays nothing there; a layer a support deep has no offset."""
    from meniscus.scene import Scene
    from validation.studies.uniform_window import candidate_interfaces

    scene = Scene.load("droplet", ['simulation.device="cpu"'])
    slab = candidate_interfaces(scene.interfaces)
    offsets = slab.offsets((np.arange(16) + 0.5) * scene.spacing)
    assert 0.23 < offsets[0] < 0.27 and offsets[0] > 0.209 + 0.02
    assert 0.0 < offsets[1] < 0.01 and np.all(offsets[4:12] < 1e-9)


# --- the exact candidate (validation.studies.moment_kernels) ----------------------------------

def test_the_exact_patch_applies_to_the_package_as_it_is(tmp_path):
    from validation.studies.uniform_window import EXACT_PATCH

    root = patched_package(tmp_path, EXACT_PATCH)
    assert "moment_grad" in (root / "meniscus/objective/total.py").read_text()
    assert "moment_kernels.moment_gradient_pairs" in (root / "meniscus/objective/evaluate.py").read_text()


def test_the_rounded_offset_is_the_half_space_map_shifted_and_smooth_at_zero():
    from validation.studies.moment_kernels import EPSILON, offset_numpy, offset_table

    h = 2.4
    step, table = offset_table(h)
    moment, deficit = half_space_map(h)
    assert table[0] == 0.0 and abs(table[-1] - deficit[-1]) < 1e-12
    s = np.array([2.0, 4.0, 8.0]) * EPSILON
    assert np.allclose(offset_numpy(s, step, table), np.interp(s - EPSILON / 2, moment, deficit), atol=1e-4)
    slope = np.diff(table) / step
    assert abs(slope[0]) < 0.01 * slope[len(table) // 4]  # no cone at b = 0
    near = slice(0, int(4 * EPSILON / step))  # no jump in the slope where the rounding meets the map
    assert np.max(np.abs(np.diff(slope[near]))) < 0.02 * np.max(slope[near])


def moment_gradient_numpy(x: np.ndarray, pull: np.ndarray, h: float, volume: float) -> np.ndarray:
    """sum_k c_k . db_k / dx_i written out pair by pair over all pairs (the formula the kernel uses)."""
    from meniscus.kernels import spline_dw_numpy

    d = x[:, None, :] - x[None, :, :]  # x_i - x_j
    r = np.linalg.norm(d, axis=2)
    np.fill_diagonal(r, 1.0)
    w = SIGMA / h**3 * spline_w_numpy(r / h)
    gw = (SIGMA / h**4 * spline_dw_numpy(r / h) / r)[:, :, None] * d
    np.fill_diagonal(w, 0.0)
    gw[np.arange(len(x)), np.arange(len(x))] = 0.0
    dc = pull[None, :, :] - pull[:, None, :]  # c_j - c_i
    return volume * ((dc * d).sum(2)[:, :, None] * gw + w[:, :, None] * dc).sum(1)


def test_the_moment_gradient_formula_is_the_derivative_of_an_energy_of_the_moments():
    """E = sum_i Phi(b_i) with Phi(b) = a . b + |b|^2: the pair formula against central differences
    in float64 (the formula with c_i + c_j instead of c_j - c_i, a sign slip, fails this)."""
    rng = np.random.default_rng(5)
    x = rng.uniform(0.0, 3.0, (50, 3))
    h, volume, a = 1.3, 0.7, np.array([0.3, -0.2, 0.5])

    def energy(y):
        b = first_moments(y, h, volume)
        return float((b @ a).sum() + (b**2).sum())

    pull = a[None, :] + 2.0 * first_moments(x, h, volume)
    g = moment_gradient_numpy(x, pull, h, volume)
    e = 1e-6
    for k in rng.choice(len(x), 6, replace=False):
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[k, c] += e
            xm[k, c] -= e
            assert abs((energy(xp) - energy(xm)) / (2 * e) - g[k, c]) < 1e-6 * (1.0 + abs(g[k, c]))


def test_the_moment_kernels_give_the_pair_sums_with_half_lists():
    """moment_pairs and moment_gradient_pairs on half lists (each pair once) against first_moments
    and the pair formula over all pairs."""
    import warp as wp

    from meniscus.params import FluidParams
    from validation.studies.moment_kernels import moment_gradient_pairs, moment_pairs

    wp.init()
    rng = np.random.default_rng(7)
    n, h, mass, rho0 = 64, 1.3, 0.9, 1.5
    x = rng.uniform(0.0, 3.0, (n, 3))
    pull = rng.normal(size=(n, 3))
    width = n
    index = np.zeros(n * width, np.int32)
    count = np.zeros(n, np.int32)
    for i in range(n):
        js = [j for j in range(i + 1, n) if np.linalg.norm(x[i] - x[j]) < 1.2 * h]  # a skin beyond h
        index[i * width: i * width + len(js)] = js
        count[i] = len(js)
    P = FluidParams()
    P.h, P.mass, P.rho0, P.max_neighbors, P.half_pairs = h, mass, rho0, width, 1
    dev = "cpu"
    args = [wp.array(count, dtype=wp.int32, device=dev), wp.array(index, dtype=wp.int32, device=dev),
            wp.array(x.astype(np.float32), dtype=wp.vec3, device=dev), P]
    rows = wp.zeros((1, n), dtype=wp.vec4, device=dev)
    wp.launch(moment_pairs, n, [*args, wp.zeros(1, dtype=wp.int32, device=dev), rows, 1, 0], device=dev)
    b = rows.numpy()[0, :, :3]
    assert np.allclose(b, first_moments(x, h, mass / rho0), atol=2e-5)
    rows.zero_()
    wp.launch(moment_gradient_pairs, n, [*args, wp.array(pull.astype(np.float32), dtype=wp.vec3, device=dev), rows, 1, 0],
              device=dev)
    assert np.allclose(rows.numpy()[0, :, :3], moment_gradient_numpy(x, pull, h, mass / rho0), atol=2e-4)


def test_the_exact_slabs_gradient_includes_the_offsets_own():
    """The exact candidate's slab energy against central differences, free and on a solid: without
    the offset's term the gradient misses (checked: 1e-2 of the largest component and more)."""
    from meniscus.scene import Scene
    from validation.studies.uniform_window import candidate_interfaces

    scene = Scene.load("droplet", ['simulation.device="cpu"'])
    slab = candidate_interfaces(scene.interfaces, exact=True)
    rng = np.random.default_rng(0)
    for solid in (None, 0.04):
        z = (np.arange(16) + 0.5 + 0.05 * rng.normal(size=16)) * scene.spacing
        g = slab._energy(z, solid, gradient=True)[1]
        step = 1e-6 * scene.spacing
        fd = np.array([(slab._energy(z + step * np.eye(16)[m], solid).sum()
                        - slab._energy(z - step * np.eye(16)[m], solid).sum()) / (2 * step) for m in range(16)])
        assert np.abs(fd - g).max() < 1e-6 * np.abs(fd).max(), solid
