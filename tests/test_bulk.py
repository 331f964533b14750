"""The two-sided bulk energy (meniscus.objective.bulk): its surface energy, its stiffness, the sigma
key that depends on it, and what it is for (a wide colour kernel's interior stays at rho0)."""

import numpy as np
import pytest

from meniscus.objective.bulk import HELD, HOLD_FACTOR
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from meniscus.surface_units import expansion_sigma

D0 = 0.005


def slab_energy(side: int, layers: int, sigma: float) -> tuple[float, int]:
    """The solver's energy of a lattice slab at rest (x = x*) of a liquid of this sigma."""
    size = [side * D0, side * D0, layers * D0]
    sim = Simulation(Scene.from_dict({"simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
                                      "surface_tension": {"sigma": sigma},
                                      "fluid": [{"shape": "box", "size": size}]}))
    sim.solver.objective.x_pred.assign(sim.x)
    return sim.objective(), sim.count


@pytest.mark.parametrize("sigma", [0.5, 4.27])
def test_sigma_is_the_surface_energy_of_lattice_slabs(sigma):
    """`sigma = ...` means sigma: the solver's whole energy of four lattice slabs (cohesion and bulk
    term), fitted as E = e N + sigma A + lambda L + c (edges and corners kept out of sigma), gives
    back the sigma asked for; the bulk term's own share is its half-space layer sum, each layer's
    deficit counted beyond a uniform liquid's."""
    rows, rhs = [], []
    for side in (10, 16):
        for layers in (5, 8):
            e, n = slab_energy(side, layers, sigma)
            a, c = side * D0, layers * D0
            rows.append([n, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])
            rhs.append(e)
    assert np.linalg.solve(np.array(rows), np.array(rhs))[1] == pytest.approx(sigma, rel=2e-3)
    s = scene(surface_tension={"sigma": sigma})
    mu = s.expansion_stiffness
    # the outermost layer misses 0.209 of its kernel sum, less than the 0.226 a uniform liquid misses
    # at its first moment, and pays nothing; the next misses 0.00217, 0.00198 beyond a uniform
    # liquid's (meniscus.objective.uniform_deficit), and keeps mu d^2 / 2
    assert expansion_sigma(D0, 2.4 * D0, mu, HELD) == pytest.approx(0.5 * mu * 0.00198**2 * D0, rel=1e-2)


def scene(**tables) -> Scene:
    data = {"fluid": [{"shape": "sphere", "radius": 0.01}],
            "solid": [{"shape": "plane", "size": [0.1, 0.1], "adhesion": 0.01}]}
    return Scene.from_dict({**data, **tables}, source="s.toml")


def test_the_expansion_side_holds_the_tension_of_the_liquids_own_surface():
    """mu = HOLD_FACTOR sigma_c / (d0 HELD), sigma_c the cohesion's share of sigma, nearly all of it
    at every spacing and sigma; none without cohesion."""
    for spacing, sigma in ((0.005, 4.27), (0.0025, 0.072), (0.001, 0.072)):
        s = scene(simulation={"particle_spacing": spacing}, surface_tension={"sigma": sigma})
        sigma_c = s.cohesion * s._sigma_per_kappa
        assert s.expansion_held == HELD
        assert s.expansion_stiffness == pytest.approx(HOLD_FACTOR * sigma_c / (spacing * HELD))
        # a flat lattice face misses no more than a uniform liquid does, so the bulk keeps almost nothing
        assert sigma_c + expansion_sigma(spacing, s.support, s.expansion_stiffness, HELD) == pytest.approx(sigma, rel=1e-6)
        assert sigma_c / sigma > 0.995
    assert scene().expansion_stiffness == 0.0


def test_sigma_key_leaves_the_bulk_terms_share_to_cohesion():
    """Given sigma, the cohesion's share and the bulk term's own (at the stiffness it sets) add up to
    it: the scene's closed form (the bulk term's energy proportional to sigma_c) is the root."""
    for sigma in (0.072, 1.0, 4.27):
        s = scene(surface_tension={"sigma": sigma})
        sigma_c = s.cohesion * s._sigma_per_kappa
        assert sigma_c + expansion_sigma(D0, 2.4 * D0, s.expansion_stiffness, HELD) == pytest.approx(sigma, rel=1e-12)


def test_an_old_expansion_stiffness_warns_and_changes_nothing():
    import warnings

    from meniscus.scene import SceneWarning

    old = scene(surface_tension={"sigma": 1.0}, solver={"expansion_stiffness": 2.0e5})
    assert old.expansion_stiffness == scene(surface_tension={"sigma": 1.0}).expansion_stiffness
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


