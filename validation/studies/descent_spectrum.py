"""Why a step of the descent takes as many iterations as it does: the spectrum of the preconditioned
Hessian of the step's objective.

The descent (meniscus.minimize) is L-BFGS started from the diagonal preconditioner D, so on the
nearly quadratic objective of one step its iteration count follows the condition number of
D^-1/2 H D^-1/2, like that of conjugate gradients (about sqrt(kappa) iterations per factor e of the
residual). This study runs a scene for STEPS steps and at the end of the last one measures:
- the 3x3 diagonal blocks of H (central differences of the objective's gradient, on a set of
  particles far enough apart not to feel one another) against D, which is their trace-like bound;
- the extreme eigenvalues of D^-1/2 H D^-1/2 (Lanczos, scipy's eigsh, on Hessian-vector products
  from central differences of the gradient), and kappa = largest / smallest positive;
- how compressive the lowest modes are: |J v| / |J u|, J the Jacobian of the densities (the fluid's
  pairs within h and the solid's -rho0 N), v the mode and u a random field of the same norm (small:
  the mode moves the particles without changing their densities, so only the inertia term resists
  it);
- with --woodbury, the same spectrum preconditioned instead by the inverse of the bulk term's
  Gauss-Newton Hessian M + J^T K J (M = m/dt^2, K = V0 f''), written by Woodbury's identity as
  M^-1 - M^-1 A^T S^-1 A M^-1 with A = K^1/2 J and the pressure-like S = I + A M^-1 A^T (n x n):
  with S^-1 exact (sparse LU), and with S replaced by its absolute row sums, the cheapest choice
  that keeps the preconditioner positive definite (a diagonal above S in the Loewner order has an
  inverse below S^-1). It says what a pressure-type preconditioner could gain.

Run: python -m validation.studies.descent_spectrum [--woodbury] [SCENE [STEPS [KEY=VALUE ...]]]
(a built-in scene or a scene file, default droplet; 100 steps; --set style overrides).
With PYTHONPATH set to another checkout it measures that tree's model (the API used here is the
Simulation's, its solver's objective and minimiser). Prints one JSON document: a minute or two for
the droplet, four with --woodbury, on a 2-core machine.
"""

from __future__ import annotations

import json
import sys

import numpy as np

FD_STEP = 1e-3  # the finite-difference step, in units of d0 per particle (RMS)


def density_jacobian(x: np.ndarray, h: float, mass: float, rho0: float, normal_integral: np.ndarray):
    """J = d rho_i / d x_k (n x 3n, scipy sparse): the fluid's pairs within h and the solid's share,
    whose gradient is -rho0 N_i (meniscus.boundary)."""
    import scipy.sparse as sp
    from scipy.spatial import cKDTree

    from meniscus.kernels import SIGMA, spline_dw_numpy

    n = len(x)
    pairs = cKDTree(x).query_pairs(h, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[i] - x[j]
    r = np.linalg.norm(d, axis=1)
    grad_w = (SIGMA / h**4 * spline_dw_numpy(r / h) / r)[:, None] * d  # grad_i W(x_i - x_j)
    own = np.zeros((n, 3))
    np.add.at(own, i, mass * grad_w)
    np.add.at(own, j, -mass * grad_w)
    own -= rho0 * normal_integral
    rows, cols, vals = [], [], []
    for k in range(3):
        rows += [i, j, np.arange(n)]
        cols += [3 * j + k, 3 * i + k, 3 * np.arange(n) + k]
        vals += [-mass * grad_w[:, k], mass * grad_w[:, k], own[:, k]]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, 3 * n))


def lanczos_start(size: int) -> np.ndarray:
    """ARPACK's starting vector, seeded, so that a run repeats (its own is random)."""
    return np.random.default_rng(2).normal(size=size)


