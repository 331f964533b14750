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


@pytest.fixture
def hand_made_table(tmp_path, monkeypatch):
    """A calibration table written here, not measured, for colour support 0.61, read in place of
    the shipped ones; every cache of the tables is cleared before and after."""
    import json

    from meniscus import calibration

    def clear() -> None:
        for cached in (calibration._table, calibration.calibration, calibration.rising_stretches):
            cached.cache_clear()

    table = {"ratio": [0.0, 0.1, 0.105, 0.114, 0.42, 0.525, 0.5775, 0.63, 0.84, 0.945, 1.0, 1.05, 1.3],
             "angle_degrees": [170.0, 150.0, 140.0, 128.0, 98.0, 83.0, 68.0, 63.0, 28.0, 18.0, 23.0, 6.0, 2.0],
             "floor_degrees": 5.0}
    (tmp_path / "contact_angle_calibration_colour_0.61.json").write_text(json.dumps(table))
    monkeypatch.setattr(calibration, "DATA", tmp_path)
    clear()
    yield 0.61
    clear()


# The hand-made table, point by point (ratio kappa_s/kappa_f: angle), and what each stretch must do:
#   0: 170 -> 0.1: 150         20 degrees over 0.1 from no adhesion (200 per unit ratio, over 150): refused
#   0.1: 150 -> 0.105: 140     10 degrees (205 per unit ln kappa_s): a step of 10 or less is never refused
#   0.105: 140 -> 0.114: 128   12 over ln(0.114 / 0.105) (145, not over 150): accepted
#   0.114: 128 -> 0.42: 98     30 (23): a step of 30 is not yet a jump, accepted
#   0.42: 98 -> 0.525: 83      15 over ln 1.25 (67): accepted
#   0.525: 83 -> 0.5775: 68    15 over ln 1.1 (157, over 150): refused as steep
#   0.5775: 68 -> 0.63: 63     5: accepted
#   0.63: 63 -> 0.84: 28       a jump of 35 (122, not steep): refused as a jump
#   0.84: 28 -> 0.945: 18      10: accepted
#   1.0: 23                    rose: left out, and 18 -> 6 on either side of it, 12 apart (over 10), refused
#   1.05: 6 -> 1.3: 2          4: accepted, except between twice the lowest angle (4) and the floor (5)
#   outside 2-170: refused
ACCEPTED = [(170.0, 0.0), (150.0, 0.1), (145.0, 0.1025), (140.0, 0.105), (134.0, 0.1095), (128.0, 0.114),
            (113.0, 0.267), (98.0, 0.42), (90.0, 0.476), (83.0, 0.525), (68.0, 0.5775), (65.0, 0.609), (63.0, 0.63),
            (28.0, 0.84), (23.0, 0.8925), (18.0, 0.945), (6.0, 1.05), (5.0, 1.1125), (4.0, 1.175), (3.0, 1.2375),
            (2.0, 1.3)]
REFUSED = [(165.0, "between 150 and 170 degrees (the angle moves too fast with an adhesion near zero)"),
           (151.0, "between 150 and 170 degrees (the angle moves too fast with an adhesion near zero)"),
           (82.0, "between 68 and 83 degrees (a wetting transition)"),
           (69.0, "between 68 and 83 degrees (a wetting transition)"),
           (62.0, "between 28 and 63 degrees (a wetting transition)"),
           (29.0, "between 28 and 63 degrees (a wetting transition)"),
           (17.0, "between 6 and 18 degrees (a wetting transition)"),
           (7.0, "between 6 and 18 degrees (a wetting transition)"),
           (4.5, "between 4 and 5 degrees (a wetting transition)"),
           (171.0, "calibrated range 2 to 170 degrees"),
           (1.9, "calibrated range 2 to 170 degrees")]


def test_wetting_transitions_are_refused_on_a_hand_made_table(hand_made_table):
    """Which requested angles the rule accepts (and the adhesion it gives, interpolated in the
    table: ratio x cohesion) and which it refuses (and why), written out for a table made up for
    the purpose: every kind of refusal and every boundary between them."""
    from meniscus.calibration import adhesion_for_angle

    for angle, ratio in ACCEPTED:
        assert adhesion_for_angle(angle, 0.05, hand_made_table) == pytest.approx(0.05 * ratio, abs=1e-9), angle
    for angle, why in REFUSED:
        with pytest.raises(ValueError) as exc:
            adhesion_for_angle(angle, 0.05, hand_made_table)
        assert why in str(exc.value), (angle, str(exc.value))
    with pytest.raises(ValueError, match=r"expansion_stiffness = 0 only \(got 200000\)"):
        adhesion_for_angle(113.0, 0.05, hand_made_table, 2.0e5)  # measured without the expansion term


@pytest.mark.parametrize("colour_support, expansion, angle, outcome", [
    (0.625, 0.0, 174.0, 0.0 + 0.03 * 0.41 / 8.71),  # (ratio: true angle) 0: 174.41, 0.03: 165.70
    (0.625, 0.0, 150.0, 0.07997),  # 0.075: 151.59, 0.1: 143.60
    (0.625, 0.0, 90.0, 0.61199),  # 0.6: 91.66, 0.7: 77.84
    (0.625, 0.0, 30.0, 1.01899),  # 1.01875: 30.13, 1.025: 26.65 (1.0125 rose to 31.74: left out, 1.2 apart)
    (0.625, 0.0, 26.0, 1.04623),  # 1.025: 26.65, 1.05: 25.88
    (0.625, 0.0, 25.0, "between 8 and 26 degrees (a wetting transition)"),  # 1.1 rose to 26.98, then 8.15 at 1.25
    (0.625, 0.0, 9.0, "between 8 and 26 degrees (a wetting transition)"),
    (0.625, 0.0, 175.0, "calibrated range 8 to 174 degrees"),
    (0.625, 2.0e5, 90.0, "expansion_stiffness = 0 only (got 200000)"),
    (0.5, 0.0, 100.0, 1.54720),  # cap-fit readings: 1.5: 103.83, 1.6: 95.71
    (0.5, 0.0, 80.0, 1.85136),  # 1.75: 84.03, 2.0: 74.08; the floor is 80
    (0.5, 0.0, 79.0, "between 8 and 80 degrees (a wetting transition)"),  # below the floor, above twice 3.75
    (0.5, 0.0, 60.0, "between 8 and 80 degrees (a wetting transition)"),
    (0.5, 0.0, 5.0, 2.75770),  # a film: 2.5: 6.32, 3.0: 3.75
    (0.675, 2.0e5, 90.0, 0.59466),  # 0.5: 99.89, 0.6: 89.44
    (0.675, 0.0, 90.0, "expansion_stiffness = 200000 only (got 0)"),
])
def test_shipped_tables_accept_and_refuse_fixed_requests(colour_support, expansion, angle, outcome):
    """Requests against the shipped tables, with the answers written out: the adhesion ratio
    interpolated between the table points named beside each case, or the refusal. A new
    calibration that moves these is a change of what scenes get, and should show here."""
    import numpy as np

    from meniscus.calibration import adhesion_for_angle, calibration

    ratio, angles, _ = calibration(colour_support)
    assert np.all(np.diff(angles) < 0.0) and np.all(np.diff(ratio) > 0.0)  # what is interpolated falls strictly
    if isinstance(outcome, str):
        with pytest.raises(ValueError) as exc:
            adhesion_for_angle(angle, 0.05, colour_support, expansion)
        assert outcome in str(exc.value), str(exc.value)
    else:
        assert adhesion_for_angle(angle, 0.05, colour_support, expansion) / 0.05 == pytest.approx(outcome, abs=2e-4)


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
