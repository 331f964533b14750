"""Paper Fig. 2 reproduced: contact angle against kappa_s / kappa_f for scenes/droplet.toml.

Runs (or, with --reuse, reads) a sweep of the plane's adhesion at cohesion 0.05, then writes
  validation/out/fig2/angles.md           the table,
  docs/images/contact_angle_sweep.png     angle against kappa_s / kappa_f,
  docs/images/droplets_side_by_side.png   the settled drops, side views,
  meniscus/data/contact_angle_calibration.json   the table `contact_angle = ...` uses.
Run: .venv/bin/python validation/fig2_sweep.py [--reuse]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from meniscus.io.ply import read_particles  # noqa: E402
from meniscus.sweep import run_sweep  # noqa: E402

COHESION = 0.05
RATIOS = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0]
OUT = Path("validation/out/fig2")
EXTRAS = "fig2_extra*"  # --reuse also reads further sweeps in validation/out/fig2_extra*, if present
SETTLED_STD = 5.0  # degrees: a run whose angle still moves more than this over its last frames is not
# a static angle (the edge of the wetting transition) and stays out of the calibration
SETTINGS = [f"surface_tension.cohesion={COHESION}", "simulation.gravity=[0.0,0.0,-0.3]",
            'simulation.device="cpu"']


def main(reuse: bool) -> None:
    if reuse:
        rows = [{**r, "folder": str(OUT / r["run"])} for r in json.loads((OUT / "sweep.json").read_text())]
        for extra in sorted(OUT.parent.glob(EXTRAS)):
            if (extra / "sweep.json").is_file():
                rows += [{**r, "folder": str(extra / r["run"])} for r in json.loads((extra / "sweep.json").read_text())]
    else:
        values = ",".join(str(r * COHESION) for r in RATIOS)
        rows = run_sweep("scenes/droplet.toml", [f"solid[0].adhesion={values}"], OUT, frames=60, overrides=SETTINGS)
        rows = [{**r, "folder": str(OUT / r["run"])} for r in rows]
    table = []
    for row in rows:
        ratio = float(row["solid[0].adhesion"]) / COHESION
        table.append((ratio, row["contact_angle"], row["contact_angle_std"], row["contact_angle_height_base"]))
    table.sort()
    lines = ["| kappa_s/kappa_f | contact angle (deg) | std over frames | 2 atan(h/r) (deg) |", "|---|---|---|---|"]
    lines += [f"| {r:.2f} | {a:.1f} | {s:.1f} | {b:.1f} |" for r, a, s, b in table]
    (OUT / "angles.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    ratios, angles = np.array([t[0] for t in table]), np.array([t[1] for t in table])
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=130)
    ax.plot(ratios, angles, "o-", label="spherical cap (2 atan(h/r) where too flat)")
    ax.plot(ratios, [t[3] for t in table], "s--", label="2 atan(height/base)")
    ax.set_xlabel("kappa_s / kappa_f")
    ax.set_ylabel("contact angle [deg]")
    ax.set_ylim(0, 180)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("droplet.toml, 2196 particles, kappa_f = 0.05")
    fig.tight_layout()
    fig.savefig("docs/images/contact_angle_sweep.png")
    plt.close(fig)
    side_by_side(rows)
    settled = np.array([t[2] <= SETTLED_STD for t in table])
    calibration = {"cohesion": COHESION, "particle_spacing": 0.005, "smoothing_ratio": 2.4,
                   "note": "droplet.toml, gravity 0.3 m/s^2, runs settled within 5 degrees; regenerate with "
                           "validation/fig2_sweep.py",
                   "ratio": ratios[settled].tolist(), "angle_degrees": angles[settled].tolist()}
    Path("meniscus/data/contact_angle_calibration.json").write_text(json.dumps(calibration, indent=2) + "\n")


def side_by_side(rows: list[dict]) -> None:
    rows = sorted(rows, key=lambda r: float(r["solid[0].adhesion"]))
    fig, axes = plt.subplots(1, len(rows), figsize=(2.1 * len(rows), 2.4), dpi=130, sharey=True)
    for ax, row in zip(axes, rows):
        last = sorted((Path(row["folder"]) / "particles").glob("*.ply"))[-1]
        p = read_particles(last)
        front = np.abs(p["y"] - np.median(p["y"])) < 0.006  # a slice through the middle
        ax.scatter(p["x"][front], p["z"][front], s=4, c="tab:blue")
        ax.axhline(0.0, color="0.3", lw=1)
        ax.set_aspect("equal")
        ax.set_xlim(-0.08, 0.08)
        ax.set_ylim(-0.005, 0.1)
        ax.set_xticks([])
        ratio = float(row["solid[0].adhesion"]) / COHESION
        ax.set_title(f"{ratio:.3g}: {row['contact_angle']:.0f} deg", fontsize=8)
    axes[0].set_ylabel("z [m]")
    fig.suptitle("kappa_s/kappa_f: contact angle (slice through the drop)", fontsize=9)
    fig.tight_layout()
    fig.savefig("docs/images/droplets_side_by_side.png")
    plt.close(fig)


if __name__ == "__main__":
    main("--reuse" in sys.argv)
