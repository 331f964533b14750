"""The Eq. 8 descent: exact gradient of the total energy, and an objective that never increases."""

import warnings

import numpy as np
import warp as wp
import pytest

from meniscus.kernels import lattice_correction
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from tests.helpers import spline_w

BLOCK = {"shape": "box", "center": [0.0, 0.0, 0.01], "size": [0.02, 0.02, 0.02]}
TANK = {"shape": "box", "size": [0.05, 0.05, 0.2], "translation": [0.0, 0.0, 0.1], "container": True}


def make_sim(solids=(TANK,), cohesion: float = 0.0, colour_support: float = 0.5, **solver) -> Simulation:
    return Simulation(Scene.from_dict({"fluid": [BLOCK], "solid": list(solids), "solver": solver,
                                       "surface_tension": {"cohesion": cohesion, "colour_support": colour_support}}))


def energy_at(sim: Simulation, x: np.ndarray) -> float:
    sim.x.assign(x.astype(np.float32))
    return sim.objective()


def gradient_at(sim: Simulation, x: np.ndarray) -> np.ndarray:
    """The objective's gradient at x (after `energy_at`, which leaves the fields there)."""
    energy_at(sim, x)
    m = sim.solver.minimizer
    sim.solver.objective.gradient(sim.x, m.grad, m.diag, m.sums)
    return m.grad.numpy().astype(np.float64)


def perturbed(sim: Simulation, seed: int = 0, stretch: float = 0.85, noise: float = 0.0012) -> tuple[np.ndarray, np.ndarray]:
    """Disordered positions near the floor (compressed in z by `stretch` < 1, jittered by `noise` m),
    and a target x* off them."""
    rng = np.random.default_rng(seed)
    x = sim.positions() * np.array([1.0, 1.0, stretch]) + rng.normal(0, noise * min(stretch, 1.0), (sim.count, 3))
    x[:, 2] = np.abs(x[:, 2]) + 1e-4
    sim.solver.objective.x_pred.assign((x + rng.normal(0, 0.0004, x.shape)).astype(np.float32))
    return x, sim.solver.objective.x_pred.numpy()


FLOOR = {"shape": "plane", "size": [0.1, 0.1], "adhesion": 0.08}
# an open shell just above the block: adhesion acts on its underside too (two-sided)
CEILING = {"shape": "plane", "size": [0.1, 0.1], "translation": [0.0, 0.0, 0.028], "adhesion": 0.05}


@pytest.mark.parametrize("case", ["bulk in a tank", "bulk resisting expansion in a tank", "cohesion and adhesion on a floor", "adhesion under a shell",
                                  "cohesion and adhesion on a floor, colour support 0.625 h",
                                  "adhesion under a shell, colour support 0.625 h"])
def test_gradient_matches_finite_differences_of_total_energy(case):
    if case == "bulk in a tank":
        sim = make_sim()
        x, _ = perturbed(sim)
    elif case == "bulk resisting expansion in a tank":  # unstretched: particles in every part of f
        sim = make_sim(cohesion=0.05)  # cohesion calls for the expansion side
        x, _ = perturbed(sim, stretch=1.0, noise=0.0003)
        energy_at(sim, x)
        deficit = 1.0 - sim.densities() / 1000.0
        held = sim.params.expansion_held
        assert np.histogram(deficit, [-1.0, 0.0, held, 2.0 * held, 1.0])[0].min() >= 1
    else:  # stretched so that the bulk term is nearly off and the surface terms dominate the gradient
        wide = 0.625 if "colour support" in case else 0.5  # Psi (pairs and the solid's) out to 1.25 h; W still h
        sim = make_sim(solids=(FLOOR,) if "floor" in case else (CEILING,), cohesion=0.05, colour_support=wide)
        assert sim.params.psi.support == pytest.approx(2 * wide * 0.012) == sim.model.solid_params.psi.support
        x, _ = perturbed(sim, stretch=1.25)
        sim.solver.objective.x_pred.assign(x.astype(np.float32))
        assert sim.params.surface == 1
    g = gradient_at(sim, x)
    order = np.argsort(x[:, 2])
    picks = np.concatenate([order[:4], order[len(order) // 2 : len(order) // 2 + 3], order[-3:]])  # bottom, middle, top
    eps = 2e-5
    for i in picks:
        for k in range(3):
            a, b = x.copy(), x.copy()
            a[i, k] += eps
            b[i, k] -= eps
            fd = (energy_at(sim, a) - energy_at(sim, b)) / (2 * eps)
            assert g[i, k] == pytest.approx(fd, rel=2e-2, abs=2e-3 * np.abs(g).max())


def expansion_by_quadrature(deficit: np.ndarray, mu: float, held: float) -> np.ndarray:
    """The expansion energy as the integral of its force: mu d up to held, faded smoothly to 0 at 2
    held, and the binding's 24 sigma_c / d0 = 2 mu held per unit deficit past 0.3 (meniscus.objective.bulk)."""
    t = np.linspace(0.0, 1.0, 200001)
    force = np.where(t <= held, mu * t, mu * held * (1 - 3 * ((t - held) / held) ** 2 + 2 * ((t - held) / held) ** 3))
    force[t >= 2.0 * held] = 0.0
    force += 2.0 * mu * held * np.maximum(t - 0.3, 0.0)
    energy = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(t))])
    return np.interp(deficit, t, energy)


