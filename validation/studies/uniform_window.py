"""A candidate liquid model, before it is built into the solver: the expansion side blind to the
deficit that a uniform liquid has near its surface. Does the drop still layer, and does its
contact line still depend on how it arrived?

The expansion side of the bulk energy (meniscus.objective.bulk) holds every particle within a
deficit HELD of full density, and a particle under the free surface or on a wall reads a deficit
from its missing neighbours alone. The candidate measures the deficit beyond what a uniform liquid
has at the particle's place: the first moment of its neighbours, b_i = V0 sum_j W_ij (x_j - x_i),
(V = m / rho0) gives its depth below a flat surface, and the half-space integral of W gives a uniform liquid's
deficit D at that depth (`half_space_map`); the expansion side then acts on rho_fluid + rho0 D
instead of rho_fluid. Here D is computed once per descent, from the positions it starts at (on the
host: `install_offsets`), and held through the descent. The calibration follows the candidate (`calibrate`): on a
flat lattice surface each layer's deficit is at or below a uniform liquid's there (the outer
layer's 0.209 against 0.251), so sigma's split gives the bulk term no share (Scene._bulk_sigma),
and `contact_angle` is mapped through slabs whose expansion side reads the same offsets
(`candidate_interfaces`: each layer's D from its first moment, held through a relaxation and
updated between relaxations until the layers stop moving). With --uncalibrated the scene keeps the
shipped split and slabs (the liquid's sigma is then 0.806 of the one asked for).

The solver is changed on a copy of the package made for the run (PATCH: the density pass's energy
kernel takes the offset), so the package itself has no switch for it. Each run prints the settled
angle as validation.common.settled_angle reads it and the layering measure of
validation.studies.layering at the end; --shipped runs the same driver on the package as it is
(both with captured steps off, as the host hook needs).

Run: python -m validation.studies.uniform_window START ANGLE [--frames F] [--liquid scene|water] [--particles N] [--shipped | --uncalibrated]
(START fall, touch or pancake, the starts check's settings; --particles N: the shipped liquid at N
particles with validation.studies.drop_size's settings, its pancake eight layers thick; default 150
frames; one CPU thread, 2-4 min at 2,196 particles, about 30 at 17,000). Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
PATCH = {  # file: [(as shipped, as the candidate has it)], each found exactly once
    "meniscus/objective/total.py": [
        ("    solid_far: wp.array(dtype=wp.int32),\n    chunks: int,\n    chunk: int,\n):\n    \"\"\"Density (fluid sum",
         "    solid_far: wp.array(dtype=wp.int32),\n    offset: wp.array(dtype=float),\n    chunks: int,\n    chunk: int,\n):\n"
         "    \"\"\"Density (fluid sum"),
        ("    fp[i] = f_solid + expansion_derivative(r_fluid,", "    r_exp = r_fluid + P.rho0 * offset[i]\n"
         "    fp[i] = f_solid + expansion_derivative(r_exp,"),
        ("    fpp[i] = bulk_curvature(r, r_fluid,", "    fpp[i] = bulk_curvature(r, r_exp,"),
        ("P.volume * bulk_energy(r, r_fluid,", "P.volume * bulk_energy(r, r_exp,"),
    ],
    "meniscus/objective/evaluate.py": [
        ("        self.solid_far = wp.zeros(n, dtype=wp.int32, device=dev)",
         "        self.offset = wp.zeros(n, dtype=float, device=dev)\n"
         "        self.solid_far = wp.zeros(n, dtype=wp.int32, device=dev)"),
        ("self.models, self.solid_far],", "self.models, self.solid_far, self.offset],"),
    ],
}


EXACT_PATCH = {  # the offset in the energy, with its gradient (validation.studies.moment_kernels)
    "meniscus/objective/total.py": [
        ("from meniscus.params import FluidParams, SolidParams\n",
         "from meniscus.params import FluidParams, SolidParams\nfrom validation.studies.moment_kernels import table_offset\n"),
        ("    solid_far: wp.array(dtype=wp.int32),\n    chunks: int,\n    chunk: int,\n):\n    \"\"\"Density (fluid sum",
         "    solid_far: wp.array(dtype=wp.int32),\n    moments: wp.array2d(dtype=wp.vec4),\n    offset_table: wp.array(dtype=float),\n"
         "    offset_step: float,\n    chunks: int,\n    chunk: int,\n):\n    \"\"\"Density (fluid sum"),
        ("    fp[i] = f_solid + expansion_derivative(r_fluid,",
         "    bm = take_rows(moments, i)\n"
         "    r_exp = r_fluid + P.rho0 * table_offset(offset_table, offset_step, wp.length(wp.vec3(bm[0], bm[1], bm[2])) / P.h)[0]\n"
         "    fp[i] = f_solid + expansion_derivative(r_exp,"),
        ("    fpp[i] = bulk_curvature(r, r_fluid,", "    fpp[i] = bulk_curvature(r, r_exp,"),
        ("P.volume * bulk_energy(r, r_fluid,", "P.volume * bulk_energy(r, r_exp,"),
        ("    pair_grad_w: wp.array2d(dtype=wp.vec4),\n    grad: wp.array(dtype=wp.vec3),",
         "    pair_grad_w: wp.array2d(dtype=wp.vec4),\n    moment_grad: wp.array2d(dtype=wp.vec4),\n    grad: wp.array(dtype=wp.vec3),"),
        ("    pg = take_rows(pair_grad_w, i)\n", "    pg = take_rows(pair_grad_w, i)\n    mg = take_rows(moment_grad, i)\n"),
        ("    dii = inertia_curvature(", "    g += wp.vec3(mg[0], mg[1], mg[2])\n    dii = inertia_curvature("),
    ],
    "meniscus/objective/evaluate.py": [
        ("from meniscus.objective import total\n", "from meniscus.objective import total\nfrom validation.studies import moment_kernels\n"),
        ("        self.pair_grad_w = wp.zeros(rows, dtype=wp.vec4, device=dev)\n",
         "        self.pair_grad_w = wp.zeros(rows, dtype=wp.vec4, device=dev)\n"
         "        self.moment_rows = wp.zeros(rows, dtype=wp.vec4, device=dev)\n"
         "        self.moment_grad = wp.zeros(rows, dtype=wp.vec4, device=dev)\n"
         "        self.moment_pull = wp.zeros(n, dtype=wp.vec3, device=dev)\n"
         "        self.never_done = wp.zeros(1, dtype=wp.int32, device=dev)\n"
         "        step, table = moment_kernels.offset_table(model.params.h)\n"
         "        self.offset_step, self.offset_table = step, wp.array(table.astype(np.float32), dtype=float, device=dev)\n"),
        ("        self.launch(self.backend.density_pairs, self.count,\n",
         "        self.launch(moment_kernels.moment_pairs, self.count,\n"
         "                    [nb.step_counts, nb.step_indices, x, self.params, done, self.moment_rows])\n"
         "        self.launch(self.backend.density_pairs, self.count,\n"),
        ("self.models, self.solid_far],", "self.models, self.solid_far, self.moment_rows, self.offset_table, self.offset_step],"),
        ("        self.launch(total.energy_gradient, self.count,\n",
         "        self.launch(moment_kernels.moment_pairs, self.count,\n"
         "                    [nb.step_counts_inner, nb.step_indices, x, p, self.never_done, self.moment_rows])\n"
         "        self.launch(moment_kernels.moment_pull, self.count,\n"
         "                    [self.moment_rows, f.fp, f.fp_solid, p, self.offset_table, self.offset_step, self.moment_pull])\n"
         "        self.launch(moment_kernels.moment_gradient_pairs, self.count,\n"
         "                    [nb.step_counts_inner, nb.step_indices, x, p, self.moment_pull, self.moment_grad])\n"
         "        self.launch(total.energy_gradient, self.count,\n"),
        ("self.pair_sums, self.pair_grad_w, grad, diag, sums])", "self.pair_sums, self.pair_grad_w, self.moment_grad, grad, diag, sums])"),
    ],
}


def patched_package(dest: Path, patch: dict = PATCH) -> Path:
    """A copy of the package under `dest` with PATCH applied (the study fails loudly where the code
    it patches has changed)."""
    shutil.copytree(ROOT / "meniscus", dest / "meniscus", ignore=shutil.ignore_patterns("__pycache__"))
    for name, edits in patch.items():
        path = dest / name
        text = path.read_text()
        for old, new in edits:
            if text.count(old) != 1:
                raise SystemExit(f"uniform_window: {name} no longer has the code this study patches: {old[:60]!r}")
            text = text.replace(old, new)
        path.write_text(text)
    return dest


def half_space_map(support: float, samples: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(|b| / h, D) at depths 0-h below a flat surface over a uniform liquid, |b| increasing: b the
    first moment of W over the liquid, D the share of W's integral beyond the surface."""
    from meniscus.kernels import SIGMA, spline_w_numpy

    r = np.linspace(0.0, support, 4001)
    w = SIGMA / support**3 * spline_w_numpy(r / support)
    u = np.linspace(-support, support, 4001)
    plane = np.array([2 * np.pi * np.trapezoid(w[r >= abs(z)] * r[r >= abs(z)], r[r >= abs(z)]) for z in u])
    depths = np.linspace(0.0, support, samples)
    deficit = np.array([np.trapezoid(plane[u >= a], u[u >= a]) for a in depths])
    moment = np.array([np.trapezoid((u * plane)[u >= a], u[u >= a]) for a in depths]) / support
    order = np.argsort(moment)
    return moment[order], deficit[order]


