"""The README's docs/images/droplets_side_by_side.png: the droplet settled on planes of rising adhesion.

    python -m tools.wetting_picture OUT.png [--frames N]

The built-in droplet in the set-up of validation.common (sigma 4.27 N/m, gravity 0.3 m/s^2, one
thread per run, two runs at a time) settles for N frames (180 by default: a drop that does not wet
bounces on the plane for seconds) at each kappa_s/kappa_f of RATIOS. Each panel is a slice through
the drop's middle, titled with the ratio, the true angle it settled at (the cap fit over the last
third of the frames, read through gravity, as `meniscus contact-angle` does) and Young's angle on
the model's own interface energies, which `contact_angle` would ask for.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

RATIOS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25)


def settle(job: tuple[float, int]) -> dict:
    from meniscus.scene import Scene
    from validation.common import settled_angle, sweep_settings

    ratio, frames = job
    scene = Scene.load("droplet", sweep_settings())
    adhesion = ratio * scene.cohesion
    young = scene.interfaces.angle(adhesion * scene.surface_unit)
    r = settled_angle("droplet", [*sweep_settings(), f"solid[0].adhesion={adhesion}"], frames=frames)
    return {"ratio": ratio, "true": r["true"], "young": young, "positions": r["positions"]}


def draw(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(2.1 * len(rows), 2.4), dpi=130, sharey=True)
    for ax, row in zip(axes, rows):
        x = row["positions"]
        front = np.abs(x[:, 1] - np.median(x[:, 1])) < 0.006  # a slice through the middle
        ax.scatter(x[front, 0] - np.median(x[:, 0]), x[front, 2], s=4, c="tab:blue")
        ax.axhline(0.0, color="0.3", lw=1)
        ax.set_aspect("equal")
        ax.set_xlim(-0.08, 0.08)
        ax.set_ylim(-0.005, 0.1)
        ax.set_xticks([])
        ax.set_title(f"{row['ratio']:g}: {row['true']:.0f} deg (Young {row['young']:.0f})", fontsize=8)
    axes[0].set_ylabel("z [m]")
    fig.suptitle("kappa_s/kappa_f: the settled drop's true angle (Young's angle on the model's interface energies)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--frames", type=int, default=180)
    args = parser.parse_args()
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(settle, [(ratio, args.frames) for ratio in RATIOS]))
    for row in rows:
        print(f"kappa_s/kappa_f {row['ratio']:g}: true {row['true']:.1f} deg, Young {row['young']:.1f} deg")
    draw(rows, args.out)


if __name__ == "__main__":
    main()
