"""Dam break against Martin & Moyce (1952): surge-front position Z = x/a against T = t sqrt(2g/a).

meniscus/scenes/dam_break.toml: a = 0.06 m, a column 2a high (n^2 = 2), 1726 particles; the front is the
largest x plus d0/2. The reference is Martin & Moyce's n^2 = 2 series as tabulated in the SPH
literature (e.g. Koshizuka & Oka 1996). The experiment's front lags early on (the gate's opening
time), so the check holds the curve after the time shift that aligns it best, and the front speed
dZ/dT between T = 1.19 and 2.51: both within 5% of the experiment. The unshifted error is printed.

Run: python -m validation.checks.dam_break [KEY=VALUE ...]   (about 10 s; writes validation/out/dam_break.json)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict

# (T, Z) for n^2 = 2.
MARTIN_MOYCE = [(0.41, 1.11), (0.84, 1.22), (1.19, 1.44), (1.43, 1.67), (1.63, 1.89), (1.83, 2.11),
                (1.98, 2.33), (2.20, 2.56), (2.32, 2.78), (2.51, 3.00)]
SHAPE_TOLERANCE = 0.05  # largest relative error in Z after the best time shift
SPEED_TOLERANCE = 0.05  # relative error of the front speed


def run(scene_path: str = "dam_break", overrides: list[str] | None = None) -> dict:
    scene = Scene.load(scene_path, (overrides or []) + ['simulation.device="cpu"'])
    a = scene.model.fluid[0].size[0]
    g = 9.81
    sim = Simulation(scene)
    t_scale = np.sqrt(2 * g / a)
    times, fronts = [0.0], [1.0]
    t_end = 2.6 / t_scale
    while sim.time < t_end:
        sim.step()
        x = sim.positions()
        times.append(sim.time * t_scale)
        fronts.append((x[:, 0].max() + scene.spacing / 2) / a)
    times, fronts = np.array(times), np.array(fronts)
    rows = []
    for t_ref, z_ref in MARTIN_MOYCE:
        z = float(np.interp(t_ref, times, fronts))
        rows.append({"T": t_ref, "Z_martin_moyce": z_ref, "Z_meniscus": round(z, 3), "error": round(z / z_ref - 1, 4)})
    # Early-time lag of the experiment (its gate): the time shift that best aligns the curves.
    ref_t, ref_z = np.array(MARTIN_MOYCE).T
    shifts = np.linspace(0.0, 0.5, 101)
    worst = [np.max(np.abs(np.interp(ref_t - s, times, fronts) / ref_z - 1)[ref_t - s > 0.3]) for s in shifts]
    best = int(np.argmin(worst))
    speed = float((np.interp(2.51, times, fronts) - np.interp(1.19, times, fronts)) / 1.32)
    return {"particles": sim.count, "spacing": scene.spacing, "a": a, "rows": rows,
            "max_abs_error": max(abs(r["error"]) for r in rows),
            "front_speed_dZdT_T1.19_to_2.51": {"meniscus": speed, "martin_moyce": (3.00 - 1.44) / 1.32},
            "best_time_shift": float(shifts[best]), "max_abs_error_after_shift": float(worst[best])}


def main(overrides: list[str]) -> None:
    verdict = Verdict("dam_break")
    res = run(overrides=overrides)
    Path("validation/out").mkdir(parents=True, exist_ok=True)
    Path("validation/out/dam_break.json").write_text(json.dumps(res, indent=2))
    print(f"  dam_break: largest error in Z without a shift {res['max_abs_error']:.3f}; "
          f"best time shift {res['best_time_shift']:.3f}")
    verdict.expect(f"largest |Z / Z_MM - 1| after the time shift {res['best_time_shift']:.3f}",
                   res["max_abs_error_after_shift"], at_most=SHAPE_TOLERANCE, digits=2)
    speed = res["front_speed_dZdT_T1.19_to_2.51"]
    verdict.expect("front speed dZ/dT (T 1.19-2.51) against Martin & Moyce's, |relative difference|",
                   abs(speed["meniscus"] / speed["martin_moyce"] - 1), at_most=SPEED_TOLERANCE, digits=2)
    verdict.details = {"rows": res["rows"], "overrides": overrides}
    verdict.finish()


if __name__ == "__main__":
    main(sys.argv[1:])
