"""Advancing and receding contact angles: does the drop's start decide where it stops?

The calibration (validation/studies/fig2_sweep.py) drops a sphere onto the plane, so its contact line only
ever advances. Here the same drop (meniscus/scenes/droplet.toml's volume, 2196 particles, gravity 0.3,
the kappa_f of sigma = 4.268 N/m at the colour support given) starts as a spherical cap already on the plane, at START_ANGLES, for each
kappa_s/kappa_f in RATIOS. A drop that starts flatter than its equilibrium must recede; one that
starts steeper must advance. If the final angle depends on the start, the contact line is pinned
(contact-angle hysteresis), and the equilibrium (Young) angle lies between the two. The table
puts beside them the sphere-start angle of the shipped calibration and the Young-Dupre
prediction acos(W_adh/sigma - 1) from the slab energies of validation/common.py. Where the
study's drops sag as a liquid (fig2_sweep.SAGS), every angle is the true one, read through the run's
own drop and gravity as the calibration's `true_angle_degrees` are (fig2_sweep.angle_row), so all
columns compare with Young-Dupre alike.

Run: python -m validation.studies.hysteresis [--reuse] [--jobs N] [--colour-support C]
Writes validation/out/hysteresis_colour_C/{angles.md, angles.json} and prints the table.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import trimesh

from meniscus.calibration import table_path
from meniscus.scene import COLOUR_SUPPORT
from meniscus.sweep import run_sweep
from validation.common import adhesion_energy, same_sigma_cohesion, sigma, sweep_settings
from validation.studies.fig2_sweep import angle_row

RATIOS = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0]
START_ANGLES = [30.0, 90.0]
D0 = 0.005
VOLUME = 2196 * D0**3  # the droplet's
FRAMES = 90


class Study:
    """Where one colour support's runs live and what they are run with."""

    def __init__(self, colour_support: float):
        self.colour_support = colour_support
        self.cohesion = round(same_sigma_cohesion(colour_support), 5)
        self.out = Path(f"validation/out/hysteresis_colour_{colour_support:g}")
        self.settings = [*sweep_settings(colour_support), 'simulation.device="cpu"', "simulation.threads=1"]  # the Fig. 2 sweep's


def young_dupre(ratio: float, slab_sigma: float, study: Study) -> float | None:
    """acos(W_adh/sigma - 1) in degrees from the slab energies of validation/common.py; None
    beyond complete wetting."""
    c = adhesion_energy(ratio * study.cohesion, study.colour_support) / slab_sigma - 1.0
    return math.degrees(math.acos(c)) if c <= 1.0 else None


def revolve(profile: np.ndarray, segments: int = 96) -> trimesh.Trimesh:
    """A closed surface of revolution about z from a profile of (r, z) points that starts and ends on
    the axis (r = 0), running so that the surface's outside is on the profile's right."""
    theta = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    inner = profile[1:-1]
    ring = np.stack([inner[:, :1] * np.cos(theta), inner[:, :1] * np.sin(theta),
                     np.repeat(inner[:, 1:], segments, axis=1)], axis=-1).reshape(-1, 3)
    vertices = np.vstack([[0.0, 0.0, profile[0, 1]], ring, [0.0, 0.0, profile[-1, 1]]])
    rings, last = len(inner), len(vertices) - 1
    index = lambda k, j: 1 + k * segments + j % segments  # noqa: E731
    faces = [[0, index(0, j), index(0, j + 1)] for j in range(segments)]
    for k in range(rings - 1):
        for j in range(segments):
            a, b, c, d = index(k, j), index(k, j + 1), index(k + 1, j), index(k + 1, j + 1)
            faces += [[a, c, d], [a, d, b]]
    faces += [[index(rings - 1, j), last, index(rings - 1, j + 1)] for j in range(segments)]
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def cap_mesh(angle_deg: float, volume: float, lift: float) -> trimesh.Trimesh:
    """A closed spherical cap of the given contact angle and volume, its base `lift` above z = 0."""
    t = math.radians(angle_deg)
    c = math.cos(t)
    radius = (3.0 * volume / (math.pi * (2.0 - 3.0 * c + c**3))) ** (1.0 / 3.0)
    alpha = np.linspace(0.0, t, 48)  # polar angle from the top of the sphere to the contact line
    dome = np.stack([radius * np.sin(alpha), radius * (np.cos(alpha) - c)], axis=1)
    base = np.stack([np.linspace(radius * math.sin(t), 0.0, 24)[1:], np.zeros(23)], axis=1)
    mesh = revolve(np.vstack([dome, base]))
    mesh.apply_translation([0.0, 0.0, lift])
    return mesh


