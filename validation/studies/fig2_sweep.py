"""Paper Fig. 2 reproduced: contact angle against kappa_s / kappa_f for meniscus/scenes/droplet.toml.

Runs (or, with --reuse, reads) a sweep of the plane's adhesion at the kappa_f of sigma = 4.268 N/m
for one colour support C (default: the scene default, 0.625), then writes
  validation/out/fig2_colour_C/angles.md  the table (further sweeps in fig2_colour_C_extra* are read too;
                                          where REFINEMENTS has some, also fig2_colour_C_<name>*),
  docs/images/contact_angle_sweep.png     angle against kappa_s / kappa_f (_colour_C.png for another C),
  docs/images/droplets_side_by_side.png   the settled drops, side views (in the out folder for another C),
  meniscus/data/contact_angle_calibration_colour_C.json   the table `contact_angle = ...` uses.
Each run's cap-fit angle is also read back as its true angle through the Young-Laplace shape of a
drop sagging at the sweep's gravity (meniscus.analysis.sessile; drops too flat for a cap keep
their reading), and the table maps kappa_s/kappa_f to that true angle. At the default colour support each ratio of
the main sweep runs from MAIN_STARTS starts (the drop's centre shifted) and the table takes their
mean: one start is repeatable to 5.1 degrees, the mean of three to 2.2 (validation/studies/repeatability.py, 2026-12-18).
Run: python -m validation.studies.fig2_sweep [--reuse] [--colour-support C]
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from meniscus.analysis.contact_angle import sessile_drop  # noqa: E402
from meniscus.analysis.sessile import SessileDrop  # noqa: E402
from meniscus.calibration import table_path  # noqa: E402
from meniscus.scene import COLOUR_SUPPORT, Scene  # noqa: E402
from meniscus.io.ply import read_particles  # noqa: E402
from meniscus.sweep import run_sweep  # noqa: E402
from validation.common import (EXPANSION, GRAVITY, STARTS, adhesion_energy, same_sigma_cohesion,  # noqa: E402
                               sigma, sweep_settings)

BETWEEN_RATIOS = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.25]  # 0.6625 and 0.675
RATIOS = {0.5: [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0],
          0.625: [0.0, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 1.0, 1.25, 1.5, 2.0],
          0.6625: BETWEEN_RATIOS, 0.675: BETWEEN_RATIOS,
          0.6875: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25]}
SETTLED_STD = 5.0  # degrees: a run whose angle still moves more than this over its last frames is not
# a static angle (the edge of the wetting transition) and stays out of the calibration
FLOOR_DEGREES = {0.5: 80.0, 0.625: 0.0, 0.6625: 0.0, 0.675: 0.0, 0.6875: 0.0}  # below this, requests were measured far off (VALIDATION.md)
# starts per ratio of the main sweep, averaged: one start is repeatable to 5.1 degrees, the mean of
# three to 2.2 (validation/studies/repeatability.py)
MAIN_STARTS = {0.5: 1, 0.625: 3, 0.6625: 1, 0.675: 1, 0.6875: 1}
PICTURED = {0.625: (0.0, 0.25, 0.5, 0.75, 0.9, 1.0, 1.25)}  # the ratios of the side-by-side picture (default: all)
SAGS = {0.5: False, 0.625: True, 0.6625: True, 0.675: True, 0.6875: True}  # does the drop sag as a liquid? At 0.5 it is a soft solid (with no adhesion
# it stays a sphere and reads 180), so its readings are not corrected and its table stays in readings


@dataclass(frozen=True)
class Refinement:
    """Runs that stand in for the 2196-particle drop's within `span` of kappa_s/kappa_f, where that
    drop's angle is not resolved; those outside it compare the two where both are."""

    name: str  # the out folder's suffix
    what: str  # how the runs differ, for the table's note and the plot
    settings: tuple[str, ...]
    ratios: tuple[float, ...]
    span: tuple[float, float]
    frames: int = 60


def large_drop_runs(ratios: tuple[float, ...], span: tuple[float, float]) -> Refinement:
    """The 6000-particle drop, standing in where the 2196-particle drop is a few layers thick."""
    return Refinement("large", "a drop of 6000 particles", ("fluid[0].particles=6000", "fluid[0].center=[0.0,0.0,0.062]"),
                      ratios, span)


# near no adhesion the cap-fit reading saturates at gravity 0.3 (144.5 for a true 180), so there
# the same drop is read at gravity 0.1
LOW_GRAVITY = Refinement("low_gravity", "gravity 0.1", ("simulation.gravity=[0.0,0.0,-0.1]",),
                         (0.0, 0.03, 0.05, 0.075, 0.1), (0.0, 0.075), frames=90)
