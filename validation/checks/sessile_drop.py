"""What the cap fit reads for a drop sagging under gravity, and the Fig. 2 sweep read back as true angles.

The sweep's drops rest at gravity 0.3 m/s^2 (Bond number 0.12). meniscus.analysis.sessile puts a
Young-Laplace sessile drop of the sweep's volume (2196 d0^3), sigma and gravity through the same
sphere fit as `meniscus contact-angle` (the drop built as it builds it, validation.fig2_sweep.sweep_drop); this prints the reading of each true angle, and each
settled run of the shipped calibration table (meniscus/data: its cap-fit readings, and the true angles
validation/fig2_sweep.py read back through each run's own drop) beside the Young-Dupre prediction from
the slab energies of validation/surface_energy.py.
Run: .venv/bin/python -m validation.sessile_drop [colour_support]   (default: the scene default)
"""

from __future__ import annotations

import json
import math
import sys

from meniscus.calibration import table_path
from meniscus.scene import COLOUR_SUPPORT
from validation.fig2_sweep import GRAVITY, sweep_drop
from validation.surface_energy import adhesion_energy, same_sigma_cohesion, sigma


def main(colour_support: float = COLOUR_SUPPORT) -> dict:
    cohesion = same_sigma_cohesion(colour_support)
    st = sigma(cohesion, colour_support)  # the slab energies' sigma, for Young-Dupre
    drop = sweep_drop(colour_support)
    readings = {f"{t:g}": drop.reading(t) for t in range(35, 181, 5)}
    per_ratio = adhesion_energy(cohesion, colour_support)  # W_adh at kappa_s/kappa_f = 1
    table = json.loads(table_path(colour_support).read_text())
    # the table's true angles were read back through each run's own drop and gravity (fig2_sweep's
    # refinements differ in both); a table of readings only is read back through the sweep's drop
    true = table.get("true_angle_degrees") or [drop.true_angle(a) for a in table["angle_degrees"]]
    rows = [{"ratio": r, "measured": a, "true": t,
             "young_dupre": math.degrees(math.acos(max(-1.0, min(1.0, r * per_ratio / st - 1.0))))}
            for r, a, t in zip(table["ratio"], table["angle_degrees"], true)]
    return {"gravity": GRAVITY, "sigma": st, "reading_of_true_angle": readings, "sweep": rows}


if __name__ == "__main__":
    result = main(float(sys.argv[1]) if len(sys.argv) > 1 else COLOUR_SUPPORT)
    print(json.dumps({t: None if r is None else round(r, 1) for t, r in result["reading_of_true_angle"].items()}))
    fmt = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    print("| kappa_s/kappa_f | measured (cap fit) | true angle | Young-Dupre |\n|---|---|---|---|")
    for row in result["sweep"]:
        print(f"| {row['ratio']:.6g} | {row['measured']:.1f} | {fmt(row['true'])} | {row['young_dupre']:.1f} |")
