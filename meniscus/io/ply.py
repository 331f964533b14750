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


def mesh_bytes(vertices: np.ndarray, faces: np.ndarray, vertex_fields: dict[str, np.ndarray] | None = None) -> bytes:
    """A triangle mesh; `vertex_fields` are extra float32 per-vertex properties (e.g. wetness)."""
    fields = vertex_fields or {}
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(vertices)}\n"
        + "".join(f"property float {name}\n" for name in ("x", "y", "z", *fields))
        + f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    verts = np.empty((len(vertices), 3 + len(fields)), dtype="<f4")
    verts[:, :3] = vertices
    for k, values in enumerate(fields.values()):
        verts[:, 3 + k] = values
    face_rec = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face_rec["n"] = 3
    face_rec["i"] = faces
    return header.encode("ascii") + verts.tobytes() + face_rec.tobytes()


def write_mesh(path: str | Path, vertices: np.ndarray, faces: np.ndarray,
               vertex_fields: dict[str, np.ndarray] | None = None) -> None:
    write_atomically(path, mesh_bytes(vertices, faces, vertex_fields))


def _header(data: bytes, path: str | Path) -> tuple[list[str], int]:
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in lines:
        raise ValueError(f"{path}: not a binary little-endian PLY")
    return lines, end


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Read a mesh written by `write_mesh`: vertices (V, 3), faces (F, 3) and the extra vertex fields."""
    data = Path(path).read_bytes()
    lines, end = _header(data, path)
    nv = next(int(line.split()[2]) for line in lines if line.startswith("element vertex"))
    nf = next(int(line.split()[2]) for line in lines if line.startswith("element face"))
    names = [line.split()[2] for line in lines if line.startswith("property float")]
    verts = np.frombuffer(data, dtype="<f4", count=nv * len(names), offset=end).reshape(nv, len(names))
    rec = np.frombuffer(data, dtype=[("n", "u1"), ("i", "<i4", (3,))], count=nf, offset=end + verts.nbytes)
    fields = {name: verts[:, 3 + k].copy() for k, name in enumerate(names[3:])}
    return verts[:, :3].copy(), rec["i"].astype(np.int64), fields


def columns(data: dict[str, np.ndarray], names: tuple[str, str, str] = ("x", "y", "z")) -> np.ndarray:
    """Three per-particle properties of a frame as one (N, 3) array (positions, or vx vy vz)."""
    return np.column_stack([data[name] for name in names])


def read_positions(path: str | Path) -> np.ndarray:
    """The (N, 3) positions of a particle frame."""
    return columns(read_particles(path))


def read_particles(path: str | Path) -> dict[str, np.ndarray]:
    """Read a particle frame written by `write_particles` (any float vertex properties)."""
    data = Path(path).read_bytes()
    lines, end = _header(data, path)
    n = next(int(line.split()[2]) for line in lines if line.startswith("element vertex"))
    names = [line.split()[2] for line in lines if line.startswith("property float")]
    arr = np.frombuffer(data[end:], dtype="<f4", count=n * len(names)).reshape(n, len(names))
    return {name: arr[:, k] for k, name in enumerate(names)}
