"""Contact angle of a drop resting on a flat, horizontal solid, from particle positions.

Two independent estimates (METHOD.md section 7):
- spherical cap: a sphere fitted by least squares to the drop's free-surface particles, leaving
  out those within `exclude` of the wall; cos(theta) = (z_wall - z_centre) / R;
- 2 atan(height / base radius), with height and base radius taken from the particles (plus half
  a particle spacing for the particles' own extent).
The cap fit is also read back through the Young-Laplace shape of a drop sagging under the run's
gravity (meniscus.analysis.sessile): `gravity_corrected`, the true angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from meniscus.io.ply import read_positions
from meniscus.scene import Scene

if TYPE_CHECKING:
    from meniscus.analysis.sessile import SessileDrop


@dataclass
class AngleEstimate:
    cap_degrees: float | None  # None when the drop is too flat for a cap above the excluded band
    height_degrees: float
    height: float
    base_radius: float
    cap_radius: float


def free_surface(x: np.ndarray, h: float) -> np.ndarray:
    """Particles with clearly fewer neighbours within h than the bulk: the free surface."""
    counts = np.array([len(n) for n in cKDTree(x).query_ball_point(x, h)])
    return counts < 0.7 * np.percentile(counts, 90)


def fit_sphere(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere |p - c|^2 = R^2 (linear in c and R^2 - |c|^2)."""
    a = np.column_stack([2 * p, np.ones(len(p))])
    b = (p**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:3]
    return c, math.sqrt(max(sol[3] + c @ c, 0.0))


def drop_angle(x: np.ndarray, z_wall: float, spacing: float, h: float, exclude: float | None = None) -> AngleEstimate:
    exclude = 1.5 * h if exclude is None else exclude
    surface = free_surface(x, h) & (x[:, 2] > z_wall + exclude)
    cap, radius = None, float("nan")
    if surface.sum() >= 10:
        centre, radius = fit_sphere(x[surface])
        cap = math.degrees(math.acos(float(np.clip((z_wall - centre[2]) / radius, -1.0, 1.0))))
    axis = np.median(x[:, :2], axis=0)
    height = x[:, 2].max() - z_wall + 0.5 * spacing
    contact = x[:, 2] < z_wall + spacing
    base = (np.linalg.norm(x[contact, :2] - axis, axis=1).max() + 0.5 * spacing) if contact.any() else 0.0
    height_angle = math.degrees(2 * math.atan2(height, base)) if base > 0 else 180.0
    return AngleEstimate(cap, height_angle, height, base, radius)


def wall_height(run_dir: Path, x: np.ndarray, spacing: float) -> float:
    """Height of the horizontal solid face under the drop (from solids/*.ply), else below the lowest particle."""
    centre = np.median(x[:, :2], axis=0)
    lowest = x[:, 2].min()
    best = None
    for path in sorted((run_dir / "solids").glob("*.ply")):
        mesh = trimesh.load(path, process=False)
        tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        flat = np.abs(normals[:, 2]) > 0.99 * np.linalg.norm(normals, axis=1)
        lo, hi = tri[:, :, :2].min(axis=1), tri[:, :, :2].max(axis=1)
        under = flat & np.all(lo <= centre, axis=1) & np.all(hi >= centre, axis=1)
        heights = tri[under, 0, 2]
        heights = heights[heights <= lowest + spacing]
        if heights.size and (best is None or heights.max() > best):
            best = float(heights.max())
    return best if best is not None else float(lowest - 0.5 * spacing)


SETTLED_DEGREES = 2.0  # the angle may drift this much between the halves of the frames read, and spread as much
SETTLED_BASE = 0.02  # and the base radius this share of itself