@pytest.mark.parametrize("stretch", [0.85, 1.0])
def test_energy_matches_independent_evaluation_without_solids(stretch):
    """Inertia, bulk (compression, and the expansion side that cohesion calls for) and cohesion, each
    summed here from its formula (the expansion energy as the integral of its force, the uniform
    liquid's deficit from pair sums of the first moment)."""
    from meniscus.objective.uniform_deficit import deficit_numpy, deficit_table
    from meniscus.surface_units import psi_numpy

    sim = make_sim(solids=(), cohesion=0.05)
    x, xp = perturbed(sim, seed=1, stretch=stretch)
    e = energy_at(sim, x)
    assert sim.params.expansion > 0.0
    d0, h = 0.005, 0.012
    m = 1000.0 * d0**3
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    rho = m * lattice_correction(d0, h) * spline_w(r, h).sum(axis=1)
    s = np.maximum(rho / 1000.0, 1.0)
    # the expansion side reads the deficit beyond a uniform liquid's at each particle's depth
    moment = d0**3 * lattice_correction(d0, h) * (spline_w(r, h)[:, :, None] * (x[None, :, :] - x[:, None, :])).sum(axis=1)
    uniform = deficit_numpy(np.linalg.norm(moment, axis=1) / h, *deficit_table(h, d0))[0]
    assert uniform.max() > 0.1  # the block's surface
    bulk = d0**3 * (0.25 * sim.params.stiffness * (s**2 - 1) ** 2 + expansion_by_quadrature(
        np.maximum(1.0 - rho / 1000.0 - uniform, 0.0), sim.params.expansion, sim.params.expansion_held))
    inertia = 0.5 * sim.params.inertia_weight * ((x - xp.astype(np.float64)) ** 2).sum(axis=1)
    h_psi = sim.params.psi.support
    psi = psi_numpy(r / h_psi) / h_psi**5
    np.fill_diagonal(psi, 0.0)  # no self term: a constant
    cohesion = sim.params.cohesion_weight * psi.sum(axis=1)
    assert e == pytest.approx((bulk + inertia + cohesion).sum(), rel=1e-4)


def test_each_descent_lowers_the_objective_as_an_independent_evaluation_finds_it():
    """A step's descent ends below where it started, both ends evaluated independently of it: at
    the descent's start and at its end the objective is evaluated afresh (lists built at the
    positions, every solid term integrated, summed outside the descent). The descent's own final
    energy is that value, and the compressed first step removes most of its start's energy."""
    sim = make_sim(max_iterations=40, tolerance=1e-5, boundary_update="every_iteration")  # the exact objective
    x, _ = perturbed(sim, seed=2)
    sim.x.assign(x.astype(np.float32))
    sim.v.assign(np.random.default_rng(5).normal(0, 0.3, (sim.count, 3)).astype(np.float32))
    solver, state = sim.solver, sim.run_state
    for step in range(3):
        solver.predict(state)
        e_start = sim.objective()  # independent: it rebuilds the lists at x
        solver.neighbors.invalidate()
        solver.pair_lists(state)
        solver.descend(state)
        descent_start, descent_end = solver.minimizer.energies()
        solver.update(state)
        e_end = sim.objective()
        assert descent_start == pytest.approx(e_start, rel=1e-5, abs=1e-12)
        assert descent_end == pytest.approx(e_end, rel=1e-5, abs=1e-12)
        assert e_end < e_start
        if step == 0:  # the compressed start
            assert e_end < 0.5 * e_start
    rep = sim.descent_report()
    assert rep["steps"] == 3
    assert rep["stopped_converged"] + rep["stopped_stalled"] + rep["stopped_at_cap"] == 3


