"""Young-Dupre with relaxed interfaces: the face energies of periodic slabs at a local energy minimum.

validation/common.py reads sigma and W_adh on lattice slabs whose particles stay where the
lattice put them. A settled drop is not a lattice (`drop_faces` below reads its first layer's
height and count), so the energies its contact angle answers to are those of relaxed faces. Here a slab periodic in x and y (L = 10 d0,
14 layers of 100 particles) is relaxed to a local minimum of the model's energy (docs/method.md,
colour support 0.625 h, no expansion term) with and without the plane under it, and each face's
excess energy per area is read from the particles' own energies:

    e_i = V0 f(rho_i) + K_f V0^2 / 2 sum_j Psi(r_ij) + V0 K_s Phi_Psi(z_i),
    rho_i = m sum_j W(r_ij) + rho0 Phi_W(z_i)

(Phi_W, Phi_Psi the kernels' integrals over the half-space z < 0, by quadrature of the radial
functions: an independent route to what meniscus.boundary integrates triangle by triangle). A
face's excess is sum over the particles on its side of the mid-plane of (e_i - e_bulk) / L^2,
e_bulk the mean over the particles within 1.5 d0 of the mid-plane. The free face gives sigma, the
face on the plane sigma_sl (the bare solid costs nothing), so Young's law reads
cos(theta) = -sigma_sl / sigma, and W_adh = sigma - sigma_sl.

Starts: the lattice (which by symmetry relaxes in z only) and random positions (an amorphous
packing, the nearest a local minimisation comes to a liquid; several seeds).
Checks first: the gradient against central differences, and the unrelaxed lattice against the
solver's own slab readings (sigma 4.268 N/m, W_adh 6.923 N/m per unit kappa_s/kappa_f).
Run: python -m validation.studies.relaxed_interfaces [--quick]   (JSON on stdout; 110 min on 2 cores, --quick
15 min: half the ratios, one seed)
"""

from __future__ import annotations

import json
import math
import sys
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from meniscus.analysis.contact_angle import drop_angle, wall_height
from meniscus.io.ply import read_positions
from meniscus.kernels import lattice_correction
from meniscus.scene import COLOUR_SUPPORT
from meniscus.scene import Scene
from meniscus.simulation import COLLISION_GAP, Simulation
from meniscus.surface_units import REFERENCE_STEP, psi_numpy, sigma_per_kappa
from validation.common import adhesion_energy, slab_scene
from validation.studies.shear_rigidity import bulk_f, dpsi_table, dw_q, w_q, STIFFNESS

ROOT = Path(__file__).resolve().parents[2]
D0 = 0.005
H = 2.4 * D0
HP = 2.0 * COLOUR_SUPPORT * H  # Psi's support
RHO0 = 1000.0
MASS = RHO0 * D0**3 * lattice_correction(D0, H)
V0 = D0**3
UNIT = RHO0 * D0**4 / REFERENCE_STEP**2  # K = kappa * UNIT
KAPPA_F = tomllib.loads((ROOT / "meniscus" / "scenes" / "droplet.toml").read_text())["surface_tension"]["cohesion"]
SIDE, LAYERS = 10, 14
RATIOS = (0.0, 0.25, 0.5, 0.75, 0.8, 0.85, 0.9, 1.0)
SEEDS = (1, 2, 3)
# settled drops of validation/studies/fig2_sweep.py thick enough for a bulk between their faces (kappa_s/kappa_f
# 0.1, 0.25, 0.5 of the 2196-particle sweep's first start; 0.5 and 0.75 of the 6000-particle drop)
SWEEP_OUT = ROOT / "validation" / "out"
DROPS = [SWEEP_OUT / "fig2_colour_0.625" / f"run_{k:03d}" for k in (3, 9, 18)] + \
    [SWEEP_OUT / "fig2_colour_0.625_large" / f"run_{k:03d}" for k in (0, 1)]


def kernel_w(r):
    return 8.0 / (math.pi * H**3) * w_q(r / H)


def kernel_dw(r):
    return 8.0 / (math.pi * H**4) * dw_q(r / H)


def kernel_psi(r):
    return psi_numpy(r / HP) / HP**5


def kernel_dpsi(r):
    return dpsi_table(r / HP) / HP**6


