"""ParaView files: one .vtp (VTK XML PolyData) per frame, and .pvd collections that carry the times.

DIR/vtk/particles_NNNNN.vtp: vertex cells with point arrays `velocity` (m/s) and `density`;
DIR/vtk/particles.pvd: the series with each frame's time in seconds. DIR/vtk/solids/NAME.vtp for
a static solid; for one written per frame, DIR/vtk/solids/NAME/NNNNN.vtp (with its per-vertex
fields, e.g. `wetness`) and DIR/vtk/solids/NAME.pvd. On request, the reconstructed liquid surface
as DIR/vtk/surface_NNNNN.vtp and DIR/vtk/surface.pvd. Opening a .pvd in ParaView plays it with the
run's own times.

The files are written here, with numpy only, in VTK's XML format (version 1.0, little-endian,
raw appended binary data after UInt64 byte counts), so that the export needs no vtk package;
the tests read them back with vtk's own readers, as ParaView does.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from meniscus.io.files import write_atomically
from meniscus.io.ply import columns, read_mesh, read_particles
from meniscus.io.run_folder import RunFolder, SolidFiles

# VTK XML type names of the numpy types written (little-endian, as the file's byte_order says)
_TYPE_NAMES = {np.dtype("<f4"): "Float32", np.dtype("<i8"): "Int64"}


class _Appended:
    """The AppendedData section of a VTK XML file, encoding="raw": each array's bytes after a UInt64
    count of them (header_type="UInt64"), one after the other; a DataArray's `offset` is where its
    count starts, from the byte after the section's leading underscore."""

    def __init__(self) -> None:
        self.blocks: list[bytes] = []
        self.size = 0

    def array(self, values: np.ndarray, dtype: str, name: str | None = None, components: int | None = None) -> str:
        """Append `values` as `dtype` and return the DataArray element that points at them."""
        data = np.ascontiguousarray(values, dtype=dtype)
        count = components if components is not None else (1 if data.ndim == 1 else int(np.prod(data.shape[1:])))
        element = (f'<DataArray type="{_TYPE_NAMES[data.dtype]}"' + (f" Name={quoteattr(name)}" if name else "")
                   + f' NumberOfComponents="{count}" format="appended" offset="{self.size}"/>')
        block = np.uint64(data.nbytes).astype("<u8").tobytes() + data.tobytes()
        self.blocks.append(block)
        self.size += len(block)
        return element

    def section(self) -> bytes:
        return b'  <AppendedData encoding="raw">\n   _' + b"".join(self.blocks) + b"\n  </AppendedData>\n"


def _cells(appended: _Appended, connectivity: np.ndarray, size: int) -> str:
    """Cells of `size` points each (1: vertices, 3: triangles): their point indices, and where each ends."""
    offsets = np.arange(size, len(connectivity) + 1, size, dtype=np.int64)
    return (f'        {appended.array(connectivity, "<i8", "connectivity")}\n'
            f'        {appended.array(offsets, "<i8", "offsets")}\n')


def polydata_bytes(points: np.ndarray, fields: dict[str, np.ndarray], faces: np.ndarray | None = None,
                   scalars: str | None = None, vectors: str | None = None) -> bytes:
    """A .vtp file (VTK XML PolyData, version 1.0): float32 points and per-point `fields`, triangles
    when `faces` is given, else one vertex cell per point (what ParaView draws as points).
    `scalars` and `vectors` name the active arrays (what ParaView colours by, and Glyph's)."""
    points = np.asarray(points).reshape(-1, 3)
    appended = _Appended()
    active = "".join(f" {key}={quoteattr(name)}" for key, name in (("Scalars", scalars), ("Vectors", vectors)) if name)
    point_data = "".join(f"        {appended.array(values, '<f4', name)}\n" for name, values in fields.items())
    points_xml = f'        {appended.array(points, "<f4", "Points", 3)}\n'
    if faces is None:
        cells, verts, polys = "Verts", len(points), 0
        cell_xml = _cells(appended, np.arange(len(points), dtype=np.int64), 1)
    else:
        faces = np.asarray(faces).reshape(-1, 3)
        cells, verts, polys = "Polys", 0, len(faces)
        cell_xml = _cells(appended, faces.ravel(), 3)
    head = ('<?xml version="1.0"?>\n'
            '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n'
            "  <PolyData>\n"
            f'    <Piece NumberOfPoints="{len(points)}" NumberOfVerts="{verts}" NumberOfLines="0" '
            f'NumberOfStrips="0" NumberOfPolys="{polys}">\n'
            f"      <PointData{active}>\n{point_data}      </PointData>\n"
            f"      <Points>\n{points_xml}      </Points>\n"
            f"      <{cells}>\n{cell_xml}      </{cells}>\n"
            "    </Piece>\n"
            "  </PolyData>\n")
    return head.encode() + appended.section() + b"</VTKFile>\n"


