"""The layering study's measure (validation.studies.layering) against point sets whose answer is
known: concentric shells one d0 apart read as layered, with their spacing, and uniform random
points in the same sphere read at the counting-noise floor."""

import numpy as np

from validation.studies.layering import fit_sphere, measure


def shells(radius: float, spacing: float, rng) -> np.ndarray:
    """Points on concentric spheres `spacing` apart, at an even area density of one per d0^2."""
    out = []
    r = radius
    while r > 1.0:
        n = int(4.0 * np.pi * r * r)
        v = rng.normal(size=(n, 3))
        out.append(r * v / np.linalg.norm(v, axis=1, keepdims=True))
        r -= spacing
    return np.concatenate(out)


def ball(count: int, radius: float, rng) -> np.ndarray:
    p = rng.uniform(-radius, radius, (4 * count, 3))
    return p[(p**2).sum(1) < radius**2][:count]


def test_a_sphere_is_fitted_through_points_on_it():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(500, 3))
    centre, radius = fit_sphere(np.array([1.0, -2.0, 3.0]) + 7.5 * v / np.linalg.norm(v, axis=1, keepdims=True))
    assert np.allclose(centre, [1.0, -2.0, 3.0], atol=1e-9) and abs(radius - 7.5) < 1e-9


def test_shells_read_as_layers_and_a_uniform_ball_as_noise():
    rng = np.random.default_rng(1)
    layered = measure(shells(10.0, 1.0, rng), None)
    uniform = measure(ball(4000, 10.0, rng), None)
    assert layered["shell_contrast"] > 2.0, layered
    assert abs(layered["layer_spacing_d0"] - 1.0) < 0.15, layered
    assert uniform["shell_contrast"] < 2.0 * uniform["floor"], uniform
    assert uniform["floor"] < 0.25, uniform  # counting noise only: the shells' areas are divided out


def test_flat_layers_on_a_plate_read_as_wall_layering():
    rng = np.random.default_rng(2)
    x = ball(6000, 12.0, rng)
    x = x[x[:, 2] > 0.0]  # a hemisphere on the plate at z = 0
    uniform = measure(x, 0.0)["wall_contrast"]
    x[:, 2] = np.where(x[:, 2] < 4.0, np.floor(x[:, 2]) + 0.5, x[:, 2])  # the lowest 4 d0 in layers
    assert measure(x, 0.0)["wall_contrast"] > 2.0 > 4.0 * uniform


def test_a_drop_off_the_plate_has_no_wall_layers():
    x = ball(3000, 8.0, np.random.default_rng(4)) + np.array([0.0, 0.0, 12.0])
    assert measure(x, 0.0)["wall_contrast"] is None