def scene_for(start: float, out: Path) -> Path:
    """validation/droplet_by_angle.toml with the drop replaced by a cap at `start` degrees."""
    out.mkdir(parents=True, exist_ok=True)
    mesh_path = out / f"cap_{start:.0f}.obj"
    cap_mesh(start, VOLUME, 0.5 * D0).export(mesh_path)
    text = Path("validation/droplet_by_angle.toml").read_text()
    head, fluid = text.split("[[fluid]]", 1)
    rest = fluid[fluid.index("[[solid]]"):]
    scene = out / f"cap_{start:.0f}.toml"
    scene.write_text(head + f'[[fluid]]\nshape = "mesh"\nmesh = "{mesh_path.name}"\n\n' + rest)
    return scene


def sweep(start: float, reuse: bool, jobs: int, study: Study) -> dict[float, dict]:
    """The runs from one start, by ratio, each with its folder."""
    out = study.out / f"start_{start:.0f}"
    if reuse:
        rows = json.loads((out / "sweep.json").read_text())
    else:
        values = ",".join(str(r * study.cohesion) for r in RATIOS)
        rows = run_sweep(scene_for(start, study.out), [f"solid[0].adhesion={values}"], out, frames=FRAMES,
                         overrides=study.settings, jobs=jobs)
    return {round(float(r["solid[0].adhesion"]) / study.cohesion, 3): {**r, "folder": str(out / r["run"])} for r in rows}


def calibration_angles(colour_support: float) -> dict[float, float]:
    """The shipped calibration's angle per ratio: true angles where it has them, else readings."""
    data = json.loads(table_path(colour_support).read_text())
    return {round(r, 3): a for r, a in zip(data["ratio"], data.get("true_angle_degrees", data["angle_degrees"]))}


def run_angle(row: dict, study: Study) -> float | None:
    """One run's angle as the calibration states it (true where the drops sag); None if it has none."""
    if row.get("contact_angle") is None:
        return None
    true = angle_row(row, study.cohesion, study.colour_support)[-1]
    return None if math.isnan(true) else true


def main(reuse: bool = False, jobs: int = 2, colour_support: float = COLOUR_SUPPORT) -> list[dict]:
    study = Study(colour_support)
    runs = {start: sweep(start, reuse, jobs, study) for start in START_ANGLES}
    sphere = calibration_angles(colour_support)
    slab_sigma = sigma(study.cohesion, colour_support)
    table = []
    for ratio in RATIOS:
        row = {"ratio": ratio, "young_dupre": young_dupre(ratio, slab_sigma, study), "sphere_start": sphere.get(round(ratio, 3))}
        for start in START_ANGLES:
            r = runs[start].get(round(ratio, 3), {})
            row[f"start_{start:.0f}"] = run_angle(r, study) if r else None
            row[f"start_{start:.0f}_std"] = r.get("contact_angle_std")
        table.append(row)
    fmt = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    starts = " | ".join(f"from a {s:.0f} deg cap" for s in START_ANGLES)
    lines = [f"| kappa_s/kappa_f | Young-Dupre | from a falling sphere (calibration) | {starts} |",
             "|---|---|---|" + "---|" * len(START_ANGLES)]
    for row in table:
        cells = " | ".join(f"{fmt(row[f'start_{s:.0f}'])} (+-{fmt(row[f'start_{s:.0f}_std'])})" for s in START_ANGLES)
        lines.append(f"| {row['ratio']:.2f} | {fmt(row['young_dupre'])} | {fmt(row['sphere_start'])} | {cells} |")
    study.out.mkdir(parents=True, exist_ok=True)
    (study.out / "angles.md").write_text("\n".join(lines) + "\n")
    (study.out / "angles.json").write_text(json.dumps(table, indent=2) + "\n")
    print("\n".join(lines))
    return table


if __name__ == "__main__":
    args = sys.argv[1:]
    main("--reuse" in args, int(args[args.index("--jobs") + 1]) if "--jobs" in args else 2,
         float(args[args.index("--colour-support") + 1]) if "--colour-support" in args else COLOUR_SUPPORT)