def test_stopping_rule_is_reported():
    sim = make_sim(max_iterations=2, tolerance=1e-9)
    sim.advance(1)
    rep = sim.descent_report()
    assert rep["steps"] == sim.steps_per_frame
    assert rep["max_iterations_used"] <= 2
    assert rep["stopped_at_cap"] + rep["stopped_stalled"] + rep["stopped_converged"] == rep["steps"]
    assert rep["stopped_at_cap"] >= 1  # the first steps cannot reach 1e-9 d0 in two iterations


def test_a_drop_in_zero_gravity_keeps_its_momentum():
    """Inside the fluid E is translation invariant: the descent's unbalanced residual must not push the drop.

    Without the residual correction this drop gained 0.5 mm/s in 700 steps (600 particles)."""
    scene = Scene.from_dict({
        "simulation": {"device": "cpu", "gravity": [0.0, 0.0, 0.0]},
        "surface_tension": {"cohesion": 0.05},
        "solver": {"max_iterations": 3},  # steps that stop short of convergence leave a residual
        "fluid": [{"shape": "sphere", "particles": 150, "center": [0.0, 0.0, 0.0]}],
    })
    sim = Simulation(scene)
    for _ in range(120):
        sim.step()
    assert np.linalg.norm(sim.velocities().mean(axis=0)) < 2.0e-6  # m/s; float rounding is ~1e-7
    assert sim.descent_report()["stopped_converged"] < 120  # some steps stopped short of convergence


def drop_on_ball(update: str, speed: float = 0.0) -> Simulation:
    """A drop touching a 1280-triangle ball with adhesion (a curved mesh: no two triangles coplanar),
    moving onto it at `speed` (m/s), with a descent run far past its usual cap so that the step's
    minimiser is what is compared."""
    return Simulation(Scene.from_dict({
        "simulation": {"particle_spacing": 0.002},
        "surface_tension": {"cohesion": 0.05},
        "solver": {"boundary_update": update, "max_iterations": 400, "tolerance": 1e-6},
        "fluid": [{"shape": "sphere", "particles": 300, "center": [0.0, 0.0, 0.0285], "velocity": [0.0, 0.0, -speed]}],
        "solid": [{"shape": "sphere", "radius": 0.02, "segments": 1, "adhesion": 0.08}],
    }), threads=1)


def test_the_per_step_boundary_model_follows_the_exact_integrals():
    """solver.boundary_update = "every_step" integrates the triangles once a step and descends on a
    first-order model of Phi and the adhesion energy within the trust region: one step from the same
    state lands within a small fraction of d0 of the exact step, and the energy never climbs."""
    exact, model = drop_on_ball("every_iteration", 0.2), drop_on_ball("every_step", 0.2)
    exact.step()
    model.step()
    d0 = 0.002
    gap = np.linalg.norm(exact.positions() - model.positions(), axis=1) / d0
    motion = np.linalg.norm(exact.velocities(), axis=1).max() * exact.dt / d0
    assert exact.solids.device_triangles == 1280 and motion > 0.05  # the drop is moving, against the ball
    assert gap.max() < 0.01 and np.median(gap) < 0.002, (gap.max(), np.median(gap))
    start, end = model.solver.minimizer.energies()
    assert end < start