def first_moments(x: np.ndarray, support: float, volume: float) -> np.ndarray:
    """b_i = V sum_j W_ij (x_j - x_i) over the pairs within the support (V = m / rho0)."""
    from meniscus.kernels import SIGMA
    from validation.studies.layering import kernel_pairs

    pairs, d, q_weight = kernel_pairs(x, support)
    w = volume * SIGMA / support**3 * q_weight
    share = w[:, None] * d
    b = np.zeros_like(x)
    np.add.at(b, pairs[:, 0], share)
    np.add.at(b, pairs[:, 1], -share)
    return b


class Offsets:
    """D from a first moment: the half-space map at |b| / h, or with `rounded` the exact candidate's
    table (validation.studies.moment_kernels: rounded below EPSILON, read as its kernels read it)."""

    def __init__(self, support: float, rounded: bool = False) -> None:
        self.support, self.rounded = support, rounded
        if rounded:
            from validation.studies.moment_kernels import offset_table

            self.step, self.table = offset_table(support)
        else:
            self.moment, self.deficit = half_space_map(support)

    def __call__(self, b_sq: np.ndarray) -> np.ndarray:
        s = np.sqrt(b_sq) / self.support
        if self.rounded:
            from validation.studies.moment_kernels import offset_numpy

            return offset_numpy(s, self.step, self.table)
        return np.interp(s, self.moment, self.deficit)


