"""A requested angle is the angle a drop takes, however it arrives and whatever the liquid (issue 31).

Each request goes through `solid[0].contact_angle` on the plane of validation/droplet_by_angle.toml,
which meniscus.young_dupre turns into adhesion by Young's law on the model's relaxed slab energies:
nothing here was fitted to these runs. Three starts of the same volume:
- fall: a sphere released 4 d0 above the plate (it lands and spreads: the contact line advances),
  run for the frames its fall takes on top of FRAMES, so that it has as many frames on the plate as
  the other starts (water's fall at its low gravity takes 85 frames);
- touch: a sphere resting on the plate (the line advances from a point);
- pancake: a flat square four particle layers thick of the same volume (the line recedes where the
  angle is above the pancake's own, about 15 degrees, and advances below).
Two liquids: the scene's (sigma 4.27 N/m, d0 5 mm, 2196 particles) and water (sigma 0.072 N/m, d0
2.5 mm, 2145 particles); gravity keeps the Bond number at 0.04-0.06 (enough to hold a drop that
barely wets on the plate, little enough that the cap fit stays readable up to 150 degrees), and each
angle is the cap fit read through the Young-Laplace shape of the sagging drop (`meniscus
contact-angle`'s true angle), over the last third of FRAMES frames. A drop that has not settled
there (meniscus.analysis.contact_angle.settling: still spreading, receding or ringing) runs on a
third of its frames at a time, read again each time over the last third of all the frames run, up
to LONGEST times its frames: what is asked of the model is the angle a drop comes to rest at, and
at 150 degrees the drops bob on the plate for hundreds of frames (water's about 130 frames a
cycle), so that 150 frames read a phase of the swing, and so would a window that did not grow.
Asserted: every true angle within TOLERANCE of its request, and the hysteresis (the largest minus
the smallest angle over the starts) reported per request. A drop still not settled at the end is
said to be so beside its reading, with its spread.
Run: python -m validation.checks.contact_angle_starts [--quick]   (about 45 min on 2 cores; --quick: the
scene's liquid only)
"""

from __future__ import annotations

import math
import sys
import tomllib
from concurrent.futures import ProcessPoolExecutor

from pathlib import Path

from validation.checks.verdict import Verdict
from validation.common import settled_angle

SCENE = Path(__file__).resolve().parents[1] / "droplet_by_angle.toml"

REQUESTS = (30.0, 60.0, 90.0, 120.0, 150.0)
TOLERANCE = 8.0  # degrees, for drops of about 2,000 particles (issue: 5 at 20,000)
STARTS = ("fall", "touch", "pancake")
LIQUIDS = {  # name: (spacing, sigma, particles, gravity)
    "scene": (0.005, 4.27, 2196, 0.1),
    "water": (0.0025, 0.072, 2145, 0.01),
}
FRAMES = 150
FALL_LIFT = 4.0  # the falling sphere's gap above the plate, in spacings
LONGEST = 4  # a drop that has not settled runs on, up to this many times its frames
with open(SCENE, "rb") as scene_file:
    FRAME_RATE = tomllib.load(scene_file)["simulation"]["frame_rate"]
PANCAKE_LAYERS = 4


def settings(liquid: str, start: str, angle: float) -> list[str]:
    spacing, sigma, particles, gravity = LIQUIDS[liquid]
    volume = particles * spacing**3
    radius = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    out = [f"simulation.particle_spacing={spacing}", f"surface_tension.sigma={sigma}",
           f"simulation.gravity=[0.0,0.0,-{gravity}]", f"solid[0].contact_angle={angle}"]
    if start == "pancake":
        height = PANCAKE_LAYERS * spacing
        side = math.sqrt(volume / height)
        return [*out, 'fluid[0].shape="box"', f"fluid[0].size=[{side},{side},{height}]",
                f"fluid[0].center=[0.0,0.0,{0.5 * height + 0.5 * spacing}]"]
    lift = FALL_LIFT * spacing if start == "fall" else 0.5 * spacing
    return [*out, f"fluid[0].particles={particles}", f"fluid[0].center=[0.0,0.0,{radius + lift}]"]


def frames(liquid: str, start: str) -> int:
    """FRAMES on the plate: a falling start gets the frames its fall takes as well."""
    if start != "fall":
        return FRAMES
    spacing, _, _, gravity = LIQUIDS[liquid]
    return FRAMES + math.ceil(math.sqrt(2.0 * FALL_LIFT * spacing / gravity) * FRAME_RATE)


def run(job: tuple[str, str, float]) -> tuple[str, str, float, dict]:
    liquid, start, angle = job
    count = frames(liquid, start)
    return liquid, start, angle, settled_angle(str(SCENE), settings(liquid, start, angle), frames=count,
                                               longest=LONGEST * count)


def main(quick: bool = False) -> None:
    verdict = Verdict("contact_angle_starts")
    liquids = ("scene",) if quick else tuple(LIQUIDS)
    jobs = [(liquid, start, angle) for liquid in liquids for angle in REQUESTS for start in STARTS]
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(run, jobs))
    table = {}
    for liquid, start, angle, r in results:
        table.setdefault((liquid, angle), {})[start] = r["true"]
        moving = "" if r["settled"] is not False else (f", not settled: angle drift {r['angle_drift']:+.1f} deg, base "
                                                        f"{100 * r['base_drift']:+.0f}%")
        if r["frames_run"] > frames(liquid, start):
            moving += f", read over frames {r['frames_run'] - r['frames_run'] // 3 + 1}-{r['frames_run']}"
        print(f"  contact_angle_starts: {liquid} {start} asked {angle:g}: true {r['true']:.1f} deg "
              f"(cap fit {r['reading']:.1f} +- {r['reading_std']:.1f}, {r['particles']} particles{moving})", flush=True)
        verdict.expect(f"{liquid}, {start}, asked {angle:g} deg: |true angle - request|", abs(r["true"] - angle),
                       at_most=TOLERANCE, unit=" deg", digits=2)
    for (liquid, angle), by_start in table.items():
        spread = max(by_start.values()) - min(by_start.values())
        print(f"  contact_angle_starts: {liquid} asked {angle:g}: spread over the starts {spread:.1f} deg", flush=True)
    verdict.details = {f"{liquid} {angle:g}": by_start for (liquid, angle), by_start in table.items()}
    verdict.finish()


if __name__ == "__main__":
    main("--quick" in sys.argv[1:])
