"""Soak: the droplet scene left resting for 20,000 steps.

Checks what a long run must not do: drift (centre of mass, after the drop has settled), lose
particles (non-finite, under the plate or flung away), gain energy (kinetic + gravitational), or
grow in memory. One JSON line per sample on stdout, the verdict last.
Run: python -m validation.studies.soak [steps] [settle_steps]   (defaults 20000 and 2040)
     python -m validation.studies.soak --log FILE [settle_steps]  (the verdict of a saved run's lines)

Energy: the drop trades surface energy for potential energy as its shape relaxes, so kinetic +
gravitational energy is not conserved; what must not happen is motion being fed: the kinetic
energy and the largest speed must not grow from the first to the last quarter after settling.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from meniscus.scene import Scene
from meniscus.simulation import Simulation

SCENE = Path(__file__).resolve().parents[2] / "meniscus" / "scenes" / "droplet.toml"
SAMPLE_EVERY = 170  # steps (10 frames)


def resident_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def sample(sim: Simulation, step: int) -> dict:
    x, v = sim.positions(), sim.velocities()
    m = sim.model.particle_mass
    finite = np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1)
    com = x[finite].mean(axis=0)
    g = np.asarray(sim.scene.model.simulation.gravity)
    speed = np.linalg.norm(v, axis=1)
    far = np.linalg.norm(x - com, axis=1) > 10.0 * 0.04  # ten drop radii away from the drop
    return {
        "step": step, "time": sim.time, "com": com.tolist(),
        "kinetic": float(0.5 * m * np.sum(speed[finite] ** 2)),
        "potential": float(-m * np.sum(x[finite] @ g)),
        "max_speed": float(speed[finite].max()),
        "lost": int((~finite).sum() + (x[:, 2] < -sim.scene.spacing).sum() + far.sum()),
        "rss_mib": resident_mib(),
    }


def verdict(samples: list[dict], settle_step: int, d0: float) -> dict:
    rest = [s for s in samples if s["step"] >= settle_step]
    quarter = max(len(rest) // 4, 1)
    first, last = rest[:quarter], rest[-quarter:]
    com = np.array([s["com"] for s in rest])
    rss = np.array([s["rss_mib"] for s in rest])
    drift = float(np.linalg.norm(com - com[0], axis=1).max() / d0)
    kinetic = [float(np.mean([s["kinetic"] for s in part])) for part in (first, last)]
    speed = [max(s["max_speed"] for s in part) for part in (first, last)]
    return {
        "com_drift_d0": drift,
        "com_drift_ok": drift < 1.0,
        "com_height_change_d0": float((com[:, 2].max() - com[:, 2].min()) / d0),
        "particles_lost": max(s["lost"] for s in samples),
        "kinetic_mean_first_last_quarter_J": kinetic,
        "max_speed_first_last_quarter": speed,
        "energy_ok": kinetic[1] <= kinetic[0] and speed[1] <= speed[0],
        "rss_growth_mib": float(rss[-1] - rss[0]),
        "memory_ok": float(rss[-1] - rss[0]) < 20.0,
    }


def main(steps: int = 20000, settle_step: int = 2040) -> None:
    sim = Simulation(Scene.load(SCENE, ['simulation.device="cpu"']))
    samples = []
    t0 = time.perf_counter()
    for step in range(steps + 1):
        if step % SAMPLE_EVERY == 0:
            samples.append(sample(sim, step))
            print(json.dumps(samples[-1]), flush=True)
        if step < steps:
            sim.step()
    result = verdict(samples, settle_step, sim.scene.spacing)
    result.update({"steps": steps, "particles": sim.count, "wall_seconds": time.perf_counter() - t0,
                   "descent": sim.descent_report(), **sim.health()})
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--log"]:
        lines = [json.loads(line) for line in Path(sys.argv[2]).read_text().splitlines() if line.startswith('{"step"')]
        d0 = Scene.load(SCENE).spacing
        print(json.dumps(verdict(lines, int(sys.argv[3]) if len(sys.argv) > 3 else 2040, d0)))
    else:
        main(*(int(a) for a in sys.argv[1:3]))
