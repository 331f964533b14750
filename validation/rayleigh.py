"""A drop's l = 2 oscillation period against Rayleigh's omega^2 = 8 sigma / (rho R^3).

The 2196-particle drop, in zero gravity with cohesion 0.05, starts stretched (a volume-preserving
10% elongation along z) and at rest; the period is read from the zero crossings of the second
moment difference I_zz - (I_xx + I_yy)/2. sigma comes from validation/surface_energy.py.
Run: .venv/bin/python validation/rayleigh.py [frames]
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.surface_energy import sigma

COHESION = 0.05
STRETCH = 0.10


def main(frames: int = 60) -> dict:
    scene = Scene.load("scenes/droplet.toml", ['simulation.device="cpu"', "simulation.gravity=[0.0,0.0,0.0]",
                                               f"surface_tension.cohesion={COHESION}", "solid=[]"])
    sim = Simulation(scene)
    x = sim.positions()
    c = x.mean(axis=0)
    s = np.array([1 / math.sqrt(1 + STRETCH)] * 2 + [1 + STRETCH])
    sim.x.assign(((x - c) * s + c).astype(np.float32))
    signal, times = [], []
    for _ in range(frames):
        sim.advance(1)
        d = sim.positions() - sim.positions().mean(axis=0)
        signal.append(float((d[:, 2] ** 2).mean() - 0.5 * ((d[:, 0] ** 2).mean() + (d[:, 1] ** 2).mean())))
        times.append(sim.time)
    sig = np.array(signal) - np.mean(signal[len(signal) // 4:])
    crossings = [times[k] - sig[k] * (times[k + 1] - times[k]) / (sig[k + 1] - sig[k])
                 for k in range(len(sig) - 1) if sig[k] * sig[k + 1] < 0]
    period = 2 * float(np.mean(np.diff(crossings))) if len(crossings) >= 2 else float("nan")
    st = sigma(COHESION)
    radius = (3 * sim.count * scene.spacing**3 / (4 * math.pi)) ** (1 / 3)
    predicted = 2 * math.pi / math.sqrt(8 * st / (1000.0 * radius**3))
    return {"sigma": st, "radius": radius, "period_measured": period, "period_rayleigh": predicted,
            "ratio": period / predicted, "crossings": crossings}


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]) if len(sys.argv) > 1 else 60), indent=2))
