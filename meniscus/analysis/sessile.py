"""A resting drop's true contact angle from its cap-fit reading, corrected for gravity.

Under gravity a drop sags: its top flattens and its base widens, so the sphere that
meniscus.analysis.contact_angle fits through its free surface (above 1.5 h from the wall) meets
the wall at a smaller angle than the liquid does. At the Fig. 2 sweep's gravity (0.3 m/s^2,
Bond number 0.12) a drop that does not wet at all reads 144.5 degrees. The correction: the
axisymmetric Young-Laplace profile of a sessile drop with the run's volume, sigma, density and
gravity (Bashforth-Adams form), the particle centres placed half a spacing inside its surface
(the liquid of N particles fills N d0^3, so the centres' lowest layer, on the wall, is d0/2 above
the continuum drop's base), the same sphere fit; the true angle is the one whose fit reads the
measured value (found by bisection; the reading grows with the true angle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from meniscus.analysis.contact_angle import fit_sphere

SMALLEST = 35.0  # degrees: above it the 2196-particle drop of the sweep always shows a cap to fit
FLATTEST = 20.0  # degrees: no correction is looked for below it


@dataclass(frozen=True)
class SessileDrop:
    """What the correction needs to know about the drop and the measurement."""

    volume: float  # m^3
    surface_tension: float  # N/m
    density: float  # kg/m^3
    gravity: float  # m/s^2, towards the wall
    spacing: float  # d0, m
    exclude: float  # the band above the wall left out of the fit, m (1.5 h)

    def profile(self, apex_radius: float, angle: float) -> np.ndarray:
        """(r, depth below the apex, phi) along the meridian from the apex to where it meets the wall
        at `angle` (radians): dphi/ds = 2/b + z/l_c^2 - sin(phi)/r, dr/ds = cos phi, dz/ds = sin phi."""
        inv_lc2 = self.density * self.gravity / self.surface_tension

        def slope(_, y):
            r, z, phi = y
            return [math.cos(phi), math.sin(phi),
                    2.0 / apex_radius + z * inv_lc2 - (math.sin(phi) / r if r > 1e-12 else 1.0 / apex_radius)]

        at_wall = lambda _, y: y[2] - angle  # noqa: E731
        at_wall.terminal = True
        return solve_ivp(slope, [0.0, 20.0 * apex_radius], [1e-12, 0.0, 0.0], events=at_wall,
                         max_step=apex_radius / 100.0, rtol=1e-8, atol=1e-12).y

    def shape(self, angle_degrees: float) -> np.ndarray:
        """(r, height above the wall, phi) of the drop of this volume and true angle."""
        angle = math.radians(angle_degrees)

        def volume_of(b: float) -> float:
            r, z, _ = self.profile(b, angle)
            return float(np.trapezoid(np.pi * r**2, z))

        ball = (3.0 * self.volume / (4.0 * math.pi)) ** (1.0 / 3.0)
        b = brentq(lambda b: volume_of(b) - self.volume, 0.3 * ball, 20.0 * ball, xtol=1e-4 * ball)
        r, z, phi = self.profile(b, angle)
        return np.stack([r, z[-1] - z, phi])

    def reading(self, angle_degrees: float) -> float | None:
        """The angle the cap fit reads for a drop of this true angle (None: no cap above the band)."""
        r, height, phi = self.shape(angle_degrees)
        inset = 0.5 * self.spacing
        r_c = r - inset * np.sin(phi)  # the meridian's outward normal is (sin phi, cos phi)
        z_c = height - inset * np.cos(phi) - 0.5 * self.spacing
        kept = z_c > self.exclude
        if kept.sum() < 5:
            return None
        turn = np.linspace(0.0, 2.0 * np.pi, 36, endpoint=False)
        points = np.concatenate([np.column_stack([r_c[kept] * np.cos(t), r_c[kept] * np.sin(t), z_c[kept]])
                                 for t in turn])
        centre, radius = fit_sphere(points)
        return math.degrees(math.acos(float(np.clip(-centre[2] / radius, -1.0, 1.0))))

    def flattest_readable(self) -> float:
        """The smallest true angle (to 0.25 degree, from FLATTEST up) whose drop still shows a cap
        above the band: a larger drop stands higher at the same angle, so it can be read flatter."""
        lo, hi = FLATTEST, SMALLEST
        if self.reading(lo) is not None:
            return lo
        while hi - lo > 0.25:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.reading(mid) is None else (lo, mid)
        return hi

    def true_angle(self, measured_degrees: float) -> float | None:
        """The true angle whose drop reads `measured_degrees`; 180 when even a drop that does not wet
        reads less, None when it reads flatter than any drop of this size can be read (too flat to fit)."""
        if self.gravity <= 0.0:
            return measured_degrees
        top = self.reading(180.0)
        if measured_degrees >= top:
            return 180.0
        low = self.reading(SMALLEST)
        if low is not None and measured_degrees >= low:
            return brentq(lambda t: self.reading(t) - measured_degrees, SMALLEST, 180.0, xtol=0.05)
        flattest = self.flattest_readable()
        low = self.reading(flattest) if flattest < SMALLEST else None
        if low is None or measured_degrees < low:
            return None
        return brentq(lambda t: self.reading(t) - measured_degrees, flattest, SMALLEST, xtol=0.05)