def test_boundary_models_kept_over_steps_follow_the_exact_integrals():
    """solver.boundary_update = "when_moved" keeps a particle's boundary model from an earlier step
    while the step starts within MODEL_REACH of the trust radius of where it was recorded, and
    records it afresh elsewhere. From a state whose models are up to a few steps old, a step lands
    within a small fraction of d0 of the exact step (a fresh model every step: within 0.01 d0, the
    test above), some particles keep their model and some record it anew, and the energy never climbs."""
    kept = drop_on_ball("when_moved")
    for _ in range(4):
        kept.step()
    exact = drop_on_ball("every_iteration")
    exact.restore(kept.state())
    n, before = kept.count, kept.solver.objective.model_x.numpy()[: kept.count].copy()
    exact.step()
    kept.step()
    renewed = np.any(kept.solver.objective.model_x.numpy()[:n] != before, axis=1)
    assert 0.1 * n < renewed.sum() < 0.9 * n, renewed.sum()
    d0 = 0.002
    gap = np.linalg.norm(exact.positions() - kept.positions(), axis=1) / d0
    assert gap.max() < 0.02 and np.median(gap) < 0.004, (gap.max(), np.median(gap))
    start, end = kept.solver.minimizer.energies()
    assert end < start


def test_a_run_keeping_boundary_models_continues_exactly_from_its_state():
    """The kept models are part of the state: a run continued from it repeats every bit. A state
    without them (an older checkpoint) is continued with every model recorded anew."""
    whole = drop_falling_on_ball("when_moved")
    for _ in range(10):
        whole.step()
    first = drop_falling_on_ball("when_moved")
    for _ in range(5):
        first.step()
    second = drop_falling_on_ball("when_moved")
    second.restore(first.state())
    older = drop_falling_on_ball("when_moved")
    older.restore({k: v for k, v in first.state().items() if not k.startswith("boundary_model")})
    for _ in range(5):
        second.step()
        older.step()
    assert np.array_equal(second.positions(), whole.positions())
    assert np.array_equal(second.velocities(), whole.velocities())
    assert not np.array_equal(older.positions(), whole.positions())
    assert np.abs(older.positions() - whole.positions()).max() < 0.25 * 0.002  # the trajectories part, slowly


def drop_falling_on_ball(update: str | int) -> Simulation:
    """A drop thrown at 0.3 m/s under full gravity onto a 1280-triangle ball with adhesion. With the
    colour kernel of support h/2: at the wider default the looser packing keeps this small drop
    within 0.15% of rho0 with every model, too little compression to tell them apart."""
    return Simulation(Scene.from_dict({
        "simulation": {"particle_spacing": 0.002, "gravity": [0.0, 0.0, -9.81]},
        "surface_tension": {"cohesion": 0.05, "colour_support": 0.5},
        "solver": {"boundary_update": update},
        "fluid": [{"shape": "sphere", "particles": 300, "center": [0.0, 0.0, 0.0285], "velocity": [0.0, 0.0, -0.3]}],
        "solid": [{"shape": "sphere", "radius": 0.02, "segments": 1, "adhesion": 0.08}],
    }), threads=1)


@pytest.fixture(scope="module")
def exact_drop_on_ball() -> dict:
    """drop_falling_on_ball("every_iteration") stepped with Simulation.step 35 times, as three tests
    below run it (read only): its positions, velocities and clear marks after 25 steps, the share
    of particles far from the solid at each of the first 25 steps, and the 95th percentile of the
    density's excess every 5 steps."""
    sim = drop_falling_on_ball("every_iteration")
    far, worst = [], 0.0
    for step in range(1, 36):
        sim.step()
        if step <= 25:
            far.append(sim.solver.objective.solid_far.numpy()[: sim.count].mean())
        if step == 25:
            at_25 = (sim.positions(), sim.velocities(), sim.solver.clear.numpy()[: sim.count].copy(), sim.count)
        if step % 5 == 0:
            worst = max(worst, np.percentile(sim.densities() / 1000.0 - 1.0, 95))
    return {"positions": at_25[0], "velocities": at_25[1], "clear": at_25[2], "count": at_25[3], "far": far,
            "worst_compression": worst}


def test_trials_far_from_every_solid_skip_the_collision_test_without_changing_a_bit(exact_drop_on_ball):
    """A particle whose trust region around x* holds no triangle cannot meet one in any trial, so
    its trials skip the ray and gap tests: a drop landing on a curved mesh, with particles on both
    sides of that line, takes exactly the same steps as with every trial tested."""
    skipped = exact_drop_on_ball  # Simulation.step: trials of clear particles skip the tests
    assert 0 < skipped["clear"].sum() < skipped["count"]  # some trials were tested, some skipped
    sim = drop_falling_on_ball("every_iteration")
    for _ in range(25):
        step_testing_every_trial(sim)
    assert np.array_equal(skipped["positions"], sim.positions()) and np.array_equal(skipped["velocities"], sim.velocities())


