"""Contact-angle measurement on synthetic drops of known angle (lattice-filled spherical caps)."""

import math

import numpy as np
import pytest

from meniscus.analysis.contact_angle import drop_angle


def lattice_cap(theta_deg: float, volume_particles: int = 2200, d0: float = 0.005) -> np.ndarray:
    """Lattice points (spacing d0, first layer d0/2 above z = 0) inside a cap of contact angle theta."""
    t = math.radians(theta_deg)
    # cap volume = pi R^3 (2 + cos t)(1 - cos t)^2 / 3 for a sphere of radius R cut at R cos(pi - t)
    shape = math.pi * (2 + math.cos(t)) * (1 - math.cos(t)) ** 2 / 3
    radius = (volume_particles * d0**3 / shape) ** (1 / 3)
    zc = -radius * math.cos(t)
    n = int(radius / d0) + 2
    k = np.arange(-n, n + 1) * d0
    g = np.array(np.meshgrid(k, k, np.arange(0, 2 * n + 2) * d0 + d0 / 2, indexing="ij")).reshape(3, -1).T
    inside = np.linalg.norm(g - np.array([0.0, 0.0, zc]), axis=1) <= radius
    return g[inside]


@pytest.mark.parametrize("theta", [40.0, 90.0, 140.0])
def test_both_estimates_recover_the_cap_angle(theta):
    x = lattice_cap(theta)
    est = drop_angle(x, 0.0, 0.005, 0.012)
    assert est.cap_degrees == pytest.approx(theta, abs=6.0)
    assert est.height_degrees == pytest.approx(theta, abs=8.0)


def test_a_film_has_no_cap_but_a_height_angle():
    x = lattice_cap(12.0)
    est = drop_angle(x, 0.0, 0.005, 0.012)
    assert est.cap_degrees is None and est.height_degrees < 25.0


def interfaces(**surface):
    from meniscus.scene import Scene

    return Scene.from_dict({"surface_tension": surface or {"sigma": 4.27},
                            "fluid": [{"shape": "sphere", "radius": 0.01}]}).interfaces


def test_interface_energy_gradient_is_the_energys():
    """The slab relaxation's analytic gradient against central differences, on a solid and free."""
    model = interfaces()
    rng = np.random.default_rng(3)
    z = (np.arange(16) + 0.5 + rng.normal(0.0, 0.08, 16)) * model.spacing
    for solid in (None, 0.8 * model.cohesion):
        _, grad = model._energy(z, solid, gradient=True)
        step = 1e-7 * model.spacing
        for k in (0, 1, 5, 15):
            zp, zm = z.copy(), z.copy()
            zp[k] += step
            zm[k] -= step
            fd = (model._energy(zp, solid).sum() - model._energy(zm, solid).sum()) / (2 * step)
            assert fd == pytest.approx(grad[k], rel=1e-5, abs=1e-6 * np.abs(grad).max())


def test_unrelaxed_free_face_is_the_scenes_sigma():
    """The lattice slab's free face before relaxation against the half-space sums behind sigma
    (meniscus.surface_units: cohesion's and the bulk term's), an independent route to the same sum."""
    from meniscus.young_dupre import LAYERS

    for surface in ({"sigma": 4.27}, {"sigma": 1.0}):
        model = interfaces(**surface)
        z = (np.arange(LAYERS) + 0.5) * model.spacing
        free = 0.5 * model._excess(model._energy(z, None))
        from meniscus.scene import Scene

        sigma = Scene.from_dict({"surface_tension": surface, "fluid": [{"shape": "sphere", "radius": 0.01}]}).sigma
        assert free == pytest.approx(sigma, rel=2e-3)
        assert model.gamma_lv() < free  # relaxing lowers it