# below 45-55 degrees the 2196-particle drop is 3-5 layers thick and its angle moves a layer at a
# time (at 0.625: 40 from ratio 0.925 to 0.975, 20 at 1)
BETWEEN_REFINEMENTS = (large_drop_runs((0.75, 0.85, 0.9, 0.925, 0.95, 0.975, 1.0, 1.025, 1.05, 1.1), (0.9, 1.1)),
                       LOW_GRAVITY)
REFINEMENTS = {
    0.625: (large_drop_runs((0.5, 0.75, 0.9, 0.925, 0.95, 0.975, 1.0, 1.00625, 1.0125, 1.01875, 1.025, 1.05, 1.1),
                            (0.925, 1.1)), LOW_GRAVITY),
    0.6625: BETWEEN_REFINEMENTS,
    0.675: BETWEEN_REFINEMENTS,
    0.6875: (large_drop_runs((0.7, 0.8, 0.85, 0.875, 0.9, 0.925, 0.95, 0.975, 1.0, 1.05), (0.85, 1.05)), LOW_GRAVITY),
}


def sweep_rows(out: Path, reuse: bool, ratios: tuple[float, ...], cohesion: float, settings: list[str],
               frames: int = 60, starts: int = 1) -> list[dict]:
    """The runs of one sweep of the plane's adhesion from the first `starts` STARTS (with those of
    out's _extra* folders beside it when reused), each with its folder. An extra folder adds only
    adhesions not read before it: a repeat of one would be averaged in as one more start."""
    if reuse:
        rows: list[dict] = []
        for folder in [out, *sorted(out.parent.glob(f"{out.name}_extra*"))]:  # further sweeps beside it
            if (folder / "sweep.json").is_file():
                read = {str(r["solid[0].adhesion"]) for r in rows}
                rows += [{**r, "folder": str(folder / r["run"])} for r in json.loads((folder / "sweep.json").read_text())
                         if str(r["solid[0].adhesion"]) not in read]
        return rows
    values = ",".join(str(r * cohesion) for r in ratios)
    vary = [f"solid[0].adhesion={values}", *([f"fluid[0].center={','.join(STARTS[:starts])}"] if starts > 1 else [])]
    rows = run_sweep("droplet", vary, out, frames=frames, overrides=settings)
    return [{**r, "folder": str(out / r["run"])} for r in rows]


def merge_starts(rows: list[dict], measured: dict[str, tuple]) -> tuple[list[dict], dict[str, float]]:
    """One row per adhesion: the first start's run, its measurement replaced by the mean over the
    starts (a true angle stays NaN if any start's is); and, per kept run, the range of the starts'
    true angles (NaN where one is)."""
    groups: dict[str, list[dict]] = {}
    for row in rows:
        groups.setdefault(str(row["solid[0].adhesion"]), []).append(row)
    kept, spread = [], {}
    for group in groups.values():
        values = np.array([measured[r["folder"]] for r in group], dtype=float)
        first = group[0]["folder"]
        measured[first] = (*values[:, :4].mean(axis=0), measured[first][4], float(values[:, 5].mean()))
        spread[first] = float(np.ptp(values[:, 5]))
        kept.append(group[0])
    return kept, spread


def in_span(row: dict, cohesion: float, span: tuple[float, float]) -> bool:
    return span[0] - 1e-9 <= float(row["solid[0].adhesion"]) / cohesion <= span[1] + 1e-9


def table_angle(reading: float, drop: SessileDrop) -> float:
    """A reading as the true angle of its drop sagging at its gravity; a drop too flat to correct
    keeps its reading; NaN for a reading at or beyond that of a drop that does not wet at all (its
    true angle is anywhere near 180: not a measurement, so not a table point)."""
    if reading >= drop.reading(180.0):
        return float("nan")
    true = drop.true_angle(reading)
    return reading if true is None else true