def settling(angles: list[float], bases: list[float]) -> dict:
    """Whether the drop has settled over the frames read: the mean angle and base radius of their
    second half against their first (a spreading or receding drop still changes both), and the
    angle's spread over them (a drop that still rings can swing about the same mean in both halves;
    a resting one's cap fit moves by a few tenths of a degree, particle noise). With fewer than 4
    frames it cannot be told (settled None)."""
    if len(angles) < 4:
        return {"settled": None, "angle_drift": None, "base_drift": None, "angle_spread": None}
    half = len(angles) // 2
    angle_drift = float(np.mean(angles[half:]) - np.mean(angles[:half]))
    angle_spread = float(np.std(angles))
    first_base = float(np.mean(bases[:half]))
    base_drift = float(np.mean(bases[half:]) / first_base - 1.0) if first_base > 0 else float("inf")
    settled = max(abs(angle_drift), angle_spread) <= SETTLED_DEGREES and abs(base_drift) <= SETTLED_BASE
    return {"settled": bool(settled), "angle_drift": angle_drift, "base_drift": base_drift,
            "angle_spread": angle_spread}


def measure_run(run_dir: str | Path, first_frame: int | None = None) -> dict:
    """Mean and spread of both estimates over the frames read (default: the run's last third),
    and whether the drop had settled over them (`settling`): the true angle of a drop still moving
    is not given (gravity_corrected None)."""
    run_dir = Path(run_dir)
    scene = Scene.load(run_dir / "scene.toml", check_files=False)  # defaults filled in; SceneError is a ValueError
    spacing, h = scene.spacing, scene.support
    frames = sorted((run_dir / "particles").glob("*.ply"))
    if len(frames) < 2:
        raise ValueError(f"{run_dir}: needs at least 2 frames")
    start = len(frames) - max(1, len(frames) // 3) if first_frame is None else first_frame
    estimates, used = [], []
    for path in frames[start:]:
        x = read_positions(path).astype(np.float64)
        estimates.append(drop_angle(x, wall_height(run_dir, x, spacing), spacing, h))
        used.append(int(path.stem))
    summary = summarise(estimates)
    result = {"height_base": summary["height_base"], "frames": used, **summary}
    drop = sessile_drop(scene, len(x))
    cap = result["spherical_cap"]
    correct = drop is not None and cap and result["settled"] is not False
    result["gravity_corrected"] = drop.true_angle(cap["mean"]) if correct else None
    return result


def summarise(estimates: list[AngleEstimate]) -> dict:
    """Mean and spread of both estimates over these frames, the contact angle they give (the cap
    fit's mean, or height/base's where some frame is too flat for a cap) and `settling`."""
    caps = [e.cap_degrees for e in estimates if e.cap_degrees is not None]
    heights = [e.height_degrees for e in estimates]
    result = {"height_base": {"mean": float(np.mean(heights)), "std": float(np.std(heights))}}
    if len(caps) == len(heights):
        result["spherical_cap"] = {"mean": float(np.mean(caps)), "std": float(np.std(caps))}
        result["contact_angle"] = result["spherical_cap"]["mean"]
    else:  # too flat for a cap in some frames: the height/base estimate is the measurement
        result["spherical_cap"] = None
        result["contact_angle"] = result["height_base"]["mean"]
    result.update(settling(caps if len(caps) == len(heights) else heights, [e.base_radius for e in estimates]))
    return result


def sessile_drop(scene: Scene, particles: int) -> SessileDrop | None:
    """The run's drop for the gravity correction (meniscus.analysis.sessile), or None when there is
    nothing to correct for or with: no cohesion, or gravity not straight down onto the wall."""
    from meniscus.analysis.sessile import SessileDrop  # here: sessile uses this module's sphere fit

    spacing = scene.spacing
    gx, gy, gz = scene.model.simulation.gravity
    rho0 = scene.model.simulation.rest_density
    if scene.cohesion <= 0.0 or gz > 0.0 or math.hypot(gx, gy) > 1e-6 * abs(gz):
        return None
    return SessileDrop(particles * spacing**3, scene.sigma, rho0, -gz, spacing, 1.5 * scene.support)
