"""What the contact-angle measurement reads for a drop sagging under gravity (Young-Laplace).

The Fig. 2 sweep runs at gravity 0.3 m/s^2 (Bond number about 0.1): small, but enough that a
drop that does not wet at all (true angle 180 degrees) is flattened at the bottom, and the
spherical-cap fit of `meniscus contact-angle` (a sphere through the free surface above 1.5 h from
the wall) then reads far less than 180. This module takes that out of the measurement: it
integrates the axisymmetric Young-Laplace equation for a sessile drop of the sweep's volume,
sigma and gravity at a given true angle, places the particle centres half a spacing inside its
surface (the liquid of N particles fills N d0^3, so the centres' lowest layer, on the wall, is
d0/2 above the continuum drop's base) and fits the sphere as the measurement does. Inverting
that mapping turns the sweep's readings into true angles, which is what Young-Dupre predicts.
Run: .venv/bin/python -m validation.sessile_drop [gravity]   (default 0.3; prints both tables)
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from meniscus.analysis.contact_angle import fit_sphere
from meniscus.calibration import calibration
from meniscus.scene import COLOUR_SUPPORT
from validation.surface_energy import D0, adhesion_energy, same_sigma_cohesion, sigma

H = 2.4 * D0
RHO = 1000.0
SWELLING = 1.05  # the drop's volume over N d0^3 at colour support 0.625 (VALIDATION.md: the looser surface layer)
VOLUME = 2196 * D0**3 * SWELLING


def profile(apex_radius: float, capillary_length: float, angle: float) -> np.ndarray:
    """(r, depth below the apex, phi) along the drop's meridian from the apex to where the surface
    meets the wall at `angle` (radians): dphi/ds = 2/b + z/l_c^2 - sin(phi)/r, dr/ds = cos phi,
    dz/ds = sin phi (b the apex radius of curvature, l_c the capillary length)."""
    def slope(_, y):
        r, z, phi = y
        return [math.cos(phi), math.sin(phi),
                2.0 / apex_radius + z / capillary_length**2 - (math.sin(phi) / r if r > 1e-12 else 1.0 / apex_radius)]

    at_wall = lambda _, y: y[2] - angle  # noqa: E731
    at_wall.terminal = True
    sol = solve_ivp(slope, [0.0, 20.0 * apex_radius], [1e-12, 0.0, 0.0], events=at_wall,
                    max_step=apex_radius / 200.0, rtol=1e-9, atol=1e-12)
    return sol.y


def drop_shape(angle_degrees: float, gravity: float, surface_tension: float, volume: float = VOLUME) -> np.ndarray:
    """(r, height above the wall, phi) of the sessile drop of this volume and true angle."""
    capillary_length = math.sqrt(surface_tension / (RHO * gravity))
    angle = math.radians(angle_degrees)

    def volume_of(b: float) -> float:
        r, z, _ = profile(b, capillary_length, angle)
        return float(np.trapezoid(np.pi * r**2, z))

    ball = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    b = brentq(lambda b: volume_of(b) - volume, 0.3 * ball, 8.0 * ball)
    r, z, phi = profile(b, capillary_length, angle)
    return np.stack([r, z[-1] - z, phi])


def reading(angle_degrees: float, gravity: float, surface_tension: float, inset: float = 0.5 * D0) -> float | None:
    """The spherical-cap angle the measurement reads for a drop of this true angle (None: too flat
    for a cap above the excluded band)."""
    r, height, phi = drop_shape(angle_degrees, gravity, surface_tension)
    r_c = r - inset * np.sin(phi)  # the outward normal of the meridian is (sin phi, cos phi)
    z_c = height - inset * np.cos(phi) - 0.5 * D0  # above the wall the centres' lowest layer rests on
    kept = z_c > 1.5 * H
    if kept.sum() < 5:
        return None
    turn = np.linspace(0.0, 2.0 * np.pi, 36, endpoint=False)
    points = np.concatenate([np.column_stack([r_c[kept] * np.cos(t), r_c[kept] * np.sin(t), z_c[kept]]) for t in turn])
    centre, radius = fit_sphere(points)
    return math.degrees(math.acos(float(np.clip(-centre[2] / radius, -1.0, 1.0))))


def main(gravity: float = 0.3, colour_support: float = COLOUR_SUPPORT) -> dict:
    cohesion = same_sigma_cohesion(colour_support)
    st = sigma(cohesion, colour_support)
    true = np.arange(20.0, 180.1, 5.0)
    read = np.array([reading(t, gravity, st) or np.nan for t in true])
    ratios, angles, _ = calibration(colour_support)  # the shipped table's settled, falling part
    rows = []
    per_ratio = adhesion_energy(cohesion, colour_support)  # W_adh at kappa_s/kappa_f = 1
    ok = np.isfinite(read)
    for ratio, measured in zip(ratios.tolist(), angles.tolist()):
        young_dupre = math.degrees(math.acos(max(-1.0, min(1.0, ratio * per_ratio / st - 1.0))))
        corrected = float(np.interp(measured, read[ok], true[ok])) if read[ok].min() <= measured <= read[ok].max() else None
        rows.append({"ratio": ratio, "measured": measured, "true_from_measured": corrected, "young_dupre": young_dupre})
    return {"gravity": gravity, "sigma": st, "volume_d0_cubed": VOLUME / D0**3,
            "reading_of_true_angle": {f"{t:g}": (None if np.isnan(v) else round(float(v), 1)) for t, v in zip(true, read)},
            "sweep": rows}


if __name__ == "__main__":
    result = main(float(sys.argv[1]) if len(sys.argv) > 1 else 0.3)
    print(json.dumps(result["reading_of_true_angle"]))
    fmt = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    print("| kappa_s/kappa_f | measured (cap fit) | true angle from it | Young-Dupre |\n|---|---|---|---|")
    for row in result["sweep"]:
        print(f"| {row['ratio']:.3g} | {row['measured']:.1f} | {fmt(row['true_from_measured'])} | {row['young_dupre']:.1f} |")