def step_testing_every_trial(sim: Simulation) -> None:
    """One step as Solver.step takes it (no emitters or moving solids here), with every trial's
    move tested for collisions: no particle marked clear."""
    s, solver = sim.run_state, sim.solver
    solver.predict(s)
    solver.clear.zero_()
    solver.pair_lists(s)
    solver.descend(s)
    solver.update(s)
    s.time += sim.dt


@pytest.mark.parametrize("update", ["every_iteration", "when_moved"])
def test_particles_far_from_every_solid_skip_the_boundary_integrals_without_changing_a_bit(update: str, request):
    """Where no triangle lies within h plus the trust radius of x* (solver.predict's solid_far),
    the boundary terms are zero for the whole step and are not integrated: a drop landing on a
    curved mesh takes exactly the steps it takes with every particle's terms integrated, with the
    exact integrals and with boundary models kept over steps."""
    runs = []
    for solid_reach in (None, 1.0e30):
        if solid_reach is None and update == "every_iteration":  # the shared run (exact_drop_on_ball)
            shared = request.getfixturevalue("exact_drop_on_ball")
            far = shared["far"]
            runs.append((shared["positions"], shared["velocities"]))
        else:
            sim = drop_falling_on_ball(update)
            if solid_reach is not None:
                sim.model.solid_reach = solid_reach
            far = []
            for _ in range(25):
                sim.step()
                far.append(sim.solver.objective.solid_far.numpy()[: sim.count].mean())
            runs.append((sim.positions(), sim.velocities()))
        if solid_reach is None:
            assert max(far) < 0.9 and min(far) < 0.5 < max(far)  # some skipped, some integrated; more once it lands
        else:
            assert max(far) == 0.0
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


def test_a_trial_held_by_a_particles_own_trust_radius_is_made_again_with_the_whole_region():
    """Each particle's trust radius is 4 |c| of its last correction (solver.predict), so the step's
    lists can be trimmed to it. A trial that would take a particle beyond its own radius widens
    that radius to the whole trust region and is made again (Minimizer._widen_trust): the trial
    positions and the decrease are those of one trust radius for all, to the bit, and the other
    particles keep their own. A widened particle that has drifted past the slack since the lists
    were built has them rebuilt first."""
    sim = drop_falling_on_ball("every_iteration")
    for _ in range(10):
        sim.step()
    n, trust = sim.count, sim.params.trust
    radii = sim.solver.trust_radius.numpy()[:n]
    assert np.all(radii > 0.0) and np.all(radii <= trust) and np.any(radii < trust)
    rng = np.random.default_rng(4)
    sim.solver.minimizer.h_grad.assign((rng.normal(size=(sim.capacity, 3)) * 0.02 * trust).astype(np.float32))
    sim.solver.minimizer.done.zero_()
    sim.solver.minimizer.alpha.fill_(1.0)
    results = []
    for own in (trust, trust / 16.0):
        sim.solver.trust_radius.fill_(own)
        sim.neighbors.trim(sim.solver.objective.x_pred, sim.solver.trust_radius, n)
        sim.solver.minimizer.sums.zero_()
        sim.solver.minimizer.widen.zero_()
        sim.solver.minimizer._trial_positions()
        assert sim.solver.minimizer.widen.numpy()[0] == int(own < trust)
        if own < trust:
            # the lists as if built two slacks away: within the small radii's budget, past the widened ones'
            lists = sim.neighbors
            lists.x_built.assign(sim.solver.objective.x_pred.numpy() + np.float32(2.0 * lists.slack / np.sqrt(3.0)))
            builds = lists.builds
            sim.solver.minimizer._widen_trust()
            assert lists.builds == builds + 1  # rebuilt before the trim (NeighborLists.refresh)
        results.append((sim.solver.minimizer.x_trial.numpy()[:n].copy(), sim.solver.minimizer.sums.numpy()[:, 1].sum(), sim.solver.trust_radius.numpy()[:n].copy()))
    (x_whole, decrease_whole, _), (x_own, decrease_own, widened) = results
    assert np.array_equal(x_whole, x_own) and decrease_whole == decrease_own
    held = widened == trust
    assert 0 < held.sum() < n and np.all(widened[~held] == trust / 16.0)
    assert not sim.solver.minimizer.pressed.numpy()[:n].any()


