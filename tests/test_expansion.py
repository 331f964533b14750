"""The bulk term's resistance to expansion (solver.expansion_stiffness): its surface energy, the
scene keys that depend on it, and what it is for (a wide colour kernel's interior stays at rho0)."""

import numpy as np
import pytest

from meniscus.scene import Scene, SceneError
from meniscus.simulation import Simulation
from meniscus.surface_units import expansion_sigma, sigma_per_kappa

D0 = 0.005
MU = 2.0e5


def slab_energy(side: int, layers: int, expansion: float) -> tuple[float, int]:
    """The solver's energy of a lattice slab at rest (x = x*), with no surface terms."""
    size = [side * D0, side * D0, layers * D0]
    sim = Simulation(Scene.from_dict({"simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu"},
                                      "solver": {"expansion_stiffness": expansion},
                                      "fluid": [{"shape": "box", "size": size}]}))
    sim.solver.objective.x_pred.assign(sim.x)
    return sim.objective(), sim.count


def test_surface_energy_of_the_expansion_term_is_the_slab_fit():
    """The half-space layer sum of meniscus.surface_units against the solver's own energy of four
    slabs, fitted as E = e N + sigma A + lambda L + c (edges and corners kept out of sigma)."""
    rows, rhs = [], []
    for side in (10, 16):
        for layers in (5, 8):
            e, n = slab_energy(side, layers, MU)
            a, c = side * D0, layers * D0
            rows.append([n, 2 * a * a + 4 * a * c, 8 * a + 4 * c, 1.0])
            rhs.append(e)
    fitted = np.linalg.solve(np.array(rows), np.array(rhs))[1]
    assert fitted == pytest.approx(expansion_sigma(D0, 2.4 * D0, MU), rel=1e-3)
    # the outermost layer (s = 0.79) keeps the whole plateau mu 0.02 0.05 / 2; the next (s = 0.998) almost nothing
    assert fitted == pytest.approx(MU * 0.02 * 0.05 / 2 * D0, rel=1e-2)
    assert slab_energy(10, 5, 0.0)[0] == pytest.approx(0.0, abs=1e-12)


def scene(**tables) -> Scene:
    data = {"fluid": [{"shape": "sphere", "radius": 0.01}],
            "solid": [{"shape": "plane", "size": [0.1, 0.1], "adhesion": 0.01}]}
    return Scene.from_dict({**data, **tables}, source="s.toml")


def test_sigma_key_leaves_the_expansion_terms_share_to_cohesion():
    per_kappa = sigma_per_kappa(D0, 2.0 * 0.6875 * 2.4, 1000.0)
    s = scene(surface_tension={"sigma": 4.27, "colour_support": 0.6875}, solver={"expansion_stiffness": MU})
    assert s.cohesion == pytest.approx((4.27 - expansion_sigma(D0, 2.4 * D0, MU)) / per_kappa)
    with pytest.raises(SceneError, match=r"s.toml: surface_tension.sigma: expected at least 0.502"):
        scene(surface_tension={"sigma": 0.3}, solver={"expansion_stiffness": MU})


def test_a_colour_kernel_wider_than_the_default_needs_the_expansion_term():
    with pytest.raises(SceneError, match=r"colour_support: above 0.625 needs solver.expansion_stiffness > 0"):
        scene(surface_tension={"cohesion": 0.08, "colour_support": 0.6875})
    assert scene(surface_tension={"cohesion": 0.08, "colour_support": 0.6875}, solver={"expansion_stiffness": MU})
    with pytest.raises(SceneError, match="less than or equal to 0.6875"):
        scene(surface_tension={"cohesion": 0.08, "colour_support": 0.75}, solver={"expansion_stiffness": MU})


def test_contact_angle_holds_only_at_the_expansion_stiffness_it_was_calibrated_with():
    """The tables at 0.6625, 0.675 and 0.6875 were measured with mu = 2e5 Pa, the one at the default without the term."""
    def adhesion(colour_support: float, expansion: float) -> float:
        return Scene.from_dict({"surface_tension": {"cohesion": 0.08541, "colour_support": colour_support},
                                "solver": {"expansion_stiffness": expansion}, "fluid": [{"shape": "sphere", "radius": 0.01}],
                                "solid": [{"shape": "plane", "size": [0.1, 0.1], "contact_angle": 90.0}]},
                               source="s.toml").solid_adhesion(0)

    assert all(0.0 < adhesion(colour_support, MU) < 0.08541 for colour_support in (0.6625, 0.675, 0.6875))
    for colour_support, expansion, calibrated in ((0.625, MU, "0"), (0.6625, 0.5 * MU, "200000"), (0.675, 0.5 * MU, "200000"),
                                                  (0.6875, 0.5 * MU, "200000")):
        with pytest.raises(SceneError, match=rf"solid\[0\].contact_angle: calibrated at colour support "
                                             rf"{colour_support:g} with solver.expansion_stiffness = {calibrated} only"):
            adhesion(colour_support, expansion)


def interior_density(expansion: float) -> float:
    """A free ball at colour support 0.6875 h (Psi's repulsive core past d0) after 5 frames in zero
    gravity: the median rho / rho0 of the 30% of particles nearest its centre."""
    sim = Simulation(Scene.from_dict({
        "simulation": {"gravity": [0.0, 0.0, 0.0], "device": "cpu", "threads": 1},
        "surface_tension": {"cohesion": 0.08541, "colour_support": 0.6875},
        "solver": {"expansion_stiffness": expansion},
        "fluid": [{"shape": "sphere", "particles": 700}]}))
    sim.advance(5)
    d = np.linalg.norm(sim.positions() - sim.positions().mean(axis=0), axis=1)
    return float(np.median(sim.densities()[d <= np.quantile(d, 0.3)]) / 1000.0)


def test_a_wide_colour_kernel_swells_the_liquid_unless_expansion_costs():
    assert interior_density(MU) == pytest.approx(1.0, abs=0.01)  # measured 0.995
    assert interior_density(1.0) < 0.95  # a stiffness of 1 Pa, as good as none: 0.857


def test_the_gravity_correction_uses_the_liquid_sigma_with_the_expansion_term():
    """sigma of a liquid-mode scene is cohesion's plus the term's own (4.268 + 0.502 N/m): the sagging
    drop that `meniscus contact-angle` reads a run through has that surface tension."""
    from meniscus.analysis.contact_angle import sessile_drop

    data = {"simulation": {"gravity": [0.0, 0.0, -0.3]}, "surface_tension": {"cohesion": 0.08541, "colour_support": 0.6875},
            "solver": {"expansion_stiffness": MU}, "fluid": [{"shape": "sphere", "radius": 0.01}]}
    liquid = Scene.from_dict(data)
    cohesive = 0.08541 * sigma_per_kappa(D0, liquid.psi_support / D0, 1000.0)
    assert liquid.sigma == pytest.approx(cohesive + expansion_sigma(D0, 2.4 * D0, MU)) == pytest.approx(4.770, abs=0.005)
    assert sessile_drop(liquid, 2196).surface_tension == liquid.sigma
    data["surface_tension"] = {"sigma": 4.77, "colour_support": 0.6875}
    assert Scene.from_dict(data).sigma == 4.77
