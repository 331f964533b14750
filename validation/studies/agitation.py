"""Is a settled drop's angle pinned? Shake it and see where it settles again.

The Fig. 2 drop (meniscus/scenes/droplet.toml in the set-up of validation.common: sigma 4.27 N/m,
gravity 0.3, one thread) settles for SETTLE frames; then every step adds to each
particle's velocity a random kick (normal, `amplitude` m/s per component), scaled down linearly to
zero over RAMP frames, and the drop is left QUIET frames more. A contact line held by the particle
arrangement (contact-angle hysteresis, VALIDATION.md "Advancing and receding") is shaken loose and
moves towards the equilibrium angle; one that was already there comes back. The angle is the
spherical-cap fit read through gravity (`meniscus contact-angle`'s true angle), averaged over the
last 20 frames before the kicks and the last 20 of the run.

Run: python -m validation.studies.agitation RATIO AMPLITUDE [PARTICLES [SEED [START]]]   (kappa_s/kappa_f,
m/s; default 2196 particles, the droplet's, about 1 min; 6000 take about 7; SEED of the kicks, 1;
START, for the 2196-particle drop, the index of its centre in validation.common's STARTS, 0)
Prints one JSON line: the angles before and after (cap reading, true angle) and every fifth frame's reading.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from meniscus.analysis.contact_angle import drop_angle, sessile_drop
from meniscus.scene import Scene
from meniscus.simulation import Simulation
from validation.common import STARTS, sweep_settings

SETTLE, RAMP, QUIET = 60, 30, 30  # frames
WINDOW = 20  # frames averaged
DROPLET, D0 = 2196, 0.005  # meniscus/scenes/droplet.toml's particles and spacing


def drop_settings(particles: int, start: int = 0) -> list[str]:
    """A drop of `particles` whose sphere starts with its bottom where the 2196-particle drop's is
    (that drop from validation.common's STARTS[start])."""
    if particles == DROPLET:
        return [f"fluid[0].center={STARTS[start]}"]
    if start != 0:
        raise ValueError("START is for the 2196-particle drop")
    rise = ((3 * particles / (4 * np.pi)) ** (1 / 3) - (3 * DROPLET / (4 * np.pi)) ** (1 / 3)) * D0
    return [f"fluid[0].particles={particles}", f"fluid[0].center=[0.0,0.0,{0.045 + rise:.4f}]"]


def agitated_drop(ratio: float, amplitude: float, particles: int = DROPLET, seed: int = 1, start: int = 0) -> dict:
    settings = [*sweep_settings(), 'simulation.device="cpu"', "simulation.threads=1", *drop_settings(particles, start)]
    cohesion = Scene.load("droplet", settings).cohesion  # the kappa_f of the sweep's sigma
    scene = Scene.load("droplet", [*settings, f"solid[0].adhesion={ratio * cohesion}"])
    sim = Simulation(scene)
    rng = np.random.default_rng(seed)
    readings: list[float | None] = []
    for frame in range(SETTLE + RAMP + QUIET):
        kick = amplitude * max(0.0, 1.0 - (frame - SETTLE) / RAMP) if frame >= SETTLE else 0.0
        for _ in range(sim.steps_per_frame):
            if kick > 0.0:
                v = sim.v[: sim.count].numpy()  # on the CPU a view of the live array
                v += rng.normal(0.0, kick, v.shape).astype(np.float32)
            sim.step()
        readings.append(drop_angle(sim.positions().astype(np.float64), 0.0, scene.spacing, scene.support).cap_degrees)
    drop = sessile_drop(scene, sim.count)

    def settled(window: list[float | None]) -> dict | None:
        caps = [a for a in window if a is not None]
        if len(caps) < len(window):  # no cap in some frame: the drop came apart
            return None
        mean = float(np.mean(caps))
        true = drop.true_angle(mean)
        return {"reading": round(mean, 1), "true": None if true is None else round(true, 1)}

    return {"ratio": ratio, "amplitude": amplitude, "particles": sim.count, "seed": seed, "start": start, "before": settled(readings[SETTLE - WINDOW:SETTLE]),
            "after": settled(readings[-WINDOW:]),
            "readings": [None if a is None else round(a, 1) for a in readings[::5]]}


if __name__ == "__main__":
    print(json.dumps(agitated_drop(float(sys.argv[1]), float(sys.argv[2]), *map(int, sys.argv[3:6]))))
