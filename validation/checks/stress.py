"""Random valid scenes nobody tuned, run with the defaults: every one completes, its frames stay
finite, and no particle passes through a solid.

Each scene is drawn from a seed: a drop of 80-400 particles (d0 4-6 mm, water's sigma) thrown at
1-15 m/s at one of
  - a shell: an open plane of 2 triangles, tilted up to 60 degrees, still or keyframed to rise;
  - a container: a closed box holding the drop, thrown at one of its walls;
  - a ball: a closed sphere of 1280 triangles;
  - a tilted plate: a thin closed box, tilted up to 45 degrees;
with a wetting angle from 30 to 150 degrees, and in one scene in four an emitter besides.
Through a solid means: inside a closed solid's mesh at a frame (generalised winding number), out
of a container's box, or from one side of a shell to the other between two frames while over it
(away from its edges, which the liquid may pass round). The frames are those the run wrote, so a
particle that crossed and came back within a frame is not seen; the collision tests of
tests/test_collisions.py cover single moves.

Run: python -m validation.checks.stress [SCENES] [SEED] [OUT]   (default 100 scenes, seed 1; about 10 min on 2 cores)
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from meniscus.io.ply import read_mesh, read_positions
from meniscus.io.output import run_to_folder
from meniscus.scene import Scene
from meniscus.seeding import inside_closed_mesh
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict

KINDS = ("shell", "container", "ball", "plate")
FRAMES = 12
EDGE = 0.8  # a shell's crossings are looked for over this share of its extent, away from its edges


def unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_scene(seed: int) -> dict:
    """A valid scene (as a dict) drawn from `seed`."""
    rng = np.random.default_rng(seed)
    kind = KINDS[seed % len(KINDS)]
    d0 = float(rng.uniform(0.004, 0.006))
    particles = int(rng.integers(80, 400))
    speed = float(rng.uniform(1.0, 15.0))
    angle = float(rng.uniform(30.0, 150.0))
    radius = (particles * 3 / (4 * np.pi)) ** (1 / 3) * d0
    scene: dict = {"simulation": {"particle_spacing": d0, "frames": FRAMES, "device": "cpu"},
                   "surface_tension": {"sigma": 0.072}}
    if kind == "shell":
        tilt = float(rng.uniform(0.0, 60.0))
        solid = {"name": "shell", "shape": "plane", "size": [0.3, 0.3], "rotation": [tilt, 0.0, 0.0],
                 "contact_angle": angle}
        if rng.uniform() < 0.5:
            solid["motion"] = [{"time": 0.0}, {"time": FRAMES / 60.0, "translation": [0.0, 0.0, 0.02]}]
        normal = np.array([0.0, -np.sin(np.radians(tilt)), np.cos(np.radians(tilt))])
        start = normal * (radius + 3 * d0 + 0.02)
        velocity = -normal * speed + 0.3 * speed * np.cross(normal, unit(rng))
    elif kind == "container":
        solid = {"name": "tank", "shape": "box", "size": [0.16, 0.16, 0.16], "translation": [0.0, 0.0, 0.08],
                 "container": True, "contact_angle": angle}
        start = np.array([0.0, 0.0, 0.08])
        velocity = unit(rng) * speed
    elif kind == "ball":
        solid = {"name": "ball", "shape": "sphere", "radius": 0.04, "segments": 1, "contact_angle": angle}
        direction = unit(rng)
        start = direction * (0.04 + radius + 3 * d0 + 0.02)
        velocity = -direction * speed
    else:
        tilt = float(rng.uniform(0.0, 45.0))
        solid = {"name": "plate", "shape": "box", "size": [0.2, 0.2, 0.01], "rotation": [tilt, 0.0, 0.0],
                 "contact_angle": angle}
        normal = np.array([0.0, -np.sin(np.radians(tilt)), np.cos(np.radians(tilt))])
        start = normal * (0.005 + radius + 3 * d0 + 0.02)
        velocity = -normal * speed
    scene["solid"] = [solid]
    scene["fluid"] = [{"shape": "sphere", "particles": particles, "center": start.tolist(),
                       "velocity": velocity.tolist()}]
    if seed % 4 == 3:
        scene["emitter"] = [{"center": (start + [0.0, 0.0, 2 * radius]).tolist(), "direction": (-velocity / speed).tolist(),
                             "radius": 2.5 * d0, "speed": min(speed, 3.0), "stop": 0.1}]
    return scene


def through_solid(scene: dict, out: Path) -> tuple[int, int]:
    """(frames with a non-finite value, particles found through the solid) in a run's folder."""
    solid = scene["solid"][0]
    frames = sorted((out / "particles").glob("*.ply"))
    bad_frames, through = 0, 0
    mesh = read_mesh(out / "solids" / f"{solid['name']}.ply")[:2]
    previous = None
    for path in frames:
        x = read_positions(path).astype(np.float64)
        if not np.isfinite(x).all():
            bad_frames += 1
            continue
        if solid.get("container"):
            half = np.asarray(solid["size"]) / 2.0
            through += int((np.abs(x - np.asarray(solid["translation"])) > half + 1e-6).any(axis=1).sum())
        elif solid["shape"] in ("sphere", "box"):
            through += int(inside_closed_mesh(mesh[0], mesh[1], x).sum()) if len(x) else 0
        else:  # the shell: sides of its plane as it is in this frame, while over it, between two frames
            moved = out / "solids" / solid["name"] / f"{path.stem}.ply"
            vertices, faces = read_mesh(moved)[:2] if moved.exists() else mesh
            a, b, c = vertices[faces[0]]
            normal = np.cross(b - a, c - a)
            normal /= np.linalg.norm(normal)
            centre = vertices.mean(axis=0)
            along = x - centre
            flat = along - np.outer(along @ normal, normal)
            over = np.abs(flat).max(axis=1) < EDGE * 0.15
            side = np.sign(along @ normal)
            if previous is not None and len(previous[0]) == len(x):
                was_over, was_side = previous
                through += int((over & was_over & (side * was_side < 0)).sum())
            previous = (over, side)
    return bad_frames, through