def install_offsets(offsets: Offsets, volume: float) -> None:
    """Every descent starts by setting each particle's offset to D at the positions it starts from."""
    from meniscus.objective.evaluate import Objective

    start = Objective.start

    def start_with_offsets(self, x, energy, done):
        n = self.count
        b = first_moments(x.numpy()[:n].astype(np.float64), offsets.support, volume)
        held = np.zeros(self.offset.shape[0], dtype=np.float32)
        held[:n] = offsets((b**2).sum(1))
        self.offset.assign(held)
        start(self, x, energy, done)

    Objective.start = start_with_offsets


RELAXATIONS = 8  # rounds of a slab's relaxation with its offsets held, each from the last round's layers


def candidate_interfaces(model, exact: bool = False):
    """The InterfaceModel `model` with the candidate's expansion side: each layer's offset
    D(|b_k| / h), b_k = V sum over the layers of (z_l - z_k) times the layer's sum of W. Held
    through each relaxation and updated between them (the first candidate), or with `exact` taken
    at every evaluation of the slab's energy, its gradient then including the offset's own, as in
    the exact candidate's descent."""
    import dataclasses

    from meniscus.young_dupre import LAYERS, InterfaceModel, bulk_numpy

    offsets = Offsets(model.support, rounded=exact)

    class CandidateInterfaces(InterfaceModel):
        def offsets(self, z: np.ndarray) -> np.ndarray:
            dz = z[None, :] - z[:, None]  # z_l - z_k
            b = (self._mass / self.rest_density) * (dz * self._at("sum_w", dz)).sum(1)
            return offsets(b**2)

        def _bulk(self, rho, rho_fluid):
            held = getattr(self, "_held_offsets", None)
            shift = held if held is not None and len(held) == len(rho_fluid) else 0.0  # a lone particle: none
            return bulk_numpy(rho, rho_fluid + self.rest_density * shift, self.rest_density, self.stiffness,
                              self.expansion, self.held)

        def _energy(self, z, solid, gradient=False):
            if not exact:
                return InterfaceModel._energy(self, z, solid, gradient)
            dz = z[None, :] - z[:, None]  # z_l - z_k
            volume = self._mass / self.rest_density
            b = volume * (dz * self._at("sum_w", dz)).sum(1)
            object.__setattr__(self, "_held_offsets", offsets(b**2))
            out = InterfaceModel._energy(self, z, solid, gradient)
            if not gradient:
                return out
            e, grad = out
            # the offset's own gradient: c_k = V0 f'_k rho0 D'(|b_k| / h) sign(b_k) / h, and
            # d b_k / d z_m = V g'(z_m - z_k) (m != k), -V sum_l g'(z_l - z_k) (m = k), g(u) = u A(u)
            rho_fluid = self._mass * self._at("sum_w", dz).sum(1)
            rho = rho_fluid + (self.rest_density * self._at("phi_w", z) if solid is not None else 0.0)
            f_fluid = self._bulk(rho, rho_fluid)[2]
            from validation.studies.moment_kernels import offset_slope_numpy

            slope = offset_slope_numpy(np.abs(b) / self.support, offsets.step, offsets.table)
            c = self.spacing**3 * f_fluid * self.rest_density * slope * np.sign(b) / self.support
            g_prime = self._at("sum_w", dz) + dz * self._at("sum_w", dz, 1)  # even in dz
            grad = grad + volume * (g_prime * (c[None, :] - c[:, None])).sum(1)  # rows m: sum_k g'(z_k - z_m)(c_k - c_m)
            return e, grad

        def _relaxed(self, solid, layers=LAYERS):
            if exact:
                return InterfaceModel._relaxed(self, solid, layers)
            z = (np.arange(layers) + 0.5) * self.spacing
            for _ in range(RELAXATIONS):
                object.__setattr__(self, "_held_offsets", self.offsets(z))
                z, e = InterfaceModel._relaxed(self, solid, layers)
            return z, e

    return CandidateInterfaces(**dataclasses.asdict(model))


