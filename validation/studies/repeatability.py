"""How repeatable a Fig. 2 point is: the droplet sweep's angle from several starts per ratio.

A beading drop's contact line stops where its start leads it (a degree or two either way: the
pinning of VALIDATION.md, "Advancing and receding"), so one start per ratio is not repeatable to 3
degrees at every ratio. This runs each ratio from fig2_sweep's STARTS (the scene's centre and five
shifts of up to half a particle spacing) in the sweep's set-up
(validation/studies/fig2_sweep.py: colour support 0.625 h, gravity 0.3, 60 frames, the angle over the last
20), and compares the mean of the first three starts with that of the other three.
Writes validation/out/repeatability/angles.md.
Run: python -m validation.studies.repeatability [--reuse] [--frames N] [--particles N] [--colour-support C] [RATIO ...]
(default ratios 0.25 0.5 0.75 1.0; 24 runs, two at a time: about 2.5 min on 2 cores at the sweep's 60 frames
(2026-12-24); with --frames N the runs last N frames and the angle is taken over the last third; with
--particles N the drop has N particles and starts as far above the plane; results then go to
OUT/frames_F_particles_N; with --colour-support C the sweep's settings at that support, into OUT/colour_C...)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from meniscus.scene import COLOUR_SUPPORT
from meniscus.sweep import run_sweep
from validation.common import STARTS, same_sigma_cohesion, sweep_settings
from validation.studies.fig2_sweep import angle_row

GROUP = 3  # starts per mean: the first GROUP against the rest
DROPLET_PARTICLES = 2196  # meniscus/scenes/droplet.toml's drop, which STARTS place
D0 = 0.005  # its spacing
REPEATABLE = 3.0  # degrees (METHOD.md section 7)
OUT = Path("validation/out/repeatability")


def starts_for(particles: int) -> list[str]:
    """fig2_sweep's STARTS for a drop of `particles`, raised by the growth of its radius so that it
    starts as far above the plane (6000 particles: z = 0.061, as the larger drop of VALIDATION.md)."""
    lift = ((3.0 / (4.0 * np.pi)) ** (1.0 / 3.0) * D0 * (particles ** (1.0 / 3.0) - DROPLET_PARTICLES ** (1.0 / 3.0)))
    centres = [json.loads(s) for s in STARTS]
    return [json.dumps([x, y, round(z + lift, 4)], separators=(",", ":")) for x, y, z in centres]


def runs(ratios: list[float], cohesion: float, reuse: bool, out: Path = OUT, frames: int = 60,
         particles: int = DROPLET_PARTICLES, starts: list[str] | tuple[str, ...] = STARTS,
         colour_support: float = COLOUR_SUPPORT) -> list[dict]:
    """Every (ratio, start) run of the sweep's set-up, with its folder."""
    if reuse:
        rows = json.loads((out / "sweep.json").read_text())
    else:
        settings = [*sweep_settings(colour_support), 'simulation.device="cpu"', "simulation.threads=1"]
        if particles != DROPLET_PARTICLES:
            settings.append(f"fluid[0].particles={particles}")
        rows = run_sweep("droplet", [f"solid[0].adhesion={','.join(str(r * cohesion) for r in ratios)}",
                                                 f"fluid[0].center={','.join(starts)}"], out, frames=frames,
                         overrides=settings, jobs=2)
    return [{**r, "folder": str(out / r["run"])} for r in rows]


def table(rows: list[dict], cohesion: float, starts: list[str] | tuple[str, ...] = STARTS,
          colour_support: float = COLOUR_SUPPORT) -> tuple[list[str], bool]:
    """The markdown table of true angles per ratio and start, the two means and their gap; and
    whether every gap is within REPEATABLE."""
    angles: dict[float, dict[str, float]] = {}
    for row in rows:
        ratio, *_, true = angle_row(row, cohesion, colour_support)
        angles.setdefault(round(ratio, 6), {})[row["fluid[0].center"]] = true
    head = "| kappa_s/kappa_f | " + " | ".join(f"start {k + 1}" for k in range(len(STARTS)))
    lines = [head + " | mean of 1-3 | mean of 4-6 | gap | range of single starts |",
             "|---" * (len(STARTS) + 5) + "|"]
    ok = True
    for ratio, by_start in sorted(angles.items()):
        a = np.array([by_start[s] for s in starts])
        first, rest = a[:GROUP].mean(), a[GROUP:].mean()
        ok &= bool(abs(first - rest) <= REPEATABLE)
        lines.append(f"| {ratio:g} | " + " | ".join(f"{v:.1f}" for v in a)
                     + f" | {first:.1f} | {rest:.1f} | {abs(first - rest):.1f} | {np.ptp(a):.1f} |")
    return lines, ok


def main(argv: list[str]) -> None:
    reuse = "--reuse" in argv
    frames = int(argv[argv.index("--frames") + 1]) if "--frames" in argv else 60
    particles = int(argv[argv.index("--particles") + 1]) if "--particles" in argv else DROPLET_PARTICLES
    colour = float(argv[argv.index("--colour-support") + 1]) if "--colour-support" in argv else COLOUR_SUPPORT
    out = OUT if colour == COLOUR_SUPPORT else OUT / f"colour_{colour:g}"
    if particles != DROPLET_PARTICLES:
        out = out / f"frames_{frames}_particles_{particles}"
    elif frames != 60:
        out = out / f"frames_{frames}"
    valued = ("--frames", "--particles", "--colour-support")
    numbers = [a for i, a in enumerate(argv) if not a.startswith("--") and (i == 0 or argv[i - 1] not in valued)]
    ratios = [float(a) for a in numbers] or [0.25, 0.5, 0.75, 1.0]
    cohesion = round(same_sigma_cohesion(colour), 5)
    starts = STARTS if particles == DROPLET_PARTICLES else starts_for(particles)
    lines, ok = table(runs(ratios, cohesion, reuse, out, frames, particles, starts, colour), cohesion, starts, colour)
    lines += ["", f"Means of three starts within {REPEATABLE:g} degrees of each other at every ratio: {'yes' if ok else 'NO'}."]
    (out / "angles.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1:])
