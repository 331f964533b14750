"""Binary little-endian PLY: particle frames (x y z vx vy vz density) and triangle meshes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from meniscus.io.files import write_atomically

PARTICLE_FIELDS = ("x", "y", "z", "vx", "vy", "vz", "density")


def particles_bytes(positions: np.ndarray, velocities: np.ndarray, density: np.ndarray) -> bytes:
    n = len(positions)
    header = "ply\nformat binary_little_endian 1.0\n"
    header += f"element vertex {n}\n" + "".join(f"property float {f}\n" for f in PARTICLE_FIELDS)
    header += "end_header\n"
    body = np.empty((n, len(PARTICLE_FIELDS)), dtype="<f4")
    body[:, 0:3] = positions
    body[:, 3:6] = velocities
    body[:, 6] = density
    return header.encode("ascii") + body.tobytes()


def write_particles(path: str | Path, positions: np.ndarray, velocities: np.ndarray, density: np.ndarray) -> None:
    write_atomically(path, particles_bytes(positions, velocities, density))


def write_mesh(path: str | Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    face_rec = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face_rec["n"] = 3
    face_rec["i"] = faces
    payload = header.encode("ascii") + np.asarray(vertices, dtype="<f4").tobytes() + face_rec.tobytes()
    write_atomically(path, payload)


def read_particles(path: str | Path) -> dict[str, np.ndarray]:
    """Read a particle frame written by `write_particles` (any float vertex properties)."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in lines:
        raise ValueError(f"{path}: not a binary little-endian PLY")
    n = next(int(line.split()[2]) for line in lines if line.startswith("element vertex"))
    names = [line.split()[2] for line in lines if line.startswith("property float")]
    arr = np.frombuffer(data[end:], dtype="<f4", count=n * len(names)).reshape(n, len(names))
    return {name: arr[:, k] for k, name in enumerate(names)}