def main(reuse: bool, colour_support: float = COLOUR_SUPPORT) -> None:
    cohesion = round(same_sigma_cohesion(colour_support), 5)  # 0.05 at 0.5, 0.07102 at 0.625
    out = Path(f"validation/out/fig2_colour_{colour_support:g}")
    default = colour_support == COLOUR_SUPPORT
    plot = Path("docs/images") / ("contact_angle_sweep.png" if default else f"contact_angle_sweep_colour_{colour_support:g}.png")
    drops = Path("docs/images" if default else out) / "droplets_side_by_side.png"
    settings = [*sweep_settings(colour_support), 'simulation.device="cpu"', "simulation.threads=1"]  # a run per core
    starts = MAIN_STARTS[colour_support]
    small = sweep_rows(out, reuse, tuple(RATIOS[colour_support]), cohesion, settings, starts=starts)
    refined = {ref: sweep_rows(out.with_name(f"{out.name}_{ref.name}"), reuse, ref.ratios, cohesion,
                               [*settings, *ref.settings], ref.frames) for ref in REFINEMENTS.get(colour_support, ())}
    refined = {ref: runs for ref, runs in refined.items() if runs}  # reused: a refinement not yet run is left out
    rows = [r for r in small if not any(in_span(r, cohesion, ref.span) for ref in refined)]
    for ref, runs in refined.items():
        rows += [{**r, "refinement": ref.name} for r in runs if in_span(r, cohesion, ref.span)]
    measured = {r["folder"]: angle_row(r, cohesion, colour_support) for r in small + sum(refined.values(), [])}
    single = dict(measured)  # each run's own, for the picture of the drops
    small, spread = merge_starts(small, measured)
    rows = [r for r in rows if r["folder"] in spread or "refinement" in r]
    table = sorted(((*measured[r["folder"]], r.get("refinement", ""), spread.get(r["folder"])) for r in rows),
                   key=lambda t: t[0])
    ratios, angles = np.array([t[0] for t in table]), np.array([t[1] for t in table])
    settled = np.array([t[2] <= SETTLED_STD for t in table])
    true = np.array([t[5] for t in table])
    source = np.array([t[6] for t in table])
    lines = ["| kappa_s/kappa_f | runs | contact angle (deg) | std over frames | 2 atan(h/r) (deg) | true angle (deg) "
             "| range between starts (deg) |", "|---|---|---|---|---|---|---|"]
    whats = {ref.name: ref.what for ref in refined}
    main_runs = "the sweep" + (f", mean of {starts} starts" if starts > 1 else "")
    lines += [f"| {r:.6g} | {whats.get(k, main_runs)} | {a:.1f} | {s:.1f} | {b:.1f} | {'>= 175' if np.isnan(t) else f'{t:.1f}'} "
              f"| {'-' if d is None or starts == 1 else f'{d:.1f}'} |" for r, a, s, b, _, t, k, d in table]
    by_ratio = {round(t[0], 6): t for t in (measured[r["folder"]] for r in small)}
    for ref, runs in refined.items():
        lines += ["", f"The sweep against {ref.what}, where both were run (true angles, deg):", "",
                  f"| kappa_s/kappa_f | the sweep | {ref.what} |", "|---|---|---|"]
        for t in sorted(measured[r["folder"]] for r in runs):
            if (other := by_ratio.get(round(t[0], 6))) is not None:
                lines.append(f"| {t[0]:.6g} | {other[5]:.1f} | {t[5]:.1f} |")
    (out / "angles.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    flattest = ratios[np.argmin(np.where(settled, angles, np.inf))]
    film = ratios > flattest  # beyond the flattest drop: a film
    curve = settled & ~film
    heights = np.array([t[3] for t in table])
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=130)
    if SAGS[colour_support]:
        ax.plot(ratios[curve], true[curve], "^-", label="true angle (the cap fit read through gravity)")
        for ref, marker in zip(refined, ("k^", "kv")):
            mine = curve & (source == ref.name)
            ax.plot(ratios[mine], true[mine], marker, mfc="none", ms=8, label=f"  of which {ref.what}")
        expansion = EXPANSION.get(colour_support, 0.0)
        w_per_ratio = (adhesion_energy(cohesion, colour_support, expansion)  # W_adh / sigma at ratio 1
                       / sigma(cohesion, colour_support, expansion))
        r = np.linspace(0.0, 1.0 / w_per_ratio * 2.0, 200)
        ax.plot(r, np.degrees(np.arccos(np.clip(r * w_per_ratio - 1.0, -1.0, 1.0))), ":", color="0.3",
                label="Young-Dupre from the slab energies")
    ax.plot(ratios[curve], angles[curve], "o-", label="spherical cap (2 atan(h/r) where too flat)")
    ax.plot(ratios[curve], heights[curve], "s--", label="2 atan(height/base)")
    if not curve.all():
        ax.plot(ratios[~curve], angles[~curve], "o", mfc="none", color="0.5", label="a film, or not settled")
    ax.set_xlabel("kappa_s / kappa_f")
    ax.set_ylabel("contact angle [deg]")
    ax.set_ylim(0, 180)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"droplet.toml, 2196 particles{f' (the mean of {starts} starts)' if starts > 1 else ''}, "
                 f"kappa_f = {cohesion:g}\ncolour support {colour_support:g} h"
                 + ("\n" if refined else "") + "; ".join(f"{ref.what}: ratios {ref.span[0]:g}-{ref.span[1]:g}" for ref in refined),
                 fontsize=8)
    fig.tight_layout()
    fig.savefig(plot)
    plt.close(fig)
    true_of = {round(t[0], 6): t[5] for t in (single[r["folder"]] for r in small)} if SAGS[colour_support] else {}
    pictured = PICTURED.get(colour_support)
    side_by_side([r for r in small if Path(r["folder"]).parent == out  # the main sweep's drops, the films left out
                  and float(r["solid[0].adhesion"]) / cohesion <= flattest + 1e-9
                  and (pictured is None or any(abs(float(r["solid[0].adhesion"]) / cohesion - p) < 1e-6 for p in pictured))],
                 cohesion, drops, true_of)
    calibration = {"cohesion": cohesion, "colour_support": colour_support,
                   **({"expansion_stiffness": EXPANSION[colour_support]} if colour_support in EXPANSION else {}),
                   "particle_spacing": 0.005,
                   "smoothing_ratio": 2.4, "floor_degrees": FLOOR_DEGREES[colour_support],
                   "note": f"droplet.toml, gravity {GRAVITY} m/s^2, runs settled within 5 degrees"
                           + "".join(f"; {ref.what} from ratio {ref.span[0]:g} to {ref.span[1]:g}" for ref in refined)
                           + "; angle_degrees as the "
                           "cap fit reads them, true_angle_degrees read back through gravity (meniscus.analysis.sessile); "
                           f"regenerate with validation/studies/fig2_sweep.py --colour-support {colour_support}",
                   "ratio": ratios[settled].tolist(), "angle_degrees": angles[settled].tolist(),
                   **({"true_angle_degrees": true[settled].tolist()} if SAGS[colour_support] else {})}
    large = [t for t in table if t[4] != 2196]
    if large:  # requests below its angles are calibrated on the large drop (meniscus.calibration)
        calibration["large_drop"] = {"particles": large[0][4], "from_ratio": large[0][0], "below_degrees": large[0][5]}
    if SAGS[colour_support]:  # the rows beyond any drop's reading are left out
        known = np.isfinite(true[settled])
        for key in ("ratio", "angle_degrees", "true_angle_degrees"):
            calibration[key] = np.asarray(calibration[key])[known].tolist()
    table_path(colour_support).write_text(json.dumps(calibration, indent=2) + "\n")


