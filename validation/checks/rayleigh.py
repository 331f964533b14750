"""A drop's l = 2 oscillation period against Rayleigh's omega^2 = 8 sigma / (rho R^3): goal within 10%.

The 2196-particle drop of meniscus/scenes/droplet.toml settles in zero gravity for SETTLE frames, then gets the
l = 2 velocity field v = (u/R) (-x/2, -y/2, z) (divergence-free; u = KICK_FRACTION omega R, a few
percent of deformation), set through the public state()/restore() that checkpoints use. The period
is read from the zero crossings of the second-moment difference I_zz - (I_xx + I_yy)/2 about its
mean; fewer than two crossings give no period (NaN), which fails. sigma is the slab energies'
(validation.common.sigma). (A drop started stretched instead compresses the particle arrangement
across the stretch: its first swing is an elastic recoil, not the capillary mode.)

Known to fail at the defaults (issue 31: the particle arrangement keeps a shear stiffness, so the
drop swings once and creeps instead of ringing); `python -m validation.checks` reports it as a
known failure.

Run: python -m validation.checks.rayleigh [frames] [colour_support] [kick=F] [KEY=VALUE ...]   (about 10 s;
kick: u / (omega R), default KICK_FRACTION; KEY=VALUE as `meniscus run --set`, e.g.
fluid[0].particles=20000; another colour support takes the kappa_f of the same sigma)
"""

from __future__ import annotations

import math
import sys

import numpy as np

from meniscus.scene import COLOUR_SUPPORT, Scene
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict
from validation.common import same_sigma_cohesion, sigma

SETTLE = 30  # frames
KICK_FRACTION = 0.05
TOLERANCE = 0.10  # |measured / Rayleigh - 1|


def main(frames: int = 60, colour_support: float = COLOUR_SUPPORT, kick_fraction: float = KICK_FRACTION,
         settings: tuple[str, ...] = ()) -> None:
    verdict = Verdict("rayleigh")
    cohesion = same_sigma_cohesion(colour_support)
    scene = Scene.load("droplet", ['simulation.device="cpu"', "simulation.gravity=[0.0,0.0,0.0]",
                                               f"surface_tension.cohesion={cohesion}",
                                               f"surface_tension.colour_support={colour_support}", "solid=[]",
                                               *settings])
    sim = Simulation(scene)
    st = sigma(cohesion, colour_support, scene.model.solver.expansion_stiffness)
    radius = (3 * sim.count * scene.spacing**3 / (4 * math.pi)) ** (1 / 3)
    rho0 = scene.model.simulation.rest_density
    omega = math.sqrt(8 * st / (rho0 * radius**3))
    sim.advance(SETTLE)
    settled = interior_density(sim, rho0)
    d = sim.positions() - sim.positions().mean(axis=0)
    kick = kick_fraction * omega * d * np.array([-0.5, -0.5, 1.0])
    state = sim.state()
    state["v"] = (state["v"] + kick).astype(np.float32)
    sim.restore(state)
    signal, times = [], []
    for _ in range(frames):
        sim.advance(1)
        d = sim.positions() - sim.positions().mean(axis=0)
        signal.append(float((d[:, 2] ** 2).mean() - 0.5 * ((d[:, 0] ** 2).mean() + (d[:, 1] ** 2).mean())))
        times.append(sim.time)
    sig = np.array(signal) - np.mean(signal)
    crossings = [times[k] - sig[k] * (times[k + 1] - times[k]) / (sig[k + 1] - sig[k])
                 for k in range(len(sig) - 1) if sig[k] * sig[k + 1] < 0]
    period = 2 * float(np.mean(np.diff(crossings))) if len(crossings) >= 2 else float("nan")
    predicted = 2 * math.pi / omega
    print(f"  rayleigh: {sim.count} particles, R {radius:.4f} m, sigma {st:.3f} N/m: period {period:.3f} s "
          f"against Rayleigh's {predicted:.3f} s, {len(crossings)} zero crossings", flush=True)
    verdict.expect("|measured period / Rayleigh's - 1|", abs(period / predicted - 1), at_most=TOLERANCE, digits=2)
    verdict.details = {"sigma": st, "radius": radius, "period_measured": period, "period_rayleigh": predicted,
                       "ratio": period / predicted, "interior_density": [settled, interior_density(sim, rho0)],
                       "crossings": crossings, "signal": signal[::3], "settings": list(settings)}
    verdict.finish()


def interior_density(sim: Simulation, rho0: float) -> float:
    """Median rho / rho0 of the 30% of particles nearest the centroid (the free drop's interior)."""
    d = np.linalg.norm(sim.positions() - sim.positions().mean(axis=0), axis=1)
    inner = d <= np.quantile(d, 0.3)
    return float(np.median(sim.densities()[inner]) / rho0)


if __name__ == "__main__":
    kick = [float(a.split("=", 1)[1]) for a in sys.argv[1:] if a.startswith("kick=")]
    settings = tuple(a for a in sys.argv[1:] if "=" in a and not a.startswith("kick="))
    args = [a for a in sys.argv[1:] if "=" not in a]
    main(int(args[0]) if args else 60, float(args[1]) if len(args) > 1 else COLOUR_SUPPORT,
         kick[0] if kick else KICK_FRACTION, settings)
