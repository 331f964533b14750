"""A procedural human head: the solid of the teardrops scene, tears running from the eyes down the cheeks.

The skin is star-shaped about CENTRE: each direction u of a geodesic sphere, gathered a little toward
the nose, goes to CENTRE + r(u) u, r being a smooth union of a cranium and a jaw ellipsoid
plus smooth bumps and dents (brows, eye sockets and closed lids, nose, cheeks, lips, chin, ears). A ray
from CENTRE meets such a skin once, so its tessellation cannot cross itself: every triangle stays
counter-clockwise seen from CENTRE. Metres, z up, the face toward -y; "left" is the head's own left (+x).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh

if TYPE_CHECKING:
    from matplotlib.axes import Axes

DEFAULT_SUBDIVISIONS = 58  # 20 * 58^2 = 67,280 triangles

# (centre, semi-axes) of the ellipsoids whose smooth union is the bare head
CRANIUM = ((0.0, 0.012, 0.015), (0.074, 0.098, 0.095))
JAW = ((0.0, -0.008, -0.050), (0.068, 0.078, 0.076))
UNION_SOFTNESS = 0.005  # m: width of the blend where the two ellipsoids meet
CENTRE = np.array([0.0, 0.0, -0.02])  # the skin is star-shaped about this point
NOSE_AXIS = np.array([0.0, -1.0, -0.3]) / np.hypot(1.0, 0.3)  # from CENTRE toward the nose
GATHER, GATHER_WIDTH = 0.4, 0.25  # directions within ~GATHER_WIDTH rad of it come 1 / (1 - GATHER) closer

# Gaussian bumps (+) and dents (-) along the radius: x, z centre, sx, sz (m), tilt (rad), height (m),
# placed on the bare head seen from the front; mirrored ones come in pairs about x = 0.
MIRRORED = (
    (0.031, 0.012, 0.020, 0.0065, -0.12, 0.0035),  # brow ridge
    (0.030, -0.005, 0.0165, 0.0125, 0.0, -0.0165),  # eye socket
    (0.022, 0.000, 0.0060, 0.0060, 0.0, -0.0030),  # hollow between the brow and the nose
    (0.0305, -0.0075, 0.0110, 0.0068, 0.08, 0.0125),  # closed lid over the eyeball
    (0.0310, -0.0085, 0.0120, 0.0018, 0.10, -0.0018),  # slit between the lids
    (0.0300, -0.0015, 0.0120, 0.0020, 0.05, 0.0010),  # upper lid fold
    (0.042, -0.036, 0.017, 0.019, 0.3, 0.0080),  # cheek
    (0.052, -0.018, 0.013, 0.009, 0.2, 0.0050),  # cheekbone
    (0.0145, -0.0490, 0.0060, 0.0055, 0.0, 0.0090),  # nostril wing
    (0.0065, -0.0535, 0.0025, 0.0020, 0.0, -0.0025),  # nostril
    (0.0040, -0.0610, 0.0015, 0.0040, 0.0, 0.0008),  # philtrum column
    (0.0215, -0.0740, 0.0030, 0.0030, 0.0, -0.0020),  # corner of the mouth
    (0.052, -0.085, 0.015, 0.020, 0.0, -0.0030),  # below the cheek, toward the jaw
)
CENTRAL = (
    (0.0, 0.008, 0.012, 0.008, 0.0, 0.0020),  # glabella
    (0.0, -0.068, 0.024, 0.020, 0.0, 0.0080),  # teeth under the lips
    (0.0, -0.0885, 0.0120, 0.0035, 0.0, -0.0012),  # under the lower lip
    (0.0, -0.1030, 0.0150, 0.0110, 0.0, 0.0140),  # chin
)
NASION_Z, NOSE_TIP_Z = 0.002, -0.046  # where the nose ridge starts and where it is highest
NOSE_HEIGHT, SUBNASALE_Z = 0.024, -0.054
MOUTH_Z, MOUTH_HALF_WIDTH, MOUTH_RISE = -0.0750, 0.022, 0.0015
EARS = (  # the same, on the bare head seen from the side: y, z centre, sy, sz, tilt, height
    (0.012, -0.018, 0.011, 0.019, 0.25, 0.0140),  # outer ear
    (0.008, -0.020, 0.0055, 0.0085, 0.25, -0.0080),  # bowl of the ear
    (0.014, -0.006, 0.0055, 0.0070, 0.25, -0.0035),  # hollow under the rim
)

LANDMARKS = {  # name: (x, z) where the skin is seen from the front
    "left_eye_inner": (0.0170, -0.0085),
    "right_eye_inner": (-0.0170, -0.0085),
    "left_cheek": (0.042, -0.036),
    "right_cheek": (-0.042, -0.036),
    "chin": (0.0, -0.1030),
}


def geodesic_sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions and outward-wound triangles of an icosahedron whose edges are cut into n segments.

    Grid points are keyed by their integer weights on the 12 icosahedron corners, so the copies made by
    neighbouring faces along a shared edge merge exactly."""
    t = (1.0 + 5.0**0.5) / 2.0
    corners = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                        [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    ico = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                    [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                    [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    i, j = (g.ravel() for g in np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij"))
    i, j = i[i + j <= n], j[i + j <= n]

    def at(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # index of grid point (a, b) in (i, j)
        return a * (n + 1) - a * (a - 1) // 2 + b

    a, b = i[i + j < n], j[i + j < n]
    cells = np.concatenate([np.stack([at(a, b), at(a + 1, b), at(a, b + 1)], axis=1),
                            np.stack([at(a + 1, b), at(a + 1, b + 1), at(a, b + 1)], axis=1)[a + b < n - 1]])
    weights = np.zeros((len(ico), len(i), 12), np.int64)
    faces_idx = np.arange(len(ico))[:, None]
    weights[faces_idx, :, ico[:, 0:1]] += n - i - j
    weights[faces_idx, :, ico[:, 1:2]] += i
    weights[faces_idx, :, ico[:, 2:3]] += j
    keys, inverse = np.unique(weights.reshape(-1, 12), axis=0, return_inverse=True)
    points = keys @ corners
    triangles = inverse.reshape(len(ico), -1)[:, cells].reshape(-1, 3)
    return points / np.linalg.norm(points, axis=1, keepdims=True), triangles


def _gather_toward_nose(u: np.ndarray) -> np.ndarray:
    """Directions moved toward the nose, whose skin stretches most along the rays: the angle t to
    NOSE_AXIS becomes t (1 - GATHER exp(-t^2 / 2 GATHER_WIDTH^2)), which grows with t, so no triangle flips."""
    cos = np.clip(u @ NOSE_AXIS, -1.0, 1.0)
    t = np.arccos(cos)
    across = u - cos[:, None] * NOSE_AXIS
    across /= np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-300)
    t = t * (1.0 - GATHER * np.exp(-0.5 * (t / GATHER_WIDTH) ** 2))
    return np.cos(t)[:, None] * NOSE_AXIS + np.sin(t)[:, None] * across


def _ellipsoid_distance(u: np.ndarray, centre: tuple, axes: tuple) -> np.ndarray:
    """Distance from CENTRE (inside the ellipsoid) along unit directions u to its surface."""
    d, c = u / np.asarray(axes), (np.asarray(centre) - CENTRE) / np.asarray(axes)
    a, b, k = (d * d).sum(axis=1), d @ c, c @ c - 1.0
    return (b + np.sqrt(b * b - a * k)) / a


def _bare_radius(u: np.ndarray) -> np.ndarray:
    """Radius of the featureless head: a soft maximum of the cranium and the jaw."""
    r1, r2 = _ellipsoid_distance(u, *CRANIUM), _ellipsoid_distance(u, *JAW)
    return UNION_SOFTNESS * np.logaddexp(r1 / UNION_SOFTNESS, r2 / UNION_SOFTNESS)


def _gaussian(x: np.ndarray, z: np.ndarray, cx: float, cz: float, sx: float, sz: float, tilt: float) -> np.ndarray:
    """A unit bump centred at (cx, cz), its axes sx, sz turned by tilt."""
    c, s = np.cos(tilt), np.sin(tilt)
    dx, dz = x - cx, z - cz
    a, b = c * dx + s * dz, -s * dx + c * dz
    return np.exp(-0.5 * ((a / sx) ** 2 + (b / sz) ** 2))


def _nose(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The bridge rising from the nasion to the tip and the underside falling back to the lip: two
    lines whose soft minimum rounds the tip, on a cross-section that widens toward the tip."""
    bridge = (NASION_Z - z) / (NASION_Z - NOSE_TIP_Z)
    underside = (z - SUBNASALE_Z) / (NOSE_TIP_Z - SUBNASALE_Z)
    profile = -0.3 * np.logaddexp(-bridge / 0.3, -underside / 0.3)
    height = 0.08 * np.logaddexp(0.0, profile / 0.08)
    width = 0.0045 + 0.0042 * _smoothstep(bridge)
    return NOSE_HEIGHT * height * np.exp(-0.5 * (x / width) ** 2)


def _lips(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Upper and lower lip, full in the middle and thinning to the corners, parted by the mouth line.
    The line rises toward the middle as much as the bulge there, pushed out along rays that slant
    down, lowers it: the mouth is seen level."""
    full = np.exp(-1.5 * (x / MOUTH_HALF_WIDTH) ** 2 - (x / MOUTH_HALF_WIDTH) ** 4)
    line = MOUTH_Z + MOUTH_RISE * full
    upper = np.exp(-0.5 * ((z - line - 0.0015 - 0.003 * full) / (0.0018 + 0.0012 * full)) ** 2)
    lower = np.exp(-0.5 * ((z - line + 0.0015 + 0.0045 * full) / (0.0018 + 0.0017 * full)) ** 2)
    parting = np.exp(-0.5 * ((z - line) / 0.0018) ** 2) * np.exp(-((x / MOUTH_HALF_WIDTH) ** 6))
    return full * (0.0045 * upper + 0.0055 * lower) - 0.003 * parting


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _relief(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Radial offset of the features at skin points seen from the front (face) and the side (ears)."""
    x, y, z = points.T
    face = _nose(x, z) + _lips(x, z)
    for cx, cz, sx, sz, tilt, height in MIRRORED:
        face += height * (_gaussian(x, z, cx, cz, sx, sz, tilt) + _gaussian(x, z, -cx, cz, sx, sz, -tilt))
    for cx, cz, sx, sz, tilt, height in CENTRAL:
        face += height * _gaussian(x, z, cx, cz, sx, sz, tilt)
    ears = sum(height * _gaussian(y, z, cy, cz, sy, sz, tilt) for cy, cz, sy, sz, tilt, height in EARS)
    return _smoothstep((0.1 - u[:, 1]) / 0.5) * face + _smoothstep((np.abs(u[:, 0]) - 0.6) / 0.25) * ears


def _radius(u: np.ndarray) -> np.ndarray:
    """Distance from CENTRE to the skin along unit directions u (N, 3)."""
    bare = _bare_radius(u)
    return bare + _relief(CENTRE + bare[:, None] * u, u)


def _skin(u: np.ndarray) -> np.ndarray:
    """Skin points along unit directions u (N, 3)."""
    return CENTRE + _radius(u)[:, None] * u


def procedural_head(subdivisions: int = DEFAULT_SUBDIVISIONS) -> trimesh.Trimesh:
    """A closed, outward-wound head of 20 subdivisions^2 triangles (67,280 by default, edges ~2 mm),
    chin at z ~ -0.12 m, crown at z ~ +0.11 m, facing -y."""
    u, faces = geodesic_sphere(subdivisions)
    return trimesh.Trimesh(_skin(_gather_toward_nose(u)), faces, process=False)


def _directions_at(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Front directions whose skin points are seen at (x, z) from the front (fixed-point iteration)."""
    u = np.stack([x - CENTRE[0], np.full_like(x, -0.09), z - CENTRE[2]], axis=1)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    for _ in range(60):
        r = _radius(u)
        sx, sz = (x - CENTRE[0]) / r, (z - CENTRE[2]) / r
        u = np.stack([sx, -np.sqrt(1.0 - sx * sx - sz * sz), sz], axis=1)
    return u


def _skin_normals(u: np.ndarray, step: float = 1e-5) -> np.ndarray:
    """Outward unit normals of the skin at directions u, from central differences of the skin."""
    a = np.cross(u, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = np.cross(u, a)

    def at(t: np.ndarray) -> np.ndarray:
        return _skin(t / np.linalg.norm(t, axis=1, keepdims=True))

    n = np.cross(at(u + step * a) - at(u - step * a), at(u + step * b) - at(u - step * b))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n * np.sign((n * u).sum(axis=1, keepdims=True))


def _landmark_directions() -> dict[str, np.ndarray]:
    names = list(LANDMARKS)
    x, z = np.array([LANDMARKS[k] for k in names]).T
    directions = dict(zip(names, _directions_at(x, z)))
    midline = _directions_at(np.zeros(601), np.linspace(SUBNASALE_Z - 0.01, NASION_Z, 601))
    directions["nose_tip"] = midline[np.argmin(_skin(midline)[:, 1])]  # the furthest toward -y
    return directions


def _on_mesh(mesh: trimesh.Trimesh, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the ray from CENTRE along u meets the mesh, and that triangle's outward normal."""
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)] - CENTRE
    e1, e2, s = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], -tri[:, 0]  # Moller-Trumbore
    p, q = np.cross(u, e2), np.cross(s, e1)
    det = (e1 * p).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        bu, bv, t = (s * p).sum(axis=1) / det, (q @ u) / det, (q * e2).sum(axis=1) / det
    hit = np.flatnonzero((bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (t > 0))
    f = hit[np.argmin(t[hit])]
    return CENTRE + t[f] * u, np.asarray(mesh.face_normals[f])


def head_landmarks(mesh: trimesh.Trimesh | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Named skin points (m) with outward unit normals: left/right_eye_inner (the inner eye corners,
    where tears start), nose_tip, chin, left/right_cheek. On the exact skin, or, given a procedural_head
    mesh, where the same rays from CENTRE meet its triangles (normal: that triangle's)."""
    directions = _landmark_directions()
    if mesh is None:
        u = np.array(list(directions.values()))
        return {name: (p, n) for name, p, n in zip(directions, _skin(u), _skin_normals(u))}
    return {name: _on_mesh(mesh, u) for name, u in directions.items()}


def _draw(ax: Axes, mesh: trimesh.Trimesh, turn_degrees: float) -> None:
    """The head turned by turn_degrees about z, seen from -y: smooth-shaded, far triangles first."""
    from matplotlib.colors import LinearSegmentedColormap

    a = np.radians(turn_degrees)
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    points, normals = np.asarray(mesh.vertices) @ rot.T, np.asarray(mesh.vertex_normals) @ rot.T
    faces = np.asarray(mesh.faces)[(np.asarray(mesh.face_normals) @ rot.T)[:, 1] < 0]
    faces = faces[np.argsort(-points[faces, 1].mean(axis=1))]
    light = np.array([-0.5, -0.6, 0.62]) / np.linalg.norm([-0.5, -0.6, 0.62])
    half = (light + [0.0, -1.0, 0.0]) / np.linalg.norm(light + [0.0, -1.0, 0.0])
    tone = 0.2 + 0.65 * np.clip(normals @ light, 0.0, 1.0) + 0.2 * np.clip(normals @ half, 0.0, 1.0) ** 40
    skin_tones = LinearSegmentedColormap.from_list("skin", [(0.14, 0.10, 0.09), (0.93, 0.74, 0.62), (1.0, 0.95, 0.9)])
    ax.tripcolor(points[:, 0], points[:, 2], faces, tone, cmap=skin_tones, vmin=0.0, vmax=1.0, shading="gouraud")
    ax.set_xlim(-0.13, 0.13)
    ax.set_ylim(-0.14, 0.13)
    ax.set_aspect("equal")
    ax.axis("off")


def render(mesh: trimesh.Trimesh, path: Path) -> None:
    """Front, three-quarter and profile views of the head, off-screen, to an image file
    (matplotlib: the render extra)."""
    from meniscus.extras import require

    require("render", "matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4))
    for ax, turn in zip(axes, (0.0, 35.0, 90.0)):
        _draw(ax, mesh, turn)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m meniscus.face", description="Render the procedural head.")
    parser.add_argument("image", type=Path, help="output picture (PNG)")
    parser.add_argument("--obj", action="store_true", help="also write the mesh next to it, as .obj")
    parser.add_argument("--subdivisions", type=int, default=DEFAULT_SUBDIVISIONS)
    args = parser.parse_args(argv)
    from meniscus.extras import MissingExtra

    mesh = procedural_head(args.subdivisions)
    try:
        render(mesh, args.image)
    except MissingExtra as exc:
        parser.exit(2, f"error: python -m meniscus.face: {exc}\n")
    if args.obj:
        mesh.export(args.image.with_suffix(".obj"))


if __name__ == "__main__":
    main()
