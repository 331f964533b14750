"""Requested angles at a size beyond the starts check's: a drop placed on the plate, or a pancake
left to recede, of PARTICLES particles of the shipped liquid.

The settings are validation/checks/contact_angle_starts.py's for the shipped liquid, with the
particle count changed, gravity scaled by (2196 / PARTICLES)^(2/3) so that the Bond number stays
the check's, and a 0.6 m plate. The start is "touch" (a sphere resting on the plate) or
"pancake" (a flat square LAYERS particle layers thick of the same volume). Every 25 frames it
prints the cap fit and the base radius; at the end, the settled angle of validation.common (the
cap fit over the last third of the frames, read through gravity).

Run: python -m validation.studies.drop_size ANGLE [START [PARTICLES [FRAMES [LAYERS]]]]
(defaults touch, 17000, 150 frames, 8 layers; PARTICLES sets the volume, which a pancake's box fills
with a few particles fewer; one CPU thread: 15-25 min at 17,000 particles)
Prints one JSON line per 25 frames and one with the settled angle.
"""

from __future__ import annotations

import json
import sys

import numpy as np

import validation.checks.contact_angle_starts as starts
from meniscus.analysis.contact_angle import drop_angle
from validation.common import settled_angle

PLATE = "solid[0].size=[0.6,0.6]"


def settings(angle: float, start: str, particles: int) -> list[str]:
    """The starts check's settings for the shipped liquid at `particles` particles."""
    spacing, sigma, shipped, gravity = starts.LIQUIDS["scene"]
    starts.LIQUIDS["large"] = (spacing, sigma, particles, gravity * (shipped / particles) ** (2 / 3))
    return [*starts.settings("large", start, angle), PLATE]


def main(argv: list[str]) -> dict:
    angle = float(argv[0])
    start = argv[1] if len(argv) > 1 else "touch"
    particles = int(argv[2]) if len(argv) > 2 else 17000
    frames = int(argv[3]) if len(argv) > 3 else 150
    starts.PANCAKE_LAYERS = int(argv[4]) if len(argv) > 4 else 8
    spacing = starts.LIQUIDS["scene"][0]

    def every_25(sim, frame: int) -> None:
        if frame % 25 == 0:
            x = sim.positions().astype(np.float64)
            est = drop_angle(x, 0.0, spacing, sim.scene.support)
            print(json.dumps({"frame": frame, "cap_fit": est.cap_degrees,
                              "base_radius_d0": est.base_radius / spacing}), flush=True)

    result = settled_angle(str(starts.SCENE), settings(angle, start, particles), frames=frames, watch=every_25)
    result.pop("positions")
    out = {"asked": angle, "start": start, "layers": starts.PANCAKE_LAYERS if start == "pancake" else None, **result}
    print(json.dumps(out), flush=True)
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