def half_space(f, support: float, pieces: int) -> CubicSpline:
    """Phi(z) = int over {z' < 0} of f(|x - y|) dy for x at height z >= 0:
    2 pi int_z^R f(r) r (r - z) dr, as a C2 spline (its derivative is the force's). f is a
    polynomial on each of `pieces` equal pieces of its support, so a Gauss rule per piece is exact."""
    nodes, weights = np.polynomial.legendre.leggauss(12)
    cuts = np.linspace(0.0, support, pieces + 1)

    def at(zz: float) -> float:
        edges = np.unique(np.concatenate([[zz], cuts[cuts > zz]]))
        total = 0.0
        for a, b in zip(edges[:-1], edges[1:]):
            r = 0.5 * (a + b) + 0.5 * (b - a) * nodes
            total += 0.5 * (b - a) * float((weights * f(r) * r * (r - zz)).sum())
        return 2 * math.pi * total

    z = np.linspace(0.0, support, 601)
    return CubicSpline(z, [at(zz) for zz in z], bc_type=("not-a-knot", "clamped"))


PHI_W = half_space(kernel_w, H, 2)
PHI_PSI = half_space(kernel_psi, HP, 4)


def on_support(spline: CubicSpline, support: float, z: np.ndarray, nu: int = 0) -> np.ndarray:
    return np.where(z < support, spline(np.clip(z, 0.0, support), nu), 0.0)


