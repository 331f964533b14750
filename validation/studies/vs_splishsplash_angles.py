"""Contact angles side by side: SPlisHSPlasH 2.19 on the droplet of meniscus/scenes/droplet.toml, against its adhesion.

SPlisHSPlasH (pysplishsplash, a comparison tool, never a dependency of meniscus) runs the scene of
benchmarks/vs_splishsplash.py: DFSPH, Akinci et al. 2013 surface tension (surfaceTension) and
adhesion (surfaceTensionBoundary, swept here) against the same 2-triangle plane, as Akinci 2012
boundary particles or as a Bender 2019 volume map; the same drop volume, place and gravity, particle
radius d0/2, 1 thread (2 OpenMP threads ran 35 times slower on 2 cores shared with another job).
Each run saves the fluid's positions at two simulated times and meniscus's `drop_angle` measures
both (cap fit and 2 atan(h/r), with meniscus's spacing and h) on the drop without the particles it
shed. The wall is put d0/2 below the drop's lowest particle layer, where it is in meniscus's runs
(the plane itself). A run is settled when its angle moved less than SETTLED degrees between the two
times. meniscus is not re-run: its angle against kappa_s/kappa_f is its calibration table for each
colour support (meniscus/data/contact_angle_calibration_colour_*.json).
Writes validation/out/vs_splishsplash_angles.json.
Run: python -m validation.studies.vs_splishsplash_angles [boundary tension adhesion,adhesion,...]
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from benchmarks.vs_splishsplash import ROOT, run_splishsplash, splishsplash_scene
from meniscus.analysis.contact_angle import drop_angle
from meniscus.calibration import table_path
from meniscus.scene import Scene
from meniscus.seeding import sample_block

PARTICLES, VOLUME_MAP = 0, 2  # SPlisHSPlasH's boundaryHandlingMethod
# (boundary, surfaceTension, surfaceTensionBoundary values): 0.2 is benchmarks/vs_splishsplash.py's
# tension, under which gravity flattens the drop to a puddle; 3 and 10 keep it a cap with no adhesion
SWEEPS = [(PARTICLES, 0.2, [0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0]),
          (VOLUME_MAP, 0.2, [0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0]),
          (VOLUME_MAP, 3.0, [0.0, 3.0, 10.0, 30.0, 50.0, 100.0]),
          (VOLUME_MAP, 10.0, [0.0, 30.0, 100.0, 300.0])]
TIMES = (1.0, 1.5)  # simulated seconds; the meniscus droplet settles in about 1-1.5 s at this gravity
VISCOSITY = 0.001  # its explicit standard viscosity; 0.01 blows the drop apart at radius d0/2 and a 5 ms step
MAX_STEP = 0.001  # s; capped at 5 ms, a drop of tension 3 blew up at rest (its CFL step sees speeds only)
SETTLED = 5.0  # degrees between the two times
OUT = ROOT / "validation" / "out" / "vs_splishsplash_angles.json"


def contact_layer(x: np.ndarray, spacing: float) -> float:
    """Height of the lowest layer of particles (median of those within d0/2 of the lowest one)."""
    z = x[:, 2]
    return float(np.median(z[z < z.min() + 0.5 * spacing]))


def main_drop(x: np.ndarray, spacing: float) -> np.ndarray:
    """The largest group of particles linked by neighbours within 1.5 d0: the drop without what it shed."""
    links = cKDTree(x).sparse_distance_matrix(cKDTree(x), 1.5 * spacing)
    _, label = connected_components(links, directed=False)
    return x[label == np.bincount(label).argmax()]


def angle(x: np.ndarray, spacing: float, h: float) -> dict | None:
    """Both estimates and the drop's shape; None when the positions are no longer finite (it blew up)."""
    if not np.isfinite(x).all():
        return None
    drop = main_drop(x, spacing)
    layer = contact_layer(drop, spacing)
    est = drop_angle(drop, layer - 0.5 * spacing, spacing, h)
    both = [a for a in (est.cap_degrees, est.height_degrees) if a is not None]
    return {"angle": float(np.mean(both)), "spread": float(np.ptp(both)), "cap": est.cap_degrees,
            "height_base": est.height_degrees, "height": est.height, "base_radius": est.base_radius,
            "contact_layer": layer, "shed": len(x) - len(drop), "centre": np.median(drop[:, :2], axis=0).tolist()}


def run(boundary: int, tension: float, adhesion: float, scene: Scene, x0: np.ndarray) -> dict:
    """One SPlisHSPlasH run to TIMES[-1], measured at each of TIMES."""
    h = scene.spacing * scene.model.simulation.smoothing_ratio
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        file = splishsplash_scene(folder, x0, scene, TIMES[-1], tension, adhesion, VISCOSITY, MAX_STEP, boundary)
        t0 = time.perf_counter()
        info = run_splishsplash(file, folder, threads=1, save_at=TIMES)
        wall = time.perf_counter() - t0
        at = {f"{t:g}": angle(np.load(folder / "out" / f"positions_{t:g}.npy").astype(np.float64), scene.spacing, h)
              for t in TIMES}
    row = {"boundary": "volume map" if boundary == VOLUME_MAP else "particles", "surface_tension": tension,
           "adhesion": adhesion, "particles": info["particles"], "wall_s": round(wall, 1), "at": at}
    first, last = at[f"{TIMES[0]:g}"], at[f"{TIMES[-1]:g}"]
    if first is None or last is None:
        return {**row, "angle": None, "spread": None, "change": None, "settled": False, "blew_up": True}
    change = last["angle"] - first["angle"]
    return {**row, "angle": last["angle"], "spread": last["spread"], "change": change,
            "settled": abs(change) < SETTLED, "blew_up": False}


def meniscus_curves() -> dict:
    """The shipped calibration tables, by colour support."""
    curves = {}
    for colour_support in (0.5, 0.625):
        table = json.loads(table_path(colour_support).read_text())
        curves[f"colour_support_{colour_support:g}"] = {"kappa_s_over_kappa_f": table["ratio"],
                                                        "angle_degrees": table["angle_degrees"], "note": table["note"]}
    return curves


def main(sweeps: list[tuple[int, float, list[float]]]) -> dict:
    scene = Scene.load(ROOT / "meniscus" / "scenes" / "droplet.toml", ['simulation.device="cpu"'])
    x0 = sample_block(scene.model.fluid[0], scene, 0)
    rows = [run(b, t, a, scene, x0) for b, t, adhesion in sweeps for a in adhesion]
    result = {"viscosity": VISCOSITY, "max_time_step": MAX_STEP, "times": list(TIMES), "splishsplash": rows,
              "meniscus": meniscus_curves()}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    args = sys.argv[1:4]
    chosen = [(int(args[0]), float(args[1]), [float(a) for a in args[2].split(",")])] if args else SWEEPS
    print(json.dumps(main(chosen), indent=1))