def test_a_boundary_model_anchored_every_few_iterations_keeps_the_exact_density(exact_drop_on_ball):
    """solver.boundary_update = K integrates the triangles exactly every K iterations and models
    them to first order in between. Over 35 steps of a drop hitting a curved mesh, the worst
    compression of its most compressed particles (95th percentile of the density, integrated
    exactly, every 5 steps; the maximum itself follows the trajectory's details) is what the exact
    descent gives, while one model for the whole step lets particles press into the wall (the
    teardrops scene: largest error 0.27% against 6.7%, BENCHMARKS.md). One step's reading is not
    enough: at step 20 the two were 1.06x apart, and 1.7x five steps later."""
    errors = {"every_iteration": exact_drop_on_ball["worst_compression"]}
    for update in (4, "every_step"):
        sim = drop_falling_on_ball(update)
        worst = 0.0
        for step in range(1, 36):
            sim.step()
            if step % 5 == 0:
                worst = max(worst, np.percentile(sim.densities() / 1000.0 - 1.0, 95))
        errors[update] = worst
    assert errors["every_iteration"] > 0.002  # the drop is pressed against the ball
    assert abs(errors[4] - errors["every_iteration"]) < 0.2 * errors["every_iteration"], errors
    assert errors["every_step"] > 1.3 * errors["every_iteration"], errors  # what the anchoring prevents


def test_cohesion_energy_matches_a_brute_force_pair_sum():
    """The pair passes (each pair once, both sides summed, on the CPU) against sum_i sum_j!=i Psi(r_ij)
    with Psi from its defining quadrature (tools/derive_surface_kernel.py), interpolated."""
    from tools.derive_surface_kernel import psi as psi_reference

    sim = make_sim(solids=(), cohesion=0.05, colour_support=0.625)
    assert sim.neighbors.half
    x, xp = perturbed(sim, seed=2, stretch=1.0)
    e = energy_at(sim, x)
    plain = Simulation(sim.scene)  # the same scene without its surface energy
    plain.params.surface = 0
    plain.solver.objective.x_pred.assign(xp)
    e_bulk = energy_at(plain, x)
    q = np.linspace(0.0, 1.0, 4001)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # quad's round-off notes near q = 0
        table = np.array([psi_reference(t) for t in q])
    support = sim.params.psi.support
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    psi = np.interp(r / support, q, table) / support**5
    np.fill_diagonal(psi, 0.0)
    reference = sim.params.cohesion_weight * psi.sum()
    assert abs(reference) > 0.1 * abs(e_bulk)  # the check is not lost in the bulk energy
    assert e - e_bulk == pytest.approx(reference, rel=2e-4)


@pytest.mark.parametrize("loop", ["xsph_pairs", "xsph_pairs_cpu"])
@pytest.mark.parametrize("half", [True, False])
def test_xsph_matches_a_brute_force_sum_and_conserves_momentum(half: bool, loop: str):
    """v_i + c sum_j 2m / (rho_i + rho_j) (v_j - v_i) W_ij, from the pair passes against numpy, with
    each pair once (the CPU's lists) and under both particles (CUDA's), by Warp's loop (CUDA's) and
    the CPU's vectorised one."""
    from meniscus.backend import cpu_pair_loops as pair_passes
    from meniscus import time_step as K

    sim = make_sim(solids=())
    sim.neighbors.half = half
    sim.params.half_pairs = int(half)
    x, _ = perturbed(sim, seed=3, stretch=1.0)
    energy_at(sim, x)  # lists and densities at x
    rng = np.random.default_rng(4)
    v = rng.normal(0.0, 0.1, (sim.count, 3))
    sim.v.assign(v.astype(np.float32))
    sim.launch(getattr(pair_passes, loop), sim.count, [sim.neighbors.counts, sim.neighbors.indices, sim.x, sim.v, sim.solver.objective.fields.rho,
                                         sim.params, sim.solver.objective.pair_sums])
    sim.launch(K.xsph_viscosity, sim.count, [sim.v, 0.02, sim.solver.objective.pair_sums])
    rho = sim.solver.objective.fields.rho.numpy()[: sim.count].astype(np.float64)
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    weight = 2.0 * sim.params.mass / (rho[:, None] + rho[None, :]) * spline_w(r, 0.012)
    expected = v + 0.02 * (weight[:, :, None] * (v[None, :, :] - v[:, None, :])).sum(axis=1)
    got = sim.v.numpy()[: sim.count]
    assert got == pytest.approx(expected, abs=1e-6 * np.abs(v).max())
    assert got.sum(axis=0) == pytest.approx(v.sum(axis=0), abs=1e-5)


