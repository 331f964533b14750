"""Do the tears follow the skin? Reads a finished run of meniscus/scenes/teardrops.toml and reports per frame.

Usage: python -m validation.studies.teardrops RUN_DIR [EVERY]
(RUN_DIR from `meniscus run teardrops --out RUN_DIR`; EVERY: report every n-th frame.)

Per frame: particles alive, the share of them attached to the skin (in a connected body of liquid,
neighbours closer than 1.5 d0, of which some particle is within 2 d0 of the skin: not falling),
how far below the eyes the lowest attached particle has run, the wet skin area (vertex areas with
wetness > 0.5) and the frame's compute time from summary.json. Then the largest density error at
the run's latest checkpoint, with the triangles integrated exactly (whatever
`solver.boundary_update` the run used), which is how far a boundary model let particles press
into the skin.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import trimesh
import warp as wp
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from meniscus.io.checkpoint import latest_checkpoint
from meniscus.io.ply import read_mesh, read_positions
from meniscus.io.run_folder import load_run
from meniscus.scene import Scene
from meniscus.simulation import Simulation, _distance_to_mesh
from meniscus.backend.warp_start import init_warp


def skin_distance(mesh: wp.Mesh, x: np.ndarray) -> np.ndarray:
    if not len(x):
        return np.zeros(0)
    out = wp.zeros(len(x), dtype=float, device="cpu")
    wp.launch(_distance_to_mesh, len(x), [wp.array(x, dtype=wp.vec3, device="cpu"), mesh.id, 0.05, out], device="cpu")
    return out.numpy()


def attached_to_skin(x: np.ndarray, distance: np.ndarray, d0: float) -> np.ndarray:
    """Particles of every connected body of liquid that touches the skin."""
    pairs = cKDTree(x).query_pairs(1.5 * d0, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(x), len(x)))
    _, label = connected_components(graph, directed=False)
    touching = np.unique(label[distance < 2.0 * d0])
    return np.isin(label, touching)


def report(run: Path, every: int = 10) -> list[dict]:
    init_warp()
    scene = Scene.load(run / "scene.toml")
    d0 = scene.spacing
    eyes = min(e.center[2] for e in scene.model.emitter)
    folder = load_run(run)
    face = next(solid for solid in folder.solids if solid.name == "face")
    verts, faces, _ = read_mesh(face.mesh)
    mesh = wp.Mesh(points=wp.array(verts, dtype=wp.vec3, device="cpu"),
                   indices=wp.array(faces.astype(np.int32).ravel(), dtype=wp.int32, device="cpu"))
    vertex_area = np.asarray(trimesh.Trimesh(verts, faces, process=False).area_faces)
    vertex_area = np.bincount(faces.ravel(), np.repeat(vertex_area / 3.0, 3), minlength=len(verts))
    summary = run / "summary.json"  # absent while the run is still going
    seconds = json.loads(summary.read_text())["seconds_per_frame"] if summary.is_file() else []
    rows = []
    frames = list(folder.frames)
    for k in frames[::every] + ([frames[-1]] if (len(frames) - 1) % every else []):
        x = read_positions(folder.frames[k])
        attached = attached_to_skin(x, skin_distance(mesh, x), d0) if len(x) else np.zeros(0, bool)
        _, _, fields = read_mesh(face.frames[k])
        rows.append({
            "frame": k, "time": round(k * scene.frame_dt, 3), "particles": len(x),
            "attached": round(float(attached.mean()), 3) if len(x) else None,
            "run_below_eyes_mm": round(1e3 * (eyes - float(x[attached, 2].min())), 1) if attached.any() else 0.0,
            "lowest_mm": round(1e3 * float(x[:, 2].min()), 1) if len(x) else None,
            "wet_area_cm2": round(1e4 * float(vertex_area[fields["wetness"] > 0.5].sum()), 2),
            "seconds": round(seconds[k - 1], 2) if 0 < k <= len(seconds) else None,
        })
    return rows


def exact_density_error(run: Path) -> tuple[int, float] | None:
    """(frame, largest rho/rho0 - 1) at the latest checkpoint, the triangles integrated exactly."""
    path = latest_checkpoint(run / "checkpoints")
    if path is None:
        return None
    with np.load(path) as data:
        state = {key: data[key] for key in data.files}
    sim = Simulation(Scene.load(run / "scene.toml", ['solver.boundary_update="every_iteration"']), threads=1)
    sim.restore(state)
    return int(state["frame"]), float(sim.densities().max() / sim.scene.model.simulation.rest_density - 1.0)


def main() -> None:
    run = Path(sys.argv[1])
    rows = report(run, int(sys.argv[2]) if len(sys.argv) > 2 else 10)
    print(" ".join(f"{k:>18}" for k in rows[0]))
    for row in rows:
        print(" ".join(f"{str(v):>18}" for v in row.values()))
    error = exact_density_error(run)
    if error:
        print(f"largest density error at frame {error[0]} (triangles integrated exactly): {100 * error[1]:.2f}%")


if __name__ == "__main__":
    main()
