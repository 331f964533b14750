"""Where the camera stands: given in [render], or placed to frame the solids and the fluid of every frame."""

from __future__ import annotations

import math

import numpy as np

VIEW = np.array([0.0, -1.0, 0.42])  # from -y and a little above: the side of the drop and its footprint
MARGIN = 1.08  # room around the subject


def _axes(forward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.array([1.0, 0.0, 0.0])
    return right, np.cross(right, forward)


def _fit(corners: np.ndarray, axes: tuple[np.ndarray, ...], tans: tuple[float, float]) -> tuple[float, np.ndarray]:
    """Distance back from the origin that holds every corner, and the shift (right, up) that centres them."""
    right, up, forward = axes
    z = corners @ forward
    distance = max(float(np.max(np.abs(corners @ a) / t - z)) for a, t in zip((right, up), tans))
    distance = MARGIN * max(distance, 1e-3)
    shift = [0.5 * (np.max(s) + np.min(s)) * distance for s in ((corners @ a) / (distance + z) for a in (right, up))]
    return distance, shift[0] * right + shift[1] * up


def frame_box(lower: np.ndarray, upper: np.ndarray, target: np.ndarray | None, fov: float,
              aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and target that keep every corner of the box in view (fov horizontal, degrees).

    With no target given, the view is also centred on the box as it appears, not on its centre:
    a flat floor seen from above fills the picture instead of sitting low in it."""
    forward = -VIEW / np.linalg.norm(VIEW)
    axes = (*_axes(forward), forward)
    tans = (math.tan(math.radians(0.5 * fov)), math.tan(math.radians(0.5 * fov)) / aspect)
    centre = 0.5 * (lower + upper) if target is None else np.asarray(target, dtype=np.float64)
    box = np.array([[(lower, upper)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
    distance, shift = _fit(box - centre, axes, tans)
    if target is None:
        centre = centre + shift
        distance, _ = _fit(box - centre, axes, tans)
    return centre - distance * forward, centre
