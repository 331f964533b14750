"""Contact angles side by side: SPlisHSPlasH 2.19 on the droplet of scenes/droplet.toml, against its adhesion.

SPlisHSPlasH (pysplishsplash, a comparison tool, never a dependency of meniscus) runs the scene of
benchmarks/vs_splishsplash.py: DFSPH, Akinci et al. 2013 surface tension (surfaceTension 0.2) and
adhesion (surfaceTensionBoundary, swept here) on Akinci 2012 boundary particles of the same
2-triangle plane, the same drop volume, place and gravity, particle radius d0/2. Each run saves the
fluid's positions at two simulated times; meniscus's `drop_angle` measures both (cap fit and
2 atan(h/r), same spacing and h as meniscus's own runs). A run is settled when the angle moved less
than SETTLED degrees between the two times. meniscus is not re-run: its angle against kappa_s/kappa_f
is meniscus/data/contact_angle_calibration.json (VALIDATION.md).
Writes validation/out/vs_splishsplash_angles.json.
Run: .venv/bin/python -m validation.vs_splishsplash_angles [adhesion,adhesion,...]
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.vs_splishsplash import ROOT, run_splishsplash, splishsplash_scene
from meniscus.analysis.contact_angle import drop_angle
from meniscus.scene import Scene
from meniscus.seeding import sample_block

TENSIONS = [0.2, 3.0]
ADHESION = [0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0]
TIMES = (1.0, 1.5)  # simulated seconds; the meniscus droplet settles in about 1-1.5 s at this gravity
VISCOSITY = 0.001  # SPlisHSPlasH's explicit standard viscosity; its 0.01 blows the drop apart at radius d0/2
MAX_STEP = 0.001  # s; at its CFL cap of 5 ms a drop at rest blows up (surface tension limits the step, the CFL does not see it)
SETTLED = 5.0  # degrees between the two times
OUT = ROOT / "validation" / "out" / "vs_splishsplash_angles.json"
CALIBRATION = ROOT / "meniscus" / "data" / "contact_angle_calibration.json"


def contact_layer(x: np.ndarray, spacing: float) -> float:
    """Height of the lowest layer of particles (median of those within d0/2 of the lowest one)."""
    z = x[:, 2]
    return float(np.median(z[z < z.min() + 0.5 * spacing]))


def angle(x: np.ndarray, spacing: float, h: float) -> dict:
    """Both estimates, with the wall d0/2 below the contact layer, as meniscus's layer sits d0/2 above its plane."""
    layer = contact_layer(x, spacing)
    est = drop_angle(x, layer - 0.5 * spacing, spacing, h)
    both = [a for a in (est.cap_degrees, est.height_degrees) if a is not None]
    return {"angle": float(np.mean(both)), "spread": float(np.ptp(both)), "cap": est.cap_degrees,
            "height_base": est.height_degrees, "contact_layer": layer, "base_radius": est.base_radius}


def run(tension: float, adhesion: float, scene: Scene, x0: np.ndarray) -> dict:
    """One SPlisHSPlasH run to TIMES[-1], measured at each of TIMES."""
    h = scene.spacing * scene.model.simulation.smoothing_ratio
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        file = splishsplash_scene(folder, x0, scene, TIMES[-1], tension, adhesion, VISCOSITY, MAX_STEP)
        t0 = time.perf_counter()
        info = run_splishsplash(file, folder, threads=1, save_at=TIMES)
        wall = time.perf_counter() - t0
        at = {f"{t:g}": angle(np.load(folder / "out" / f"positions_{t:g}.npy").astype(np.float64), scene.spacing, h)
              for t in TIMES}
    first, last = at[f"{TIMES[0]:g}"], at[f"{TIMES[-1]:g}"]
    return {"surface_tension": tension, "adhesion": adhesion, "angle": last["angle"], "spread": last["spread"],
            "change": last["angle"] - first["angle"], "settled": abs(last["angle"] - first["angle"]) < SETTLED,
            "particles": info["particles"], "wall_s": wall, "at": at}


def meniscus_range() -> dict:
    table = json.loads(CALIBRATION.read_text())
    return {"ratio": [table["ratio"][0], table["ratio"][-1]],
            "angle_degrees": [table["angle_degrees"][0], table["angle_degrees"][-1]], "source": str(CALIBRATION.relative_to(ROOT))}


def main(tensions: list[float], adhesion: list[float]) -> dict:
    scene = Scene.load(ROOT / "scenes" / "droplet.toml", ['simulation.device="cpu"'])
    x0 = sample_block(scene.model.fluid[0], scene, 0)
    rows = [run(t, a, scene, x0) for t in tensions for a in adhesion]
    result = {"viscosity": VISCOSITY, "times": list(TIMES), "splishsplash": rows,
              "meniscus": meniscus_range()}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    given = [[float(v) for v in arg.split(",")] for arg in sys.argv[1:3]]
    print(json.dumps(main(*given, *(TENSIONS, ADHESION)[len(given):]), indent=1))
