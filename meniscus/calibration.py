"""Contact angle in degrees -> adhesion kappa_s, from the measured droplet sweep.

Each colour support (`surface_tension.colour_support`) has its own table, as the kernel changes
the curve: meniscus/data/contact_angle_calibration_colour_C.json holds the contact angle of the
2196-particle droplet landed on a plane at gravity 0.3 m/s^2, against kappa_s / kappa_f at d0 =
0.005 m and the kappa_f of sigma = 4.268 N/m; regenerate it with `validation/fig2_sweep.py
--colour-support C`. Where the table gives `true_angle_degrees` (colour support 0.625) those are
used: the cap-fit readings read back through the Young-Laplace shape of the sagging drop
(meniscus.analysis.sessile), so a requested angle is the liquid's own, not what a sphere fit of
that drop shows. The angle falls monotonically with the ratio, so it is inverted by linear
interpolation. At other cohesions and spacings the ratio is kept (both terms scale alike): on 1 mm
particles at water's surface tension requests of 30-150 degrees land within 2.8 (VALIDATION.md). Where the 2196-particle drop is
only a few layers thick (at 0.625: below 45 degrees) the table holds a larger drop's angles
(`large_drop`), and a request there warns that a smaller drop ends flatter. A table measured with
the bulk term's resistance to expansion (`solver.expansion_stiffness`, needed above colour support
0.625) records its value, and holds only for scenes with that value.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"


def table_path(colour_support: float) -> Path:
    return DATA / f"contact_angle_calibration_colour_{colour_support:g}.json"


@lru_cache(maxsize=4)
def _table(colour_support: float) -> dict | None:
    """The table of this colour support as stored, read once; None when there is none."""
    path = table_path(colour_support)
    return json.loads(path.read_text()) if path.is_file() else None


@lru_cache(maxsize=4)
def calibration(colour_support: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(ratio, angle, floor): the strictly falling part of the table, and the angle below which
    requests are refused (the film at the table's end excepted)."""
    data = _table(colour_support)
    if data is None:
        known = ", ".join(sorted(p.stem.rsplit("_", 1)[1] for p in DATA.glob("contact_angle_calibration_colour_*.json")))
        raise ValueError(f"no contact-angle calibration for surface_tension.colour_support = {colour_support:g} "
                         f"(calibrated: {known}); give the solid's adhesion instead")
    ratio, angle, keep = _falling(data)
    return ratio[keep], angle[keep], float(data.get("floor_degrees", 0.0))


