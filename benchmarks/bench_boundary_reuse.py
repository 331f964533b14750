"""Boundary models kept over steps ("when_moved") against recorded every step ("every_step").

The teardrops scene after `warm` frames (every_step), continued from the same state both ways in
one process, in alternating blocks of steps (benchmarks.alternating). Also: the share of the
particles whose boundary model a when_moved step records afresh (the others reuse an earlier one),
the descent iterations of single steps taken both ways from the same states,
and how far the first-order model of Phi is off the exact integral on the face at the distances
a model may be used at (points 0.3-0.8 d0 off the skin, moved in random directions that keep them
off it).
Run: .venv/bin/python -m benchmarks.bench_boundary_reuse [warm_frames] [blocks] [steps]   (defaults 30 4 17)
or  .venv/bin/python -m benchmarks.bench_boundary_reuse wavy [triangles]   (default 100000): the droplet resting
on `meniscus bench`'s wavy plane (curved everywhere: nothing merges) with each boundary_update,
in alternating blocks after 16 frames.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import trimesh

from benchmarks.alternating import alternate
from benchmarks.bench_boundary import D0, FaceIntegrals
from meniscus.bench import droplet_over_plane
from meniscus.scene import Scene
from meniscus.simulation import Simulation

SCENE = "scenes/teardrops.toml"


def variant(update: str) -> Simulation:
    return Simulation(Scene.load(SCENE, ['simulation.device="cpu"', f'solver.boundary_update="{update}"']))


def recorded_share(sim: Simulation, steps: int) -> float:
    """Over `steps` steps, the mean share of live particles whose recording place changed."""
    changed = 0
    for _ in range(steps):
        before = sim.model_x.numpy()[: sim.count].copy()
        sim.step()
        n = min(len(before), sim.count)
        changed += int(np.any(sim.model_x.numpy()[:n] != before[:n], axis=1).sum()) + sim.count - n
    return changed / max(sim.count * steps, 1)


def same_state_iterations(first: Simulation, states: int) -> dict[str, int]:
    """Descent iterations of one step from each of `states` successive states of `first` (every_step),
    taken both ways: what keeping the models does to a step, apart from where the trajectories go."""
    total = {"every_step": 0, "when_moved": 0}
    sims = {name: variant(name) for name in total}
    for _ in range(states):
        first.step()
        state = first.state()
        for name, sim in sims.items():
            sim.restore(state)
            before = sim.descent_report()["iterations"]
            sim.step()
            total[name] += sim.descent_report()["iterations"] - before
    return total


def model_error(distances: tuple[float, ...] = (0.15, 0.3, 0.45), count: int = 4000) -> dict[str, dict]:
    """Per distance (in d0): mean and 99th percentile of |Phi exact - Phi modelled| on the face, Phi's
    model recorded at points 0.3-0.8 d0 off the skin, evaluated that far from them in random
    directions that keep them at least 0.1 d0 off the skin's plane there (where particles can be)."""
    face = FaceIntegrals()
    rng = np.random.default_rng(3)
    samples, faces = trimesh.sample.sample_surface(face.mesh, count, seed=3)
    height = rng.uniform(0.3, 0.8, count) * D0
    normal = face.mesh.face_normals[faces]
    recorded = samples + normal * height[:, None]
    terms = face.terms

    at_record = terms(recorded)
    result = {}
    for distance in distances:
        move = rng.normal(size=(count, 3))
        move *= distance * D0 / np.linalg.norm(move, axis=1)[:, None]
        outside = height + np.einsum("ij,ij->i", normal, move) > 0.1 * D0  # where a particle can be
        error = np.abs(terms(recorded + move)["phi"] - (at_record["phi"] - np.einsum("ij,ij->i", at_record["n_w"], move)))
        error = error[outside]
        result[f"{distance:g} d0"] = {"mean": float(f"{error.mean():.3g}"), "p99": float(f"{np.percentile(error, 99):.3g}")}
    return result


def main(warm: int = 30, blocks: int = 4, steps: int = 17) -> dict:
    first = variant("every_step")
    first.advance(warm)
    kept = variant("when_moved")
    kept.restore(first.state())
    result = alternate({"every_step": first, "when_moved": kept}, blocks, steps)
    result["speedup"] = round(result["every_step"]["ms_per_step"] / result["when_moved"]["ms_per_step"], 3)
    result["particles"] = kept.count
    result["recorded_share_when_moved"] = round(recorded_share(kept, steps), 3)
    result["iterations_from_the_same_states"] = same_state_iterations(first, steps)
    result["phi_model_error"] = model_error()
    return result


def on_wavy_plane(triangles: int = 100_000, blocks: int = 2, steps: int = 5) -> dict:
    """ms per step, iterations and the largest density error of the droplet on the wavy plane, per
    boundary_update."""
    folder = Path(tempfile.mkdtemp(prefix="meniscus-bench-"))
    sims = {}
    for update in ("every_iteration", "every_step", "when_moved"):
        scene = droplet_over_plane(triangles, "wavy", ['simulation.device="cpu"', f'solver.boundary_update="{update}"'],
                                   folder)
        sims[update] = Simulation(scene)
        sims[update].advance(16)  # to the plane
    result = alternate(sims, blocks, steps)
    for update, sim in sims.items():
        result[update]["max_density_error"] = round(sim.health()["max_density_error"], 5)
    result["triangles"] = sims["when_moved"].solids.device_triangles
    return result


if __name__ == "__main__":
    if sys.argv[1:2] == ["wavy"]:
        print(json.dumps(on_wavy_plane(*(int(a) for a in sys.argv[2:3]))))
    else:
        print(json.dumps(main(*(int(a) for a in sys.argv[1:4]))))