def test_full_lists_give_the_energy_and_gradient_of_half_lists():
    """CUDA's way (every pair under both particles, each gathering its own sums) against the CPU's
    (each pair once, its mirror added to the other particle), run here on the CPU at the same positions."""
    half = make_sim(solids=(FLOOR,), cohesion=0.05, colour_support=0.625)
    full = make_sim(solids=(FLOOR,), cohesion=0.05, colour_support=0.625)
    full.neighbors.half = False  # before the first launch: the parameters are packed once
    full.params.half_pairs = 0
    x, xp = perturbed(half, stretch=1.1)
    full.solver.objective.x_pred.assign(xp)
    assert energy_at(full, x) == pytest.approx(energy_at(half, x), rel=1e-6)
    assert half.neighbors.counts.numpy()[: half.count].sum() * 2 == full.neighbors.counts.numpy()[: full.count].sum()
    g_half, g_full = gradient_at(half, x), gradient_at(full, x)
    assert np.abs(g_full - g_half).max() < 1e-5 * np.abs(g_half).max()
    assert np.abs(full.solver.minimizer.diag.numpy() - half.solver.minimizer.diag.numpy()).max() < 1e-5 * np.abs(half.solver.minimizer.diag.numpy()).max()


def disordered_block(half: bool, cohesion: float) -> Simulation:
    """A block with many pairs closer than d0 (Psi's pieces in q) out to the lists' skin, lists and
    densities at its positions, half or full lists."""
    sim = make_sim(solids=(), cohesion=cohesion, colour_support=0.625)
    sim.neighbors.half = half
    sim.params.half_pairs = int(half)
    x, _ = perturbed(sim, seed=8, stretch=0.7)
    x += np.random.default_rng(9).normal(0.0, 0.4 * sim.scene.spacing, x.shape)
    energy_at(sim, x)
    d = x[:, None, :] - x[None, :, :]
    s = (d * d).sum(axis=2) / sim.params.psi.support**2
    assert ((s > 0.0) & (s < 1.0 / 16.0)).sum() > sim.count
    return sim


def assert_columns_close(got: np.ndarray, want: np.ndarray) -> None:
    """Each column within float32 rounding of its own size."""
    for c in range(want.shape[1]):
        np.testing.assert_allclose(got[:, c], want[:, c], rtol=1e-4, atol=1e-5 * max(np.abs(want[:, c]).max(), 1e-30))


@pytest.mark.parametrize("half", [True, False])
@pytest.mark.parametrize("cohesion", [0.0, 0.07])
def test_the_cpus_vectorised_density_pass_matches_warps_loop(half: bool, cohesion: float):
    """pair_passes.density_pairs_cpu (C++ that LLVM vectorises, the CPU's pass) against
    density_pairs (Warp's loop, CUDA's): the same pair sums, first moments and cohesion energies
    within float32 rounding, with half lists (mirrors added to the rows) and full."""
    from meniscus.backend import cpu_pair_loops as pair_passes

    sim = disordered_block(half, cohesion)
    nb, n, o = sim.neighbors, sim.count, sim.solver.objective
    results = []
    for kernel in (pair_passes.density_pairs, pair_passes.density_pairs_cpu):
        o.pair_sums.zero_()
        o.moment_sums.zero_()
        sim.solver.minimizer.done.zero_()
        sim.launch(kernel, n, [nb.counts, nb.indices, sim.x, sim.params, sim.solver.minimizer.done, o.pair_sums,
                               o.moment_sums, o.pair_energy])
        results.append(np.column_stack([o.pair_sums.numpy()[:, :n].sum(axis=0), o.pair_energy.numpy()[:n],
                                        o.moment_sums.numpy()[:, :n, :3].sum(axis=0)]))
    assert np.abs(results[0][:, 5:]).max() > 0.0
    assert_columns_close(results[1].astype(np.float64), results[0].astype(np.float64))
    if cohesion == 0.0:
        assert not results[1][:, 1:5].any()  # no cohesion: only W and the moments


