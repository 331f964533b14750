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


def test_points_after_a_rise_are_kept_only_below_every_earlier_point():
    """A point that rose, and one after it that is lower than the rise but not than the last falling
    point, both stay out: interpolation needs strictly falling angles."""
    from meniscus.calibration import _falling

    _, _, keep = _falling({"ratio": [0.0, 0.2, 0.4, 0.6, 0.8, 1.0], "angle_degrees": [100, 80, 60, 70, 65, 50]})
    assert keep.tolist() == [True, True, True, False, False, True]


@pytest.mark.parametrize("colour_support", [0.5, 0.625, 0.6625, 0.675, 0.6875])
def test_contact_angles_in_a_wetting_transition_are_refused(colour_support):
    """Accepted angles come from gentle stretches of the table; steep ones or jumps are refused."""
    import numpy as np

    from meniscus.calibration import (GAP_DEGREES, STEEP, STEEP_MIN_DEGREES, adhesion_for_angle, calibrated_expansion,
                                      calibration, rising_stretches, steepness)

    ratio, angle, floor = calibration(colour_support)
    assert np.all(np.diff(angle) < 0.0) and np.all(np.diff(ratio) > 0.0)
    for wanted in np.arange(float(angle.min()) + 0.5, float(angle.max()), 1.0):
        k = int(np.searchsorted(-angle, -wanted))  # angle[k - 1] >= wanted > angle[k]
        step = angle[k - 1] - angle[k]
        gentle = step <= GAP_DEGREES and (step <= STEEP_MIN_DEGREES or steepness(angle[k - 1], angle[k], ratio[k - 1], ratio[k]) <= STEEP)
        gentle &= not 2.0 * angle.min() < wanted < floor
        gentle &= not any(low < wanted < high for low, high in rising_stretches(colour_support))
        try:
            kappa = adhesion_for_angle(wanted, 0.05, colour_support, calibrated_expansion(colour_support))
        except ValueError as exc:
            near_zero = ratio[k - 1] == 0.0  # from no adhesion: not a transition, a stretch too steep to hit
            assert not gentle and ("adhesion near zero" if near_zero else "wetting transition") in str(exc)
        else:
            assert gentle and ratio[k - 1] <= kappa / 0.05 <= ratio[k]


def test_contact_angle_is_refused_for_a_colour_kernel_it_was_not_calibrated_for():
    from meniscus.scene import Scene, SceneError

    scene = {"surface_tension": {"cohesion": 0.05}, "fluid": [{"shape": "sphere", "radius": 0.01}],
             "solid": [{"shape": "plane", "size": [0.1, 0.1], "contact_angle": 120.0}]}
    at_default = Scene.from_dict(scene).solid_adhesion(0)
    scene["surface_tension"]["colour_support"] = 0.625
    assert Scene.from_dict(scene).solid_adhesion(0) == at_default  # 0.625 is the default
    scene["surface_tension"]["colour_support"] = 0.5
    assert 0.0 < Scene.from_dict(scene).solid_adhesion(0) != at_default  # its own table
    scene["surface_tension"]["colour_support"] = 0.6
    with pytest.raises(SceneError, match=r"solid\[0\].contact_angle: no contact-angle calibration for .*0.6"):
        Scene.from_dict(scene)
    scene["surface_tension"]["colour_support"] = 0.75
    with pytest.raises(SceneError, match="colour_support"):
        Scene.from_dict(scene)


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


def test_a_larger_drop_is_corrected_down_to_flatter_angles():
    """A drop stands higher at the same angle the larger it is, so more of its cap clears the band
    left out of the fit: 6000 particles are read and corrected at 28 degrees, 2196 are not."""
    from meniscus.analysis.sessile import SessileDrop

    small = SessileDrop(2196 * 0.005**3, 4.268, 1000.0, 0.3, 0.005, 0.018)
    large = SessileDrop(6000 * 0.005**3, 4.268, 1000.0, 0.3, 0.005, 0.018)
    assert small.flattest_readable() > 28.0 > large.flattest_readable()
    assert small.reading(28.0) is None
    assert large.true_angle(large.reading(28.0)) == pytest.approx(28.0, abs=0.1)


def test_a_request_calibrated_on_the_larger_drop_warns():
    """Below the angles the 2196-particle drop resolves, the table holds a 6000-particle drop's: a
    request there says so in the run's warnings; one above it does not."""
    import warnings

    from meniscus.scene import Scene
    from meniscus.simulation import Simulation

    def warnings_for(angle: float) -> list[str]:
        scene = Scene.from_dict({"simulation": {"device": "cpu", "frames": 1},
                                 "surface_tension": {"cohesion": 0.07102},
                                 "fluid": [{"shape": "box", "size": [0.02, 0.02, 0.02], "center": [0.0, 0.0, 0.02]}],
                                 "solid": [{"shape": "plane", "size": [0.1, 0.1], "contact_angle": angle}]})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return Simulation(scene).warnings

    assert any("a drop of 6000 particles" in w and "contact_angle = 35" in w for w in warnings_for(35.0))
    assert not any("contact_angle" in w for w in warnings_for(90.0))


@pytest.mark.parametrize("wetting, warned", [({"contact_angle": 90.0}, True), ({"adhesion": 0.03551}, False)])
def test_a_drop_larger_than_the_calibrated_ones_warns(wetting: dict, warned: bool):
    """A block of more particles than the calibration's drops, on a solid whose angle is requested in
    degrees, gets a warning in the run's warnings (larger drops settle at larger angles); the same
    block on a solid given its adhesion does not, nor does a block of the calibrated size."""
    import warnings

    from meniscus.scene import Scene
    from meniscus.simulation import Simulation

    def warnings_for(particles: int) -> list[str]:
        scene = Scene.from_dict({"simulation": {"device": "cpu", "frames": 1},
                                 "surface_tension": {"cohesion": 0.07102},
                                 "fluid": [{"shape": "sphere", "particles": particles, "center": [0.0, 0.0, 0.2]}],
                                 "solid": [{"shape": "plane", "size": [0.1, 0.1], **wetting}]})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return Simulation(scene).warnings

    assert any("fluid[0]: 12,000 particles" in w and "larger angles" in w for w in warnings_for(12000)) == warned
    assert not any("larger angles" in w for w in warnings_for(6000))