def test_the_interior_stays_at_rest_density_and_without_the_expansion_side_swells(monkeypatch):
    """The wide colour kernel's Psi pushes the nearest neighbours apart: the expansion side holds the
    interior at rho0; without it (mu = 0, compression only) the interior swells."""
    from meniscus.objective import bulk

    assert interior_density() == pytest.approx(1.0, abs=0.005)
    monkeypatch.setattr(bulk, "HOLD_FACTOR", 0.0)
    assert interior_density() < 0.97


def brute_force_energy(scene: Scene, x: np.ndarray) -> float:
    """E at x = x* with no solid, pair by pair in float64: sum_i V0 f(rho_i, rho_i + rho0 D_i) +
    K_f V0^2 / 2 sum_{i != j} Psi(r_ij), rho_i = m sum_j W(r_ij) (i itself included), D_i the
    uniform liquid's deficit at the first moment b_i = V sum_j W(r_ij) (x_j - x_i)."""
    from meniscus.kernels import lattice_correction, spline_w_numpy
    from meniscus.objective.uniform_deficit import deficit_numpy, deficit_table
    from meniscus.surface_units import psi_numpy
    from meniscus.young_dupre import bulk_numpy

    h, h_psi, d0 = scene.support, scene.psi_support, scene.spacing
    rho0 = scene.model.simulation.rest_density
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    mass = rho0 * d0**3 * lattice_correction(d0, h)
    w = 8.0 / (np.pi * h**3) * spline_w_numpy(r / h)
    rho = mass * w.sum(1)
    moment = (mass / rho0) * (w[:, :, None] * (x[None, :, :] - x[:, None, :])).sum(1)
    uniform = deficit_numpy(np.linalg.norm(moment, axis=1) / h, *deficit_table(h, d0))[0]
    f = bulk_numpy(rho, rho + rho0 * uniform, rho0, scene.model.solver.bulk_stiffness, scene.expansion_stiffness,
                   scene.expansion_held)[0]
    psi = psi_numpy(r / h_psi) / h_psi**5
    np.fill_diagonal(psi, 0.0)
    return float(d0**3 * f.sum() + 0.5 * scene.cohesion * scene.surface_unit * d0**6 * psi.sum())


@pytest.mark.parametrize("stretch", [1.0, 1.3])
def test_the_solvers_energy_of_a_sheet_is_the_brute_force_sum_binding_included(stretch):
    """A 7 x 7 monolayer, its particles `stretch` d0 apart, so that every one is past the binding's
    BOUND (the energy of meniscus.objective.bulk in Warp against young_dupre.bulk_numpy, pair by pair)."""
    sim = Simulation(Scene.from_dict({"simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
                                      "surface_tension": {"sigma": 4.27},
                                      "fluid": [{"shape": "box", "size": [7 * D0, 7 * D0, D0]}]}))
    x = sim.positions().astype(np.float64)
    x = (x - x.mean(axis=0)) * stretch
    assert len(x) == 49
    sim.x.assign(x.astype(np.float32))
    sim.solver.objective.x_pred.assign(x.astype(np.float32))
    assert sim.objective() == pytest.approx(brute_force_energy(sim.scene, x), rel=2e-5)


def test_a_free_monolayer_rests_at_the_spacing_and_without_the_binding_spreads():
    """The binding's criterion (meniscus.objective.bulk): the least B at which a free square sheet
    never gains by spreading is the same multiple of sigma_c / d0 for three liquids and spacings,
    below BINDING_FACTOR; without the binding the sheet's energy falls as it spreads."""
    from meniscus.objective.bulk import BINDING_FACTOR

    stretches = np.linspace(1.0, 2.5, 151)
    least = []
    for spacing, sigma in ((0.005, 4.27), (0.0025, 0.072), (0.001, 0.5)):
        s = scene(simulation={"particle_spacing": spacing}, surface_tension={"sigma": sigma})
        model = s.interfaces
        sigma_c = s.cohesion * s._sigma_per_kappa
        bound = np.array([model.sheet_energy(a) for a in stretches])
        free = np.array([model.sheet_energy(a, binding_per_window=0.0) for a in stretches])
        assert bound.argmin() == 0
        assert free.min() < free[0] - 1e-3 * abs(free[0])
        # the sheet's energy is free + B g(a) with g the binding per unit B: B must outweigh every fall
        unit = np.array([model.sheet_energy(a, binding_per_window=1.0) for a in stretches]) - free
        unit /= s.expansion_stiffness * s.expansion_held
        rise = unit[1:] - unit[0]
        least.append(float(np.max(-(free[1:] - free[0]) / rise)) / (sigma_c / spacing))
    assert max(least) == pytest.approx(min(least), rel=1e-6)
    assert 20.0 < least[0] < BINDING_FACTOR
