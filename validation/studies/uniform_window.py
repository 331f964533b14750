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


def patched_package(dest: Path) -> Path:
    """A copy of the package under `dest` with PATCH applied (the study fails loudly where the code
    it patches has changed)."""
    shutil.copytree(ROOT / "meniscus", dest / "meniscus", ignore=shutil.ignore_patterns("__pycache__"))
    for name, edits in PATCH.items():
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


def install_offsets(support: float, volume: float) -> None:
    """Every descent starts by setting each particle's offset to D(|b| / h) at the positions it starts from."""
    from meniscus.objective.evaluate import Objective

    moment, deficit = half_space_map(support)
    start = Objective.start

    def start_with_offsets(self, x, energy, done):
        n = self.count
        b = first_moments(x.numpy()[:n].astype(np.float64), support, volume)
        offsets = np.zeros(self.offset.shape[0], dtype=np.float32)
        offsets[:n] = np.interp(np.linalg.norm(b, axis=1) / support, moment, deficit)
        self.offset.assign(offsets)
        start(self, x, energy, done)

    Objective.start = start_with_offsets


RELAXATIONS = 8  # rounds of a slab's relaxation with its offsets held, each from the last round's layers


def candidate_interfaces(model):
    """The InterfaceModel `model` with the candidate's expansion side: each layer's offset
    D(|b_k| / h), b_k = V sum over the layers of (z_l - z_k) times the layer's sum of W, held
    through each relaxation."""
    import dataclasses

    from meniscus.young_dupre import LAYERS, InterfaceModel, bulk_numpy

    moment, deficit = half_space_map(model.support)

    class CandidateInterfaces(InterfaceModel):
        def offsets(self, z: np.ndarray) -> np.ndarray:
            dz = z[None, :] - z[:, None]  # z_l - z_k
            b = (self._mass / self.rest_density) * (dz * self._at("sum_w", dz)).sum(1)
            return np.interp(np.abs(b) / self.support, moment, deficit)

        def _bulk(self, rho, rho_fluid):
            held = getattr(self, "_held_offsets", None)
            shift = held if held is not None and len(held) == len(rho_fluid) else 0.0  # a lone particle: none
            return bulk_numpy(rho, rho_fluid + self.rest_density * shift, self.rest_density, self.stiffness,
                              self.expansion, self.held)

        def _relaxed(self, solid, layers=LAYERS):
            z = (np.arange(layers) + 0.5) * self.spacing
            for _ in range(RELAXATIONS):
                object.__setattr__(self, "_held_offsets", self.offsets(z))
                z, e = InterfaceModel._relaxed(self, solid, layers)
            return z, e

    return CandidateInterfaces(**dataclasses.asdict(model))


def calibrate() -> None:
    """The candidate's calibration in this process: no bulk share of sigma, and contact angles
    through `candidate_interfaces`."""
    from meniscus.scene import Scene
    from meniscus.young_dupre import shared

    shipped = Scene.interfaces.fget
    Scene._bulk_sigma = lambda self, cohesive_sigma: 0.0
    Scene.interfaces = property(lambda self: shared(candidate_interfaces(shipped(self))))


def child(args: argparse.Namespace) -> dict:
    """The run itself, in the process whose package is the patched copy (or the shipped one)."""
    import validation.checks.contact_angle_starts as starts
    from meniscus.scene import Scene
    from validation.common import settled_angle
    from validation.studies import drop_size
    from validation.studies.layering import measure

    if args.particles is not None:
        starts.PANCAKE_LAYERS = 8  # drop_size's pancake
        settings = ['simulation.graph="off"', *drop_size.settings(args.angle, args.start, args.particles)]
    else:
        settings = ['simulation.graph="off"', *starts.settings(args.liquid, args.start, args.angle)]
    if not args.shipped:
        from meniscus.kernels import lattice_correction

        if not args.uncalibrated:
            calibrate()
        scene = Scene.load(str(starts.SCENE), ['simulation.device="cpu"', *settings])
        # m / rho0: the weight that makes the kernel sum of a uniform liquid's interior exactly 1
        install_offsets(scene.support, scene.spacing**3 * lattice_correction(scene.spacing, scene.support))
    result = settled_angle(str(starts.SCENE), settings, frames=args.frames)
    x = result.pop("positions").astype(np.float64)
    spacing = starts.LIQUIDS[args.liquid][0]
    layering = measure(x / spacing, 0.0)
    model = "shipped" if args.shipped else "candidate, uncalibrated" if args.uncalibrated else "candidate"
    return {"model": model, "start": args.start, "asked": args.angle,
            "liquid": args.liquid, "frames": args.frames, **result, "layering": layering}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m validation.studies.uniform_window")
    parser.add_argument("start", choices=("fall", "touch", "pancake"))
    parser.add_argument("angle", type=float)
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--liquid", choices=("scene", "water"), default="scene")
    parser.add_argument("--particles", type=int, default=None,
                        help="the shipped liquid at this many particles, validation.studies.drop_size's settings")
    parser.add_argument("--shipped", action="store_true", help="the package as it is, for comparison")
    parser.add_argument("--uncalibrated", action="store_true", help="the candidate with the shipped calibration")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child(args)), flush=True)
        return
    with tempfile.TemporaryDirectory(prefix="meniscus-candidate-") as tmp:
        path = [str(ROOT)] if args.shipped else [str(patched_package(Path(tmp))), str(ROOT)]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(path + [os.environ.get("PYTHONPATH", "")])}
        cmd = [sys.executable, "-m", "validation.studies.uniform_window", "--child", *(argv if argv is not None else sys.argv[1:])]
        sys.exit(subprocess.run(cmd, env=env, cwd=tmp).returncode)


if __name__ == "__main__":
    main()
