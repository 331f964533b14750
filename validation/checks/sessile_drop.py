"""A drop that does not wet, against the Young-Laplace sessile drop: what the cap fit reads under gravity.

The Fig. 2 sweep's drops rest at gravity 0.3 m/s^2 (Bond number 0.12), and the spherical-cap fit of
a sagging drop reads less than its true angle. meniscus.analysis.sessile integrates the
Young-Laplace profile of a drop of the sweep's volume, sigma and gravity, puts the particle centres
d0/2 inside its surface and fits the sphere as `meniscus contact-angle` does; for a true angle of
180 degrees (no wetting at all) it predicts a reading of about 144.5. Here the sweep's drop with no
adhesion settles from the first STARTS of validation.common for FRAMES frames, and the mean of their
readings must lie within TOLERANCE of that prediction: an independent test of the gravity
correction that every `true angle` in the project goes through. The prediction's readings of other
true angles are printed.

Run: python -m validation.checks.sessile_drop   (about 6 min on 2 cores)
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from validation.checks.verdict import Verdict
from validation.common import STARTS, settled_angle, sweep_drop, sweep_settings

TOLERANCE = 5.0  # degrees
RUNS = 3  # starts
# A drop that does not wet bounces on the plane for seconds: its centre rises and falls by about
# d0 with a period of 0.67 s, and the swing decays at about 0.3/s (the XSPH smoothing barely damps
# it; a drop placed on the plane bounces as one that falls). 60 frames read it in the air (174.8
# degrees); the reading is the mean over the last third, frames 200-300, two and a half swings.
FRAMES = 300


def settle(start: str) -> dict:
    return settled_angle("droplet", [*sweep_settings(), "solid[0].adhesion=0.0", f"fluid[0].center={start}"],
                         frames=FRAMES)


def main() -> None:
    verdict = Verdict("sessile_drop")
    drop = sweep_drop()
    predicted = drop.reading(180.0)
    readings = []
    with ProcessPoolExecutor(2) as pool:
        for start, r in zip(STARTS[:RUNS], pool.map(settle, STARTS[:RUNS])):
            readings.append(r["reading"])
            print(f"  sessile_drop: no adhesion, start {start}: cap fit {r['reading']:.1f} deg", flush=True)
    mean = float(np.mean(readings))
    print(f"  sessile_drop: mean reading {mean:.1f} deg, Young-Laplace's reading of a true 180: {predicted:.1f} deg")
    verdict.expect("|mean reading - Young-Laplace's reading of a drop that does not wet|", abs(mean - predicted),
                   at_most=TOLERANCE, unit=" deg", digits=2)
    verdict.details = {"readings": readings, "predicted_reading_of_180": predicted,
                       "reading_of_true_angle": {t: None if (v := drop.reading(t)) is None else round(v, 1)
                                                 for t in range(60, 181, 20)}}
    verdict.finish()


if __name__ == "__main__":
    main()