def _write_vtp(path: Path, vtp: bytes) -> Path:
    """Written under a temporary name and renamed: a reader never sees half a frame."""
    write_atomically(path, vtp)
    return path


def write_pvd(path: Path, files: dict[float, Path]) -> Path:
    """A ParaView collection: one DataSet per time (seconds), file names relative to the .pvd."""
    names = {time: quoteattr(file.relative_to(path.parent).as_posix()) for time, file in files.items()}
    rows = "".join(f'    <DataSet timestep="{time!r}" part="0" file={name}/>\n' for time, name in names.items())
    head = '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
    write_atomically(path, f"{head}  <Collection>\n{rows}  </Collection>\n</VTKFile>\n")
    return path


def _clear(folder: Path, pattern: str) -> None:
    """Drop the series an older export left, so a shorter run leaves no stray frames behind."""
    for old in folder.glob(pattern):
        old.unlink()


def _particle_frame(path: Path) -> bytes:
    """Density is the active scalar (ParaView colours by it) and velocity the active vector (Glyph)."""
    data = read_particles(path)
    return polydata_bytes(columns(data), {"velocity": columns(data, ("vx", "vy", "vz")), "density": data["density"]},
                          scalars="density", vectors="velocity")


def _write_particles(run: RunFolder, out: Path) -> Path:
    _clear(out, "particles_*.vtp")
    files = {run.time(frame): _write_vtp(out / f"particles_{frame:05d}.vtp", _particle_frame(path))
             for frame, path in run.frames.items()}
    return write_pvd(out / "particles.pvd", files)


def _write_solid(run: RunFolder, solid: SolidFiles, out: Path) -> Path:
    """NAME.vtp when static; NAME/NNNNN.vtp and NAME.pvd when the run wrote per-frame files."""
    if not solid.frames:
        vertices, faces, fields = read_mesh(solid.mesh)
        return _write_vtp(out / f"{solid.name}.vtp", polydata_bytes(vertices, fields, faces))
    (out / solid.name).mkdir(parents=True, exist_ok=True)
    _clear(out / solid.name, "*.vtp")
    files = {}
    for frame, path in solid.frames.items():
        vertices, faces, fields = read_mesh(path)
        files[run.time(frame)] = _write_vtp(out / solid.name / f"{frame:05d}.vtp", polydata_bytes(vertices, fields, faces))
    return write_pvd(out / f"{solid.name}.pvd", files)


def _write_surface(run: RunFolder, out: Path) -> Path:
    _clear(out, "surface_*.vtp")
    files = {}
    for frame in run.frames:
        vertices, faces = run.surface(frame)
        files[run.time(frame)] = _write_vtp(out / f"surface_{frame:05d}.vtp", polydata_bytes(vertices, {}, faces))
    return write_pvd(out / "surface.pvd", files)


def write_vtk(run: RunFolder, surfaces: bool = False) -> list[Path]:
    """Write DIR/vtk/ and return the files to open in ParaView (the .pvd series, static solids' .vtp)."""
    out = run.path / "vtk"
    (out / "solids").mkdir(parents=True, exist_ok=True)
    written = [_write_particles(run, out), *(_write_solid(run, solid, out / "solids") for solid in run.solids)]
    return [*written, _write_surface(run, out)] if surfaces else written
