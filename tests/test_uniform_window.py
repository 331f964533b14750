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