def test_young_angle_falls_with_adhesion_and_inverts():
    model = interfaces()
    k = model.cohesion
    angles = [model.angle(r * k) for r in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert angles[0] == pytest.approx(180.0, abs=0.05)  # a solid without adhesion is nearly a second free face
    assert np.all(np.diff(angles) < 0)
    for request in (30.0, 60.0, 90.0, 120.0, 150.0):
        assert model.angle(model.adhesion_for(request)) == pytest.approx(request, abs=1e-4)


def test_a_scenes_contact_angle_becomes_the_young_adhesion():
    from meniscus.scene import Scene

    scene = Scene.from_dict({"surface_tension": {"sigma": 0.072}, "simulation": {"particle_spacing": 0.0025},
                             "fluid": [{"shape": "sphere", "radius": 0.01}],
                             "solid": [{"shape": "plane", "size": [0.1, 0.1], "contact_angle": 70.0}]})
    kappa_s = scene.solid_adhesion(0)
    assert scene.interfaces.angle(kappa_s * scene.surface_unit) == pytest.approx(70.0, abs=1e-4)


@pytest.mark.parametrize("theta", [60.0, 120.0, 170.0])
def test_young_laplace_drop_without_gravity_is_the_spherical_cap(theta):
    """The gravity correction's sessile drop: with no gravity its shape is the cap of the same
    volume and angle; gravity flattens it and widens its base."""
    from meniscus.analysis.sessile import SessileDrop

    volume = 2196 * 0.005**3
    r, height, phi = SessileDrop(volume, 4.268, 1000.0, 1e-9, 0.005, 0.018).shape(theta)
    t = math.radians(theta)
    radius = (3 * volume / (math.pi * (2 - 3 * math.cos(t) + math.cos(t) ** 3))) ** (1 / 3)
    assert height.max() == pytest.approx(radius * (1 - math.cos(t)), rel=2e-3)
    assert r[-1] == pytest.approx(radius * math.sin(t), rel=2e-3)
    assert math.degrees(phi[-1]) == pytest.approx(theta, abs=1e-6)
    sagging = SessileDrop(volume, 4.268, 1000.0, 0.3, 0.005, 0.018).shape(theta)
    assert sagging[1].max() < 0.995 * height.max() and sagging[0][-1] > r[-1]


def test_gravity_correction_inverts_the_reading_and_vanishes_without_gravity():
    from meniscus.analysis.sessile import SessileDrop

    drop = SessileDrop(2196 * 0.005**3, 4.268, 1000.0, 0.3, 0.005, 0.018)
    assert drop.reading(180.0) < 146.0  # a drop that does not wet reads far less at this gravity
    for true in (60.0, 110.0, 150.0):
        assert drop.true_angle(drop.reading(true)) == pytest.approx(true, abs=0.1)
    assert drop.true_angle(150.0) == 180.0  # beyond what any drop reads
    assert SessileDrop(2196 * 0.005**3, 4.268, 1000.0, 0.0, 0.005, 0.018).true_angle(123.0) == 123.0


def test_contact_angle_command_prints_the_cap_fit_and_writes_the_gravity_correction(tmp_path):
    """`meniscus contact-angle DIR` on a run folder of a lattice cap of 120 degrees under gravity 0.3:
    the first line is the cap fit, contact_angle.json holds both estimates and the true angle, which a
    sagging drop's reading puts above the cap fit."""
    import json

    from meniscus.io.ply import write_mesh, write_particles
    from tests.helpers import meniscus

    folder = tmp_path / "run"
    (folder / "particles").mkdir(parents=True)
    (folder / "solids").mkdir()
    (folder / "scene.toml").write_text('[simulation]\nparticle_spacing = 0.005\ngravity = [0.0, 0.0, -0.3]\n'
                                       '[surface_tension]\ncohesion = 0.07102\n[[fluid]]\nshape = "sphere"\nradius = 0.04\n')
    x = lattice_cap(120.0)
    for frame in range(3):
        write_particles(folder / "particles" / f"{frame:05d}.ply", x, np.zeros_like(x), np.full(len(x), 1000.0))
    write_mesh(folder / "solids" / "floor.ply", np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0.0]]),
               np.array([[0, 1, 2], [0, 2, 3]]))
    res = meniscus("contact-angle", str(folder))
    assert res.returncode == 0, res.stderr
    result = json.loads((folder / "contact_angle.json").read_text())
    assert float(res.stdout.splitlines()[0]) == pytest.approx(result["spherical_cap"]["mean"], abs=0.05)
    assert result["spherical_cap"]["mean"] == pytest.approx(120.0, abs=6.0)
    assert result["gravity_corrected"] > result["spherical_cap"]["mean"] + 3.0
    assert "corrected for gravity" in res.stderr
    res = meniscus("contact-angle", str(folder), "--from", "2")
    assert res.returncode == 0 and " over 1 frame;" in res.stderr, res.stderr  # not "1 frames"


def test_a_larger_drop_is_corrected_down_to_flatter_angles():
    """A drop stands higher at the same angle the larger it is, so more of its cap clears the band
    left out of the fit: 6000 particles are read and corrected at 28 degrees, 2196 are not."""
    from meniscus.analysis.sessile import SessileDrop

    small = SessileDrop(2196 * 0.005**3, 4.268, 1000.0, 0.3, 0.005, 0.018)
    large = SessileDrop(6000 * 0.005**3, 4.268, 1000.0, 0.3, 0.005, 0.018)
    assert small.flattest_readable() > 28.0 > large.flattest_readable()
    assert small.reading(28.0) is None
    assert large.true_angle(large.reading(28.0)) == pytest.approx(28.0, abs=0.1)
