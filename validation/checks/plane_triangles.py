"""The droplet's contact angle on a plane of 2 triangles and of 20,000: within 2 degrees of each other.

A plane of 20,000 triangles is simulated as 2 once its flat region is merged (meniscus.flat_patches),
so the scene alone cannot tell whether the integrals themselves are mesh-independent: the third
run keeps all 20,000 on the device (SolidSet's simplify=False, as the tests and benchmarks use it).
Each run is meniscus/scenes/droplet.toml at the Fig. 2 sweep's gravity (0.3), 60 frames, one thread; the
angle is `meniscus contact-angle`'s cap fit over the last third, averaged over the first STARTS of
validation.common (runs that differ by rounding part over a few degrees; means of three repeat
closer). The cap fit, not the true angle: the gravity correction is the same for the three planes,
and it is given only for a drop at rest, while this drop still rings at frame 60.
Goal: the three mean readings within 2 degrees of each other (mesh independence of the boundary
integrals; the scene has no key for keeping a flat mesh unmerged, so the third run patches
SolidSet's `simplify` flag).
The runs integrate the triangles exactly (solver.boundary_update = "every_iteration"): this checks
the integrals. The first-order model of them (the default "auto" on a still plane) is as
mesh-independent (tests/test_surface_tension.py), but one start of the drop lands wherever the
contact line pins, several degrees apart for runs that differ by rounding (VALIDATION.md), so a
comparison of single starts with the model tells nothing about the mesh.
Run: python -m validation.checks.plane_triangles [OUT]   (default validation/out/plane_triangles; about 5 min on 2 cores)
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path
from unittest import mock

from meniscus import solids
from meniscus.analysis.contact_angle import measure_run
from meniscus.io.output import run_to_folder
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict
from validation.common import STARTS

TOLERANCE = 2.0  # degrees
RUNS = 3  # starts per plane
CASES = (("2 triangles", 1, True), ("20,000 triangles, merged", 100, True), ("20,000 triangles as given", 100, False))


def run_case(out: Path, segments: int, merge: bool, frames: int = 60, threads: int = 1, start: str | None = None) -> dict:
    """One run into `out`: its angles (measure_run) and the triangles it simulated."""
    centre = [f"fluid[0].center={start}"] if start else []
    scene = Scene.load("droplet", ['simulation.device="cpu"', f"simulation.threads={threads}",
                                               "simulation.gravity=[0.0,0.0,-0.3]", f"solid[0].segments={segments}",
                                               'solver.boundary_update="every_iteration"', *centre])
    init = solids.SolidSet.__init__
    as_given = mock.patch.object(solids.SolidSet, "__init__", lambda self, s, device, simplify=True: init(self, s, device, False))
    with nullcontext() if merge else as_given:
        sim = Simulation(scene)
    run_to_folder(sim, out, frames)
    return {"simulated_triangles": sim.solids.device_triangles, **measure_run(out)}


def one(job: tuple[Path, int, bool, str]) -> dict:
    out, segments, merge, start = job
    return run_case(out, segments, merge, start=start)


def main(out: Path) -> None:
    verdict = Verdict("plane_triangles")
    rows = ["| plane | triangles simulated | cap fits of the starts (deg) | mean |", "|---|---|---|---|"]
    jobs = [(out / f"segments_{segments}_{'merged' if merge else 'given'}_{k}", segments, merge, start)
            for _, segments, merge in CASES for k, start in enumerate(STARTS[:RUNS])]
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(one, jobs))
    means = []
    for c, (name, _, _) in enumerate(CASES):
        mine = runs[c * RUNS:(c + 1) * RUNS]
        angles = [r["contact_angle"] for r in mine]
        means.append(sum(angles) / len(angles))
        rows.append(f"| {name} | {mine[0]['simulated_triangles']:,} | {' / '.join(f'{a:.2f}' for a in angles)} | {means[-1]:.2f} |")
    print("\n".join(rows))
    verdict.expect("range of the three planes' mean cap fits", max(means) - min(means), at_most=TOLERANCE, unit=" deg",
                   digits=2)
    verdict.finish()


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("validation/out/plane_triangles"))
