"""The two-sided bulk energy (meniscus.objective.bulk): its surface energy, its window, the sigma
key that depends on it, and what it is for (a wide colour kernel's interior stays at rho0)."""

import numpy as np
import pytest

from meniscus.objective.bulk import BULK_WINDOW_WIDEST, HELD_FLOOR, HOLD_FACTOR
from meniscus.scene import Scene, SceneError
from meniscus.simulation import Simulation
from meniscus.surface_units import expansion_sigma

D0 = 0.005
MU = 4.0e5  # 2 lambda at the default bulk_stiffness


def slab_energy(side: int, layers: int) -> tuple[float, int]:
    """The solver's energy of a lattice slab at rest (x = x*), with no surface terms."""
    size = [side * D0, side * D0, layers * D0]
    sim = Simulation(Scene.from_dict({"simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
                                      "fluid": [{"shape": "box", "size": size}]}))
    sim.solver.objective.x_pred.assign(sim.x)
    return sim.objective(), sim.count


def test_surface_energy_of_the_bulk_term_is_the_slab_fit():
    """The half-space layer sum of meniscus.surface_units against the solver's own energy of four
    slabs, fitted as E = e N + sigma A + lambda L + c (edges and corners kept out of sigma)."""
    rows, rhs = [], []
    for side in (10, 16):
        for layers in (5, 8):
            e, n = slab_energy(side, layers)
            a, c = side * D0, layers * D0
            rows.append([n, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])
            rhs.append(e)
    fitted = np.linalg.solve(np.array(rows), np.array(rhs))[1]
    assert fitted == pytest.approx(expansion_sigma(D0, 2.4 * D0, MU, HELD_FLOOR), rel=1e-3)
    # the outermost layer (s = 0.79) keeps the whole plateau mu held^2; the next (deficit 0.00217) mu d^2 / 2
    assert fitted == pytest.approx((MU * HELD_FLOOR**2 + 0.5 * MU * 0.00217**2) * D0, rel=2e-3)


def scene(**tables) -> Scene:
    data = {"fluid": [{"shape": "sphere", "radius": 0.01}],
            "solid": [{"shape": "plane", "size": [0.1, 0.1], "adhesion": 0.01}]}
    return Scene.from_dict({**data, **tables}, source="s.toml")


def test_the_window_holds_the_tension_of_the_liquids_own_surface():
    """held = max(HELD_FLOOR, HOLD_FACTOR sigma_c / (mu d0)), sigma_c the cohesion's share."""
    weak = scene(simulation={"particle_spacing": 0.0025}, surface_tension={"sigma": 0.072})
    assert weak.expansion_held == HELD_FLOOR
    strong = scene(surface_tension={"sigma": 4.27})
    sigma_c = strong.cohesion * strong._sigma_per_kappa
    assert strong.expansion_held == pytest.approx(HOLD_FACTOR * sigma_c / (D0 * MU))
    assert strong.expansion_held > HELD_FLOOR
    with pytest.raises(SceneError, match=r"solver.bulk_stiffness: too soft"):
        scene(surface_tension={"sigma": 40.0})
    assert scene(surface_tension={"sigma": 40.0}, solver={"bulk_stiffness": 2.0e6}).expansion_held < BULK_WINDOW_WIDEST


def test_sigma_key_leaves_the_bulk_terms_share_to_cohesion():
    """Given sigma, the cohesion's share and the bulk term's own (at the window it sets) add up to it."""
    for sigma in (0.072, 1.0, 4.27):
        s = scene(surface_tension={"sigma": sigma})
        sigma_c = s.cohesion * s._sigma_per_kappa
        assert sigma_c + expansion_sigma(D0, 2.4 * D0, MU, s.expansion_held) == pytest.approx(sigma, rel=1e-9)
    with pytest.raises(SceneError, match=r"surface_tension.sigma: expected at least 0.05472 N/m at particle_spacing 0.005"):
        scene(surface_tension={"sigma": 0.03})


def test_an_old_expansion_stiffness_warns_and_changes_nothing():
    import warnings

    from meniscus.scene import SceneWarning

    old = scene(surface_tension={"sigma": 1.0}, solver={"expansion_stiffness": 2.0e5})
    assert old.expansion_stiffness == MU
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old.warn_about_unused_keys()
    assert any(issubclass(w.category, SceneWarning) and "expansion_stiffness" in str(w.message) for w in caught)


def interior_density() -> float:
    """A free ball at the default colour support (Psi's repulsive core past d0) after 5 frames in
    zero gravity: the median rho / rho0 of the 30% of particles nearest its centre."""
    sim = Simulation(Scene.from_dict({
        "simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu", "threads": 1},
        "surface_tension": {"sigma": 4.27}, "fluid": [{"shape": "sphere", "particles": 2196}]}))
    sim.advance(10)
    d = np.linalg.norm(sim.positions() - sim.positions().mean(axis=0), axis=1)
    return float(np.median(sim.densities()[d <= np.quantile(d, 0.3)]) / 1000.0)


def test_the_interior_stays_at_rest_density_and_a_window_at_the_floor_would_not_hold_it(monkeypatch):
    """At the scene's strong sigma (sigma_c / (mu d0) = 2e-3) the window the tension criterion sets
    holds the interior; the floor alone lets it cavitate (measured 0.82-0.95)."""
    from meniscus.objective import bulk

    assert interior_density() == pytest.approx(1.0, abs=0.005)
    monkeypatch.setattr(bulk, "HOLD_FACTOR", 0.0)
    assert interior_density() < 0.99