def main(count: int, seed: int, out: Path) -> None:
    verdict = Verdict("stress")
    completed, bad, through, rows = 0, 0, 0, []
    for k in range(count):
        scene = random_scene(seed * 100_000 + k)
        folder = out / f"scene_{k:03d}"
        summary = run_to_folder(Simulation(Scene.from_dict(scene)), folder, FRAMES)
        bad_frames, crossed = through_solid(scene, folder)
        completed += summary["status"] == "completed"
        bad += bad_frames
        through += crossed
        rows.append({"scene": k, "kind": KINDS[(seed * 100_000 + k) % len(KINDS)], "status": summary["status"],
                     "speed": float(np.linalg.norm(scene["fluid"][0]["velocity"])),
                     "shortest_time_step": summary["shortest_time_step"], "left_domain": summary["left_domain"],
                     "non_finite_frames": bad_frames, "through": crossed, "message": summary.get("message")})
        print(f"  scene {k}: {rows[-1]['kind']} at {rows[-1]['speed']:.1f} m/s: {summary['status']}, "
              f"shortest step {summary['shortest_time_step'] * 1e3:.3f} ms, {crossed} through", flush=True)
    (out / "stress.json").write_text(json.dumps(rows, indent=2))
    verdict.expect("scenes completed", completed, at_least=count, digits=4)
    verdict.expect("non-finite frames", bad, at_most=0, digits=4)
    verdict.expect("particles through a solid", through, at_most=0, digits=4)
    verdict.finish()


if __name__ == "__main__":
    args = sys.argv[1:]
    count = int(args[0]) if args else 100
    seed = int(args[1]) if len(args) > 1 else 1
    main(count, seed, Path(args[2]) if len(args) > 2 else Path(tempfile.mkdtemp(prefix="stress_")))