def _falling(data: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table's ratios and angles (true angles where given), and which points lie below every
    point before them (the first counts as falling): a point after a rise that is lower than the
    rise but not than the last falling point is left out too, so the kept angles fall strictly."""
    ratio = np.asarray(data["ratio"], float)
    angle = np.asarray(data.get("true_angle_degrees", data["angle_degrees"]), float)
    return ratio, angle, np.concatenate([[True], angle[1:] < np.minimum.accumulate(angle)[:-1]])


@lru_cache(maxsize=4)
def rising_stretches(colour_support: float) -> tuple[tuple[float, float], ...]:
    """(low, high) angles between the falling points on either side of a point that rose instead
    (left out by `calibration`), where they are more than STEEP_MIN_DEGREES apart: there the angle
    is not a function of the adhesion (at 1.1 a 6000-particle drop has ended at 15.5 and at 27
    degrees, between 25.9 at 1.05 and a film at 1.25), so requests in it are refused."""
    _, angle, falling = _falling(_table(colour_support))
    stretches = []
    for j in np.flatnonzero(~falling):
        before = angle[:j][falling[:j]][-1]
        after = angle[j + 1:][falling[j + 1:]]
        if len(after) and before - after[0] > STEEP_MIN_DEGREES:
            stretches.append((float(after[0]), float(before)))
    return tuple(stretches)


def large_drop(colour_support: float) -> tuple[int, float] | None:
    """(particles, degrees) when the table's flattest angles come from a larger drop than 2196
    particles: requests below `degrees` hold for drops about that large (a smaller drop is too few
    layers thick and ends flatter; VALIDATION.md)."""
    large = (_table(colour_support) or {}).get("large_drop")
    return (int(large["particles"]), float(large["below_degrees"])) if large else None


GAP_DEGREES = 30.0  # neighbouring table points further apart than this bracket a wetting transition
STEEP = 150.0  # degrees per unit of ln(kappa_s) (from zero adhesion: per unit of kappa_s/kappa_f), over
STEEP_MIN_DEGREES = 10.0  # more than STEEP_MIN_DEGREES: there a 1% change in adhesion moves the angle by
# more than a degree, and the angle depends on how the drop spread (measured: 60 -> 50 and 45 -> 56
# degrees between table points at 2.1-2.25), so such a stretch is refused like a jump; smaller steps
# are within the runs' own scatter. Relative, because near 180 degrees the angle is steep in the ratio
# itself (Young-Dupre) while a 1% change of a small kappa_s moves it by a fraction of a degree.


def steepness(a: float, b: float, ra: float, rb: float) -> float:
    """Degrees per unit of ln(kappa_s) between table points (ra, a) and (rb, b); per unit of the
    ratio itself from ra = 0, where the logarithm has no meaning."""
    return (a - b) / (math.log(rb / ra) if ra > 0.0 else rb - ra)


# Each table's floor_degrees: at colour support 0.5, 80 (a request below was measured far off: 70 ->
# 48.6 degrees at ratio 2.05, where the table says 66-74; the drop ends where its spreading stops).


def calibrated_expansion(colour_support: float) -> float:
    """The solver.expansion_stiffness (Pa) the table of this colour support was measured with."""
    return float((_table(colour_support) or {}).get("expansion_stiffness", 0.0))


def adhesion_for_angle(angle_degrees: float, cohesion: float, colour_support: float, expansion: float = 0.0) -> float:
    """kappa_s that gives `angle_degrees` with this kappa_f (and solver.expansion_stiffness); ValueError
    outside the calibrated range, inside a jump of the table (a wetting transition: no drop of that
    angle is stable), or for an expansion stiffness other than the table's."""
    ratio, angle, floor = calibration(colour_support)
    measured_with = calibrated_expansion(colour_support)
    if not math.isclose(expansion, measured_with, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"calibrated at colour support {colour_support:g} with solver.expansion_stiffness = "
                         f"{measured_with:g} only (got {expansion:g}); give the solid's adhesion instead")
    lo, hi = float(angle.min()), float(angle.max())
    if not lo <= angle_degrees <= hi:
        raise ValueError(f"expected a contact angle within the calibrated range {lo:.0f} to {hi:.0f} degrees")
    if float(angle.min()) * 2.0 < angle_degrees < floor:  # a film (the table's last points) stays allowed
        raise ValueError(f"no reliably stable drop between {2.0 * float(angle.min()):.0f} and {floor:.0f} "
                         "degrees (a wetting transition); choose an angle outside it or set 'adhesion' directly")
    for low, high in rising_stretches(colour_support):
        if low < angle_degrees < high:
            raise ValueError(f"no reliably stable drop between {low:.0f} and {high:.0f} degrees (a wetting "
                             "transition); choose an angle outside it or set 'adhesion' directly")
    for a, b, ra, rb in zip(angle[:-1], angle[1:], ratio[:-1], ratio[1:]):
        steep = a - b > STEEP_MIN_DEGREES and steepness(a, b, ra, rb) > STEEP
        if (a - b > GAP_DEGREES or steep) and b < angle_degrees < a:
            why = "the angle moves too fast with an adhesion near zero" if ra == 0.0 else "a wetting transition"
            raise ValueError(f"no reliably stable drop between {b:.0f} and {a:.0f} degrees ({why}); choose an "
                             "angle outside it or set 'adhesion' directly")
    return float(np.interp(angle_degrees, angle[::-1], ratio[::-1])) * cohesion