def angle_row(row: dict, cohesion: float, colour_support: float) -> tuple:
    """(ratio, reading, its std over frames, 2 atan(h/r), particles, true angle) of one run; the true
    angle read back through the run's own drop and gravity where the sweep's drops sag (NaN: beyond
    any reading)."""
    reading, particles = row["contact_angle"], int(row["particles"])
    true = reading
    if SAGS[colour_support]:
        drop = sessile_drop(Scene.load(Path(row["folder"]) / "scene.toml", check_files=False), particles)
        true = table_angle(reading, drop)
    return (float(row["solid[0].adhesion"]) / cohesion, reading, row["contact_angle_std"],
            row["contact_angle_height_base"], particles, float(true))


def side_by_side(rows: list[dict], cohesion: float, path: Path, true_of: dict[float, float]) -> None:
    """Slices through the settled drops, titled with the ratio, the cap fit's reading and, where
    known, the true angle."""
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
        ratio = float(row["solid[0].adhesion"]) / cohesion
        true = true_of.get(round(ratio, 6))  # NaN: read beyond any drop, so the true angle is 175-180
        true_text = ("" if true is None or abs(true - row["contact_angle"]) < 0.5
                     else ", true 175-180" if np.isnan(true) else f", true {true:.0f}")
        ax.set_title(f"{ratio:.3g}: {row['contact_angle']:.0f} deg{true_text}", fontsize=8)
    axes[0].set_ylabel("z [m]")
    fig.suptitle("kappa_s/kappa_f: contact angle as read (and the true angle, read through gravity; slices through the drops)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    args = sys.argv[1:]
    main("--reuse" in args, float(args[args.index("--colour-support") + 1]) if "--colour-support" in args else COLOUR_SUPPORT)
