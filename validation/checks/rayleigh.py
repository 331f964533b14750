"""A drop's l = 2 oscillation period against Rayleigh's omega^2 = 8 sigma / (rho R^3): within 10%.

A free drop of the scene's liquid (sigma 4.27 N/m, d0 5 mm) at two sizes (SIZES particles) settles
in zero gravity for SETTLE frames, then gets the l = 2 velocity field v = (u/R) (-x/2, -y/2, z)
(divergence-free; u = KICK_FRACTION omega R, a few percent of deformation), set through the public
state()/restore() that checkpoints use. The period is read from the zero crossings of the
second-moment difference I_zz - (I_xx + I_yy)/2 about its mean; fewer than two crossings give no
period (NaN), which fails. sigma is the scene's, the value a user asks for.

Also reported, not asserted: the amplitude's decay rate (a line through the log of the successive
extrema) beside Lamb's viscous rate (l - 1)(2l + 1) nu / R^2 = 5 nu / R^2 for the kinematic viscosity
that the XSPH smoothing amounts to, nu = c M2 / (6 dt) (c the XSPH factor, M2 = int r^2 W dV the
kernel's second moment, dt the step: the smoothing is a velocity Laplacian of that weight per step).
Run: python -m validation.checks.rayleigh [--quick]   (about 6 min on 2 cores; --quick: the small drop)
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy.integrate import quad

from meniscus.kernels import spline_w_numpy
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.checks.verdict import Verdict

SIZES = (2196, 17000)
SETTLE = 30  # frames
FRAMES = 60
KICK_FRACTION = 0.05
TOLERANCE = 0.10  # |measured / Rayleigh - 1|


def xsph_viscosity(scene: Scene) -> float:
    """nu (m^2/s) of the XSPH smoothing at the scene's longest step."""
    h = scene.support
    w = lambda r: 8.0 / (math.pi * h**3) * float(spline_w_numpy(np.array(r / h)))  # noqa: E731
    second_moment = quad(lambda r: 4 * math.pi * r**4 * w(r), 0.0, h)[0]
    return scene.model.solver.viscosity * second_moment / (6.0 * scene.model.simulation.time_step)


def ring(particles: int) -> dict:
    scene = Scene.load("droplet", ['simulation.device="cpu"', "simulation.threads=1", "simulation.gravity=[0.0,0.0,0.0]",
                                   "solid=[]", f"fluid[0].particles={particles}"])
    sim = Simulation(scene)
    radius = (3 * sim.count * scene.spacing**3 / (4 * math.pi)) ** (1 / 3)
    rho0 = scene.model.simulation.rest_density
    omega = math.sqrt(8 * scene.sigma / (rho0 * radius**3))
    sim.advance(SETTLE)
    d = sim.positions() - sim.positions().mean(axis=0)
    state = sim.state()
    state["v"] = (state["v"] + KICK_FRACTION * omega * d * np.array([-0.5, -0.5, 1.0])).astype(np.float32)
    sim.restore(state)
    signal, times = [], []
    for _ in range(FRAMES):
        sim.advance(1)
        d = sim.positions() - sim.positions().mean(axis=0)
        signal.append(float((d[:, 2] ** 2).mean() - 0.5 * ((d[:, 0] ** 2).mean() + (d[:, 1] ** 2).mean())))
        times.append(sim.time)
    sig, t = np.array(signal) - np.mean(signal), np.array(times)
    crossings = [t[k] - sig[k] * (t[k + 1] - t[k]) / (sig[k + 1] - sig[k]) for k in range(len(sig) - 1) if sig[k] * sig[k + 1] < 0]
    period = 2 * float(np.mean(np.diff(crossings))) if len(crossings) >= 2 else float("nan")
    peaks = [k for k in range(1, len(sig) - 1) if abs(sig[k]) >= abs(sig[k - 1]) and abs(sig[k]) >= abs(sig[k + 1])]
    decay = float(-np.polyfit(t[peaks], np.log(np.abs(sig[peaks])), 1)[0]) if len(peaks) >= 2 else float("nan")
    return {"particles": sim.count, "radius": radius, "sigma": scene.sigma, "period": period,
            "rayleigh": 2 * math.pi / omega, "crossings": len(crossings), "decay_rate": decay,
            "lamb_rate": 5.0 * xsph_viscosity(scene) / radius**2, "nu_xsph": xsph_viscosity(scene)}


def main(quick: bool = False) -> None:
    verdict = Verdict("rayleigh")
    sizes = SIZES[:1] if quick else SIZES
    with ProcessPoolExecutor(len(sizes)) as pool:
        runs = list(pool.map(ring, sizes))
    for r in runs:
        print(f"  rayleigh: {r['particles']} particles, R {r['radius']:.4f} m, sigma {r['sigma']:.3f} N/m: period "
              f"{r['period']:.3f} s against Rayleigh's {r['rayleigh']:.3f} s ({r['crossings']} zero crossings); decay "
              f"{r['decay_rate']:.2f}/s against Lamb's {r['lamb_rate']:.2f}/s for the XSPH nu {r['nu_xsph']:.2e} m^2/s",
              flush=True)
        verdict.expect(f"{r['particles']} particles: |measured period / Rayleigh's - 1|", abs(r["period"] / r["rayleigh"] - 1),
                       at_most=TOLERANCE, digits=3)
    verdict.details = {"runs": runs}
    verdict.finish()


if __name__ == "__main__":
    main("--quick" in sys.argv[1:])