def calibrate(exact: bool = False) -> None:
    """The candidate's calibration in this process: no bulk share of sigma, and contact angles
    through `candidate_interfaces`."""
    from meniscus.scene import Scene
    from meniscus.young_dupre import shared

    shipped = Scene.interfaces.fget
    Scene._bulk_sigma = lambda self, cohesive_sigma: 0.0
    Scene.interfaces = property(lambda self: shared(candidate_interfaces(shipped(self), exact)))


def model_name(args: argparse.Namespace) -> str:
    if args.shipped:
        return "shipped"
    name = "candidate, uncalibrated" if args.uncalibrated else "candidate"
    return name + ", exact" if args.exact else name


def child(args: argparse.Namespace) -> dict:
    """The run itself, in the process whose package is the patched copy (or the shipped one)."""
    import validation.checks.contact_angle_starts as starts
    from meniscus.scene import Scene
    from validation.common import settled_angle
    from validation.studies import drop_size
    from validation.studies.layering import measure

    if args.start == "ring":  # the Rayleigh check's free drop, kicked into its l = 2 mode
        from validation.checks.rayleigh import ring

        if not (args.shipped or args.exact):
            raise SystemExit("uniform_window: ring runs the shipped model or the exact candidate (--exact): the held "
                             "offsets need captured steps off, which the Rayleigh check's scene leaves on")
        if args.exact and not args.uncalibrated:
            calibrate(exact=True)
        return {"model": model_name(args), "start": "ring", **ring(args.particles or 2196)}
    if args.particles is not None:
        starts.PANCAKE_LAYERS = 8  # drop_size's pancake
        settings = ['simulation.graph="off"', *drop_size.settings(args.angle, args.start, args.particles)]
    else:
        settings = ['simulation.graph="off"', *starts.settings(args.liquid, args.start, args.angle)]
    if not args.shipped:
        from meniscus.kernels import lattice_correction

        if not args.uncalibrated:
            calibrate(args.exact)
        scene = Scene.load(str(starts.SCENE), ['simulation.device="cpu"', *settings])
        # m / rho0: the weight that makes the kernel sum of a uniform liquid's interior exactly 1
        if not args.exact:
            install_offsets(Offsets(scene.support), scene.spacing**3 * lattice_correction(scene.spacing, scene.support))
    result = settled_angle(str(starts.SCENE), settings, frames=args.frames)
    x = result.pop("positions").astype(np.float64)
    spacing = starts.LIQUIDS[args.liquid][0]
    layering = measure(x / spacing, 0.0)
    return {"model": model_name(args), "start": args.start, "asked": args.angle,
            "liquid": args.liquid, "frames": args.frames, **result, "layering": layering}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m validation.studies.uniform_window")
    parser.add_argument("start", choices=("fall", "touch", "pancake", "ring"))
    parser.add_argument("angle", type=float, nargs="?", default=90.0, help="the requested angle (not for ring)")
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--liquid", choices=("scene", "water"), default="scene")
    parser.add_argument("--particles", type=int, default=None,
                        help="the shipped liquid at this many particles, validation.studies.drop_size's settings")
    parser.add_argument("--shipped", action="store_true", help="the package as it is, for comparison")
    parser.add_argument("--uncalibrated", action="store_true", help="the candidate with the shipped calibration")
    parser.add_argument("--exact", action="store_true",
                        help="the offset in the energy with its gradient (moment_kernels), not held through a descent")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child(args)), flush=True)
        return
    with tempfile.TemporaryDirectory(prefix="meniscus-candidate-") as tmp:
        patch = EXACT_PATCH if args.exact else PATCH
        path = [str(ROOT)] if args.shipped else [str(patched_package(Path(tmp), patch)), str(ROOT)]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(path + [os.environ.get("PYTHONPATH", "")])}
        cmd = [sys.executable, "-m", "validation.studies.uniform_window", "--child", *(argv if argv is not None else sys.argv[1:])]
        sys.exit(subprocess.run(cmd, env=env, cwd=tmp).returncode)


if __name__ == "__main__":
    main()