@pytest.mark.parametrize("half", [True, False])
def test_the_cpus_vectorised_gradient_pass_matches_warps_loop(half: bool):
    """pair_passes.gradient_pairs_cpu against gradient_pairs: the bulk's force with the moments'
    part (from random pulls, so that every pair has one), the curvature sum and sum_j gradW_ij,
    with half lists and full."""
    from meniscus.backend import cpu_pair_loops as pair_passes

    sim = disordered_block(half, 0.07)
    nb, n, f = sim.neighbors, sim.count, sim.solver.objective.fields
    pull = np.zeros((f.pull.shape[0], 3), np.float32)
    pull[:n] = np.random.default_rng(4).normal(size=(n, 3)) * np.abs(f.fp.numpy()[:n]).max()
    f.pull.assign(pull)
    results = []
    for kernel in (pair_passes.gradient_pairs, pair_passes.gradient_pairs_cpu):
        sim.solver.objective.pair_sums.zero_()
        sim.solver.objective.pair_grad_w.zero_()
        sim.launch(kernel, n, [nb.counts_inner, nb.indices, sim.x, sim.params, f.fp, f.fpp, f.pull,
                               sim.solver.objective.pair_sums, sim.solver.objective.pair_grad_w])
        results.append(np.column_stack([sim.solver.objective.pair_sums.numpy()[:, :n].sum(axis=0),
                                        sim.solver.objective.pair_grad_w.numpy()[:, :n, :3].sum(axis=0)]).astype(np.float64))
    assert np.abs(results[0][:, :3]).max() > 0.0 and np.abs(results[0][:, 3]).max() > 0.0
    assert_columns_close(results[1], results[0])


def test_the_cpus_vectorised_density_pass_matches_warps_loop_pair_by_pair():
    """Single pairs from touching to beyond Psi's support, either side of a quarter of it (where the
    pass switches from Psi's pieces in s to those in q): the CPU's loop gives Warp's terms."""
    from meniscus.backend import cpu_pair_loops as pair_passes

    sim = make_sim(solids=(), cohesion=0.07, colour_support=0.625)
    P = sim.params
    support = P.psi.support
    gaps = np.concatenate([np.linspace(0.02, 0.3, 15), [0.2499, 0.2501], np.linspace(0.3, 1.05, 8)]) * support
    m = P.max_neighbors
    for gap in gaps:
        x = wp.array(np.array([[0.0, 0.0, 0.0], [0.6, -0.3, 0.74]]) * gap / np.linalg.norm([0.6, -0.3, 0.74]),
                     dtype=wp.vec3, device="cpu")
        counts = wp.array([1, 0], dtype=wp.int32, device="cpu")
        index = wp.array(np.r_[[1], np.zeros(2 * m - 1)].astype(np.int32), dtype=wp.int32, device="cpu")
        out = []
        for kernel in (pair_passes.density_pairs, pair_passes.density_pairs_cpu):
            rows = wp.zeros((1, 2), dtype=wp.vec4, device="cpu")
            energy = wp.zeros(2, dtype=float, device="cpu")
            wp.launch(kernel, 2, [counts, index, x, P, wp.zeros(1, dtype=wp.int32, device="cpu"), rows,
                                  wp.zeros((1, 2), dtype=wp.vec4, device="cpu"), energy, 1, 0], device="cpu")
            out.append(np.concatenate([rows.numpy()[0, 0], energy.numpy()[:1]]).astype(np.float64))  # W, grad, energy
        # each term to its own scale: W, the cohesion's gradient (a vector), the energy
        for got, want in ((out[1][:1], out[0][:1]), (out[1][1:4], out[0][1:4]), (out[1][4:], out[0][4:])):
            np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6 * np.abs(want).max(),
                                       err_msg=f"pair at {gap / support:.4f} h_psi")
