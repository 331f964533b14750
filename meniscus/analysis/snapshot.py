"""A quick picture of a run's last frame: side and top views of the particles with the solids.

Usage: python -m meniscus.analysis.snapshot OUT_DIR IMAGE.png
(Reconstructed-surface renders belong to `meniscus render`; this is the dependency-light view.)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import trimesh

from meniscus.extras import MissingExtra, require
from meniscus.io.ply import read_particles


def snapshot(run_dir: Path, image: Path) -> None:
    """Raises meniscus.extras.MissingExtra without matplotlib (the render extra)."""
    require("render", "matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = sorted((run_dir / "particles").glob("*.ply"))
    if not frames:
        raise SystemExit(f"error: {run_dir}: no particle frames")
    p = read_particles(frames[-1])
    x, y, z = p["x"], p["y"], p["z"]
    speed = np.sqrt(p["vx"] ** 2 + p["vy"] ** 2 + p["vz"] ** 2)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), dpi=120)
    for ax, (u, v, label) in zip(axes, ((x, z, ("x [m]", "z [m]")), (x, y, ("x [m]", "y [m]")))):
        for solid in sorted((run_dir / "solids").glob("*.ply")):
            mesh = trimesh.load(solid, process=False)
            vert = np.asarray(mesh.vertices)
            k = (0, 2) if label[1] == "z [m]" else (0, 1)
            for tri in np.asarray(mesh.faces):
                loop = vert[np.append(tri, tri[0])]
                ax.plot(loop[:, k[0]], loop[:, k[1]], color="0.6", lw=0.6)
        order = np.argsort(y if label[1] == "z [m]" else z)
        sc = ax.scatter(u[order], v[order], c=speed[order], s=6, cmap="viridis", vmin=0.0)
        ax.set_xlabel(label[0])
        ax.set_ylabel(label[1])
        ax.set_aspect("equal")
        pad = 0.01
        ax.set_xlim(u.min() - pad, u.max() + pad)
        ax.set_ylim(v.min() - pad, v.max() + pad)
    fig.colorbar(sc, ax=axes, label="speed [m/s]", shrink=0.8)
    fig.suptitle(f"{run_dir.name}: frame {frames[-1].stem}, {len(x)} particles")
    image.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(image)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: python -m meniscus.analysis.snapshot OUT_DIR IMAGE.png")
    try:
        snapshot(Path(sys.argv[1]), Path(sys.argv[2]))
    except MissingExtra as exc:
        print(f"error: python -m meniscus.analysis.snapshot: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