def extremes(apply, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The largest and smallest real parts of the eigenvalues of the operator `apply` (ARPACK)."""
    from scipy.sparse.linalg import LinearOperator, eigs

    op = LinearOperator((size, size), matvec=apply, dtype=np.float64)
    hi = eigs(op, k=3, which="LR", tol=1e-3, maxiter=400, v0=lanczos_start(size), return_eigenvectors=False).real
    lo = eigs(op, k=4, which="SR", tol=1e-3, maxiter=800, v0=lanczos_start(size), return_eigenvectors=False).real
    return np.sort(hi), np.sort(lo)


def main(argv: list[str]) -> dict:
    from scipy.sparse.linalg import LinearOperator, eigsh, splu
    from scipy.spatial import cKDTree

    from meniscus.scene import Scene, find_scene
    from meniscus.simulation import Simulation

    woodbury = "--woodbury" in argv
    argv = [a for a in argv if a != "--woodbury"]
    scene_name = argv[0] if argv else "droplet"
    steps = int(argv[1]) if len(argv) > 1 else 100
    scene = Scene.load(find_scene(scene_name), ["simulation.graph=off", "simulation.threads=1", *argv[2:]])
    sim = Simulation(scene)
    for _ in range(steps):
        sim.step()
    n, d0 = sim.count, scene.spacing
    objective, minimizer, x_arr = sim.solver.objective, sim.solver.minimizer, sim.run_state.x
    params = objective.params
    x0 = x_arr.numpy()[:n].astype(np.float64).copy()
    tail = x_arr.numpy()[n:].copy()

    def gradient(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x_arr.assign(np.concatenate([x.astype(np.float32), tail]))
        minimizer.energy.zero_()
        minimizer.done.zero_()
        minimizer.sums.zero_()
        objective.start(x_arr, minimizer.energy, minimizer.done)
        objective.gradient(x_arr, minimizer.grad, minimizer.diag, minimizer.sums)
        return minimizer.grad.numpy()[:n].astype(np.float64), minimizer.diag.numpy()[:n].astype(np.float64)

    def densities_at(x: np.ndarray) -> np.ndarray:
        gradient(x)
        return objective.fields.rho.numpy()[:n].astype(np.float64)

    def fd_step(v: np.ndarray) -> float:
        """The finite-difference step along the field v: FD_STEP d0 per particle, RMS."""
        return FD_STEP * d0 / max(np.sqrt((v**2).sum(1).mean()), 1e-30)

    def hessian_times(v: np.ndarray) -> np.ndarray:
        e = fd_step(v)
        return (gradient(x0 + e * v)[0] - gradient(x0 - e * v)[0]) / (2 * e)

    _, diag = gradient(x0)
    rho = objective.fields.rho.numpy()[:n].astype(np.float64)

    # diagonal blocks on particles apart by more than twice the longest reach
    reach = 2.2 * max(params.h, params.psi.support)
    tree, taken, probed = cKDTree(x0), np.zeros(n, bool), []
    for i in np.random.default_rng(0).permutation(n):
        if not taken[i]:
            probed.append(int(i))
            taken[tree.query_ball_point(x0[i], reach)] = True
    blocks = np.zeros((len(probed), 3, 3))
    for k in range(3):
        v = np.zeros((n, 3))
        v[probed, k] = 1.0
        blocks[:, :, k] = hessian_times(v)[probed]
    blocks = 0.5 * (blocks + blocks.transpose(0, 2, 1))
    block_eig = np.linalg.eigvalsh(blocks) / diag[probed, None]

    scale = 1.0 / np.sqrt(diag)
    op = LinearOperator((3 * n, 3 * n), dtype=np.float64,
                        matvec=lambda v: (hessian_times(v.reshape(n, 3) * scale[:, None]) * scale[:, None]).ravel())
    largest = np.sort(eigsh(op, k=4, which="LA", tol=1e-3, maxiter=400, v0=lanczos_start(3 * n),
                            return_eigenvectors=False))
    smallest, modes = eigsh(op, k=6, which="SA", tol=1e-3, maxiter=800, v0=lanczos_start(3 * n))
    order = np.argsort(smallest)
    smallest, modes = smallest[order], modes[:, order]
    positive = smallest[smallest > 0]

    def density_change(v: np.ndarray) -> float:
        """|J v|: the fluid density sums' change per unit of the displacement field v (one-sided
        differences are enough for a ratio)."""
        e = fd_step(v)
        moved = densities_at(x0 + e * v)
        gradient(x0)
        return float(np.linalg.norm(moved - rho) / e)

    random_field = np.random.default_rng(1).normal(size=(n, 3))
    compressive = []
    for m in modes.T:
        v = m.reshape(n, 3) * scale[:, None]
        u = random_field * np.linalg.norm(v) / np.linalg.norm(random_field)
        compressive.append(density_change(v) / density_change(u))
    iterations = sim.descent_report()
    out = {
        "scene": scene_name, "steps": steps, "particles": n,
        "descent iterations per step (mean over the run)": round(iterations["mean_iterations"], 2),
        "inertia m/dt^2": params.inertia_weight,
        "D / inertia (min, median, max)": [float(np.min(diag) / params.inertia_weight),
                                           float(np.median(diag) / params.inertia_weight),
                                           float(np.max(diag) / params.inertia_weight)],
        "diagonal blocks probed": len(probed),
        "block eigenvalues / D (min, median, max)": [float(block_eig.min()), float(np.median(block_eig)),
                                                     float(block_eig.max())],
        "largest eigenvalues of D^-1/2 H D^-1/2": [float(v) for v in largest],
        "smallest eigenvalues": [float(v) for v in smallest],
        "kappa (largest / smallest positive)": float(largest[-1] / positive[0]) if len(positive) else None,
        "lowest modes' |J v| / |J u| (u random)": [round(c, 4) for c in compressive],
    }
    if woodbury:
        import scipy.sparse as sp

        jac = density_jacobian(x0, params.h, params.mass, params.rho0,
                               objective.fields.normal_integral.numpy()[:n].astype(np.float64))
        probe = 1e-4 * d0 * random_field  # J against the solver's own density change
        change = 0.5 * (densities_at(x0 + probe) - densities_at(x0 - probe))
        gradient(x0)
        out["J against the solver's densities (relative error)"] = float(
            np.linalg.norm(change - jac @ probe.ravel()) / np.linalg.norm(change))
        inertia = params.inertia_weight
        a = sp.diags(np.sqrt(np.maximum(params.volume * objective.fields.fpp.numpy()[:n].astype(np.float64), 0.0))) @ jac
        s_matrix = (sp.identity(n) + (a @ a.T) / inertia).tocsc()
        inner = {"S exact": splu(s_matrix).solve,
                 "S by its absolute row sums": lambda y, rows=np.asarray(abs(s_matrix).sum(axis=1)).ravel(): y / rows}
        for name, solve in inner.items():
            def apply(v, solve=solve):
                g = hessian_times(v.reshape(n, 3)).ravel() / inertia
                return g - a.T @ solve(a @ g) / inertia
            hi, lo = extremes(apply, 3 * n)
            out[f"Woodbury, {name}: largest, smallest"] = [[float(v) for v in hi], [float(v) for v in lo]]
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=1))