class PeriodicSlab:
    """Particles periodic in x and y (period L; None: not periodic), free in z; optionally a plane at
    z = 0 (solid below)."""

    def __init__(self, n: int, ratio: float | None, period: float | None = SIDE * D0):
        self.n, self.L = n, period
        self.plane = ratio is not None
        self.Kf, self.Ks = KAPPA_F * UNIT, (ratio or 0.0) * KAPPA_F * UNIT

    def pairs(self, X: np.ndarray):
        if self.L is None:
            i, j = cKDTree(X).query_pairs(HP, output_type="ndarray").T
            d = X[i] - X[j]
            return i, j, d, np.sqrt((d * d).sum(1))
        top = float(X[:, 2].max() - min(X[:, 2].min(), 0.0)) + 2 * HP
        Y = X.copy()
        Y[:, :2] %= self.L
        Y[:, 2] -= min(X[:, 2].min(), 0.0)
        i, j = cKDTree(Y, boxsize=[self.L, self.L, top]).query_pairs(HP, output_type="ndarray").T
        d = X[i] - X[j]
        d[:, :2] -= self.L * np.round(d[:, :2] / self.L)
        r = np.sqrt((d * d).sum(1))
        return i, j, d, r

    def per_particle(self, X: np.ndarray):
        """Each particle's energy, its density, and what the gradient needs."""
        i, j, d, r = self.pairs(X)
        n, z = self.n, X[:, 2]
        w = kernel_w(r)
        rho = MASS * (kernel_w(np.zeros(1))[0] + np.bincount(i, w, n) + np.bincount(j, w, n))
        if self.plane:
            rho += RHO0 * on_support(PHI_W, H, z)
        psi = kernel_psi(r)
        e = V0 * bulk_f(rho) + 0.5 * self.Kf * V0**2 * (np.bincount(i, psi, n) + np.bincount(j, psi, n))
        if self.plane:
            e += V0 * self.Ks * on_support(PHI_PSI, HP, z)
        return e, rho, (i, j, d, r)

    def energy_and_gradient(self, X: np.ndarray):
        e, rho, (i, j, d, r) = self.per_particle(X)
        s = rho / RHO0
        fp = np.where(s > 1.0, STIFFNESS * s * (s * s - 1.0) / RHO0, 0.0)
        coef = V0 * (fp[i] + fp[j]) * MASS * kernel_dw(r) + self.Kf * V0**2 * kernel_dpsi(r)
        f = d * (coef / np.maximum(r, 1e-30))[:, None]
        g = np.zeros_like(X)
        for c in range(3):
            g[:, c] = np.bincount(i, f[:, c], self.n) - np.bincount(j, f[:, c], self.n)
        if self.plane:
            z = X[:, 2]
            g[:, 2] += V0 * fp * RHO0 * on_support(PHI_W, H, z, 1) + V0 * self.Ks * on_support(PHI_PSI, HP, z, 1)
        return float(e.sum()), g

    def relax(self, X: np.ndarray) -> tuple[np.ndarray, dict]:
        def fun(v):
            e, g = self.energy_and_gradient(v.reshape(-1, 3))
            return e, g.ravel()
        bounds = [(None, None), (None, None), (COLLISION_GAP * D0 if self.plane else None, None)] * self.n
        res = minimize(fun, X.ravel(), jac=True, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": 30000, "maxfun": 40000, "gtol": 1e-13, "ftol": 1e-15, "maxcor": 30})
        _, g = fun(res.x)
        return res.x.reshape(-1, 3), {"evaluations": int(res.nfev), "largest_force_over_first": float(np.abs(g).max())}

    def faces(self, X: np.ndarray) -> dict:
        """Excess energy per area of the bottom and the top face, about the mid-plane."""
        e, rho, _ = self.per_particle(X)
        z = X[:, 2]
        mid = 0.5 * (z.min() + z.max())
        bulk = np.abs(z - mid) < 1.5 * D0
        e_bulk = float(e[bulk].mean())
        area = self.L**2
        below = z < mid
        return {"bottom": float((e[below] - e_bulk).sum() / area), "top": float((e[~below] - e_bulk).sum() / area),
                "bulk_density": float(rho[bulk].mean()), "first_layer_height_d0": float(np.sort(z)[: SIDE * SIDE // 2].mean() / D0),
                "particles_within_d0_of_bottom_per_d0sq": float((z - z.min() < D0).sum() * D0**2 / area)}


def drop_faces(run_dir: Path, frames: int = 10) -> dict:
    """A settled drop's own faces: in the column over the inner 0.4 of its base radius, the excess
    energy of the particles below half the column's height per base area (sigma_sl), and of those
    above it per area of the cap inside the column (sigma), e_bulk the mean over the particles of
    the column within 1.5 d0 of that half height; then Young's law with them."""
    scene = tomllib.loads((run_dir / "scene.toml").read_text())
    ratio = scene["solid"][0]["adhesion"] / scene["surface_tension"]["cohesion"]
    readings = []
    for path in sorted((run_dir / "particles").glob("*.ply"))[-frames:]:
        x = read_positions(path).astype(np.float64)
        x[:, 2] -= wall_height(run_dir, x, D0)
        e = PeriodicSlab(len(x), ratio, period=None).per_particle(x)[0]
        axis = np.median(x[:, :2], axis=0)
        r = np.linalg.norm(x[:, :2] - axis, axis=1)
        est = drop_angle(x, 0.0, D0, H)
        r_c = 0.4 * est.base_radius
        column = r < r_c
        mid = 0.5 * x[column, 2].max()
        e_bulk = e[column & (np.abs(x[:, 2] - mid) < 1.5 * D0)].mean()
        base = math.pi * r_c**2
        cap = 2 * math.pi * est.cap_radius**2 * (1 - math.sqrt(1 - (r_c / est.cap_radius) ** 2))
        below = column & (x[:, 2] < mid)
        above = column & (x[:, 2] >= mid)
        first = column & (x[:, 2] < D0)
        readings.append([(e[below] - e_bulk).sum() / base, (e[above] - e_bulk).sum() / cap, mid / D0,
                         x[first, 2].mean() / D0, first.sum() * D0**2 / base])
    sigma_sl, sigma, half_height, first_height, first_count = np.mean(readings, axis=0)
    angle = json.loads((run_dir / "contact_angle.json").read_text())
    return {"run": run_dir.name, "ratio": ratio, "particles": len(x), "column_half_height_d0": half_height,
            "first_layer_height_d0": first_height, "particles_below_d0_per_d0sq": first_count,
            **young({"top": sigma, "bottom": sigma_sl}),
            "measured_true_angle": angle.get("gravity_corrected"), "measured_cap_fit": angle["contact_angle"]}


def lattice_start() -> np.ndarray:
    k = np.arange(SIDE) + 0.5
    gx, gy, gz = np.meshgrid(k, k, np.arange(LAYERS) + 0.5, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1) * D0


def random_start(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = SIDE * SIDE * LAYERS
    return rng.uniform([0, 0, 0.3 * D0], [SIDE * D0, SIDE * D0, (LAYERS - 0.3) * D0], (n, 3))


def check_gradient() -> float:
    slab = PeriodicSlab(SIDE * SIDE * LAYERS, 0.9)
    rng = np.random.default_rng(7)
    X = lattice_start() + rng.normal(0, 0.08 * D0, (slab.n, 3))
    X[:, 2] = np.abs(X[:, 2])
    _, g = slab.energy_and_gradient(X)
    worst = 0.0
    for k in rng.choice(slab.n, 12, replace=False):
        for c in range(3):
            step = 1e-7 * D0
            Xp, Xm = X.copy(), X.copy()
            Xp[k, c] += step
            Xm[k, c] -= step
            fd = (slab.energy_and_gradient(Xp)[0] - slab.energy_and_gradient(Xm)[0]) / (2 * step)
            worst = max(worst, abs(fd - g[k, c]) / np.abs(g).max())
    assert worst < 1e-5, f"gradient against central differences: {worst:.2e}"
    return worst


def check_lattice() -> dict:
    """The unrelaxed lattice: its top face must give the half-space sigma and its face on the plane
    sigma - W_adh; the adhesion term alone against the solver's slab reading (surface_energy.py)."""
    X = lattice_start()
    free = PeriodicSlab(len(X), None).faces(X)
    on = PeriodicSlab(len(X), 1.0).faces(X)
    sigma_half = KAPPA_F * sigma_per_kappa(D0, HP / D0, RHO0)
    assert abs(free["top"] - sigma_half) < 1e-3 * sigma_half, (free["top"], sigma_half)
    adhesion_only = -V0 * KAPPA_F * UNIT * on_support(PHI_PSI, HP, X[:, 2]).sum() / (SIDE * D0) ** 2
    solver = adhesion_energy(KAPPA_F)
    assert abs(adhesion_only - solver) < 1e-4 * solver, (adhesion_only, solver)
    return {"W_adh_adhesion_only": float(adhesion_only), "W_adh_adhesion_only_solver": solver, "sigma_top": free["top"], "sigma_half_space": sigma_half, "sigma_bottom_free": free["bottom"],
            "W_adh_per_unit_ratio": free["top"] - on["bottom"]}


def check_solver() -> dict:
    """The numpy model against the solver on the same lattice slab on a plane of 2 triangles (24 x 24
    x LAYERS, adhesion ratio 1): the densities of the particles far enough from the slab's edges that
    they see what a periodic slab's particles see."""
    data = slab_scene(24, LAYERS, KAPPA_F, KAPPA_F)
    sim = Simulation(Scene.from_dict(data))
    x = sim.positions()
    centre = np.abs(x[:, :2]).max(axis=1) < 1.5 * D0  # the 3 x 3 central columns
    X = lattice_start()
    mine = np.abs(X[:, :2] - SIDE * D0 / 2).max(axis=1) < 1.5 * D0
    order = lambda pts: np.lexsort(pts.T)  # noqa: E731
    theirs = sim.densities()[centre][order(x[centre])]
    ours = PeriodicSlab(len(X), 1.0).per_particle(X)[1][mine][order(X[mine])]
    worst = float(np.abs(theirs - ours).max() / RHO0)
    assert worst < 1e-4, f"densities, solver against numpy: {worst:.2e}"
    return {"largest_density_difference_over_rho0": worst}


def young(faces: dict) -> dict:
    c = -faces["bottom"] / faces["top"]
    return {"sigma": faces["top"], "sigma_sl": faces["bottom"], "W_adh": faces["top"] - faces["bottom"],
            "predicted_angle": math.degrees(math.acos(max(-1.0, min(1.0, c))))}


def relaxed(job: tuple[float | None, str, int]) -> dict:
    ratio, start, seed = job
    X0 = lattice_start() if start == "lattice" else random_start(seed)
    slab = PeriodicSlab(len(X0), ratio)
    X, info = slab.relax(X0)
    return {"ratio": ratio, "start": start, "seed": seed, **slab.faces(X), **info}


def main(quick: bool = False) -> dict:
    out = {"kappa_f": KAPPA_F, "colour_support": COLOUR_SUPPORT, "side": SIDE, "layers": LAYERS,
           "gradient_check": check_gradient(), "lattice": check_lattice(), "solver": check_solver()}
    seeds = SEEDS[:1] if quick else SEEDS
    ratios = RATIOS[::2] if quick else RATIOS
    jobs = [(r, "lattice", 0) for r in ratios] + [(r, "random", s) for r in ratios for s in seeds]
    jobs += [(None, "random", s) for s in seeds]  # free slabs: both faces free (a check of the estimator)
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(relaxed, jobs))
    out["runs"] = runs
    table = []
    for ratio in ratios:
        row = {"ratio": ratio}
        for start in ("lattice", "random"):
            mine = [r for r in runs if r["ratio"] == ratio and r["start"] == start]
            faces = {k: float(np.mean([r[k] for r in mine])) for k in ("top", "bottom")}
            row[start] = {**young(faces), "spread_predicted_angle": float(np.ptp([young(r)["predicted_angle"] for r in mine]))}
        table.append(row)
    out["table"] = table
    out["drops"] = [drop_faces(run) for run in DROPS if (run / "contact_angle.json").exists()]
    return out


if __name__ == "__main__":
    print(json.dumps(main("--quick" in sys.argv[1:]), indent=1))
