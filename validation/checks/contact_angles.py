"""Paper Fig. 2 and `contact_angle = ...`: the angle falls as the plane's adhesion grows, follows
Young-Dupre, and a requested angle is the angle a drop takes.

1. Fig. 2: the sweep's drop (meniscus/scenes/droplet.toml, 2196 particles, gravity 0.3, 60 frames, one
   start) at kappa_s/kappa_f = RATIOS. Its true angles (the cap fit read through gravity, as
   `meniscus contact-angle` reports them) must fall strictly as the ratio grows, and lie within
   YOUNG_DUPRE_TOLERANCE of Young-Dupre's cos(theta) = W_adh / sigma - 1 with the slab energies of
   validation.common. The shipped calibration table (meniscus/data, measured by
   validation/studies/fig2_sweep.py) must fall too, up to its flattest point (beyond it the drop is
   a film), except for rises of at most TABLE_RISE within the runs' scatter, which
   meniscus.calibration leaves out.
2. Requests: validation/droplet_by_angle.toml (the same drop, no adhesion given) asked for each of
   REQUESTS through `solid[0].contact_angle`, at the calibration's protocol (gravity 0.3, 60 frames;
   requests below 50 degrees on the 6000-particle drop the calibration uses there): each true angle
   within REQUEST_TOLERANCE of the request.

Only the calibration's own protocol is checked here: other drop sizes and starts miss by more (VALIDATION.md).
Run: python -m validation.checks.contact_angles   (about 2 min on one core)
"""

from __future__ import annotations

import json

import numpy as np

from meniscus.calibration import table_path
from meniscus.scene import COLOUR_SUPPORT
from validation.checks.verdict import Verdict
from validation.common import adhesion_energy, same_sigma_cohesion, settled_angle, sigma, sweep_settings, young_dupre

RATIOS = (0.25, 0.5, 0.75)
YOUNG_DUPRE_TOLERANCE = 10.0  # degrees
TABLE_RISE = 2.0  # degrees: a rise within one start's scatter (the calibration leaves such points out)
REQUESTS = (30.0, 45.0, 60.0, 90.0, 120.0, 150.0)
REQUEST_TOLERANCE = 5.0  # degrees
LARGE_DROP = ("fluid[0].particles=6000", "fluid[0].center=[0.0,0.0,0.062]")  # below 50 degrees


def main() -> None:
    verdict = Verdict("contact_angles")
    cohesion = round(same_sigma_cohesion(COLOUR_SUPPORT), 5)
    settings = sweep_settings(COLOUR_SUPPORT)
    st = sigma(cohesion)
    per_ratio = adhesion_energy(cohesion)
    sweep = {}
    for ratio in RATIOS:
        r = settled_angle("droplet", [*settings, f"solid[0].adhesion={ratio * cohesion}"])
        sweep[ratio] = r["true"]
        yd = young_dupre(ratio, per_ratio, st)
        print(f"  contact_angles: ratio {ratio:g}: true angle {r['true']:.1f} deg (cap fit {r['reading']:.1f}), "
              f"Young-Dupre {yd:.1f}", flush=True)
        verdict.expect(f"ratio {ratio:g}: |true angle - Young-Dupre|", abs(r["true"] - yd),
                       at_most=YOUNG_DUPRE_TOLERANCE, unit=" deg", digits=2)
    angles = [sweep[r] for r in RATIOS]
    verdict.expect_true("the sweep's angle falls as kappa_s/kappa_f grows", bool(np.all(np.diff(angles) < 0)),
                        " > ".join(f"{a:.1f}" for a in angles))
    table = json.loads(table_path(COLOUR_SUPPORT).read_text())
    ratios, shipped = (np.asarray(v, float) for v in zip(*sorted(zip(table["ratio"], table["true_angle_degrees"]))))
    curve = shipped[: int(np.argmin(shipped)) + 1]  # beyond the flattest point the drop is a film
    rise = float(np.max(np.diff(curve), initial=0.0))
    print(f"  contact_angles: shipped table: {len(curve)} points from ratio 0 to {ratios[len(curve) - 1]:g} "
          f"({curve[0]:.1f} to {curve[-1]:.1f} deg), {int(np.sum(np.diff(curve) > 0))} small rises", flush=True)
    verdict.expect("shipped calibration table, up to its flattest point: the largest rise between neighbours",
                   rise, at_most=TABLE_RISE, unit=" deg", digits=2)
    requests = {}
    for angle in REQUESTS:
        extra = list(LARGE_DROP) if angle < 50.0 else []
        r = settled_angle("validation/droplet_by_angle.toml",
                          [*settings, f"solid[0].contact_angle={angle}", *extra])
        requests[angle] = {"true": r["true"], "reading": r["reading"], "particles": r["particles"]}
        verdict.expect(f"requested {angle:g} deg ({r['particles']} particles): |true angle - request|",
                       abs(r["true"] - angle), at_most=REQUEST_TOLERANCE, unit=" deg", digits=2)
    verdict.details = {"sigma": st, "W_adh_per_unit_ratio": per_ratio, "sweep_true_angles": sweep,
                       "requests": requests}
    verdict.finish()


if __name__ == "__main__":
    main()
