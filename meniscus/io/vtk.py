"""ParaView files: one .vtp (VTK XML PolyData) per frame, and .pvd collections that carry the times.

DIR/vtk/particles_NNNNN.vtp: vertex cells with point arrays `velocity` (m/s) and `density`;
DIR/vtk/particles.pvd: the series with each frame's time in seconds. DIR/vtk/solids/NAME.vtp for
a static solid; for one written per frame, DIR/vtk/solids/NAME/NNNNN.vtp (with its per-vertex
fields, e.g. `wetness`) and DIR/vtk/solids/NAME.pvd. On request, the reconstructed liquid surface
as DIR/vtk/surface_NNNNN.vtp and DIR/vtk/surface.pvd. Opening a .pvd in ParaView plays it with the
run's own times.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

from meniscus.io.files import write_atomically
from meniscus.io.ply import columns, read_mesh, read_particles
from meniscus.io.run_folder import RunFolder, SolidFiles


def _cells(connectivity: np.ndarray, size: int) -> vtkCellArray:
    """Cells of `size` points each (1: vertices, 3: triangles) from a flat index array."""
    cells = vtkCellArray()
    offsets = np.arange(0, len(connectivity) + 1, size, dtype=np.int64)
    cells.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True),
                  numpy_to_vtkIdTypeArray(np.ascontiguousarray(connectivity, dtype=np.int64), deep=True))
    return cells


def _polydata(points: np.ndarray, fields: dict[str, np.ndarray], faces: np.ndarray | None = None) -> vtkPolyData:
    """Triangles when `faces` is given, else one vertex cell per point (what ParaView draws as points)."""
    poly = vtkPolyData()
    vtk_points = vtkPoints()
    vtk_points.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3), deep=True))
    poly.SetPoints(vtk_points)
    if faces is None:
        poly.SetVerts(_cells(np.arange(len(points)), 1))
    else:
        poly.SetPolys(_cells(np.asarray(faces).ravel(), 3))
    for name, values in fields.items():
        array = numpy_to_vtk(np.ascontiguousarray(values, dtype=np.float32), deep=True)
        array.SetName(name)
        poly.GetPointData().AddArray(array)
    return poly


def _write_vtp(path: Path, poly: vtkPolyData) -> Path:
    """Binary appended data, zlib-compressed; written under a temporary name and renamed."""
    writer = vtkXMLPolyDataWriter()
    tmp = path.with_name(path.name + ".tmp")
    writer.SetFileName(str(tmp))
    writer.SetInputData(poly)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()
    writer.SetCompressorTypeToZLib()
    if writer.Write() != 1:
        raise OSError(f"{path}: the VTK writer failed")
    os.replace(tmp, path)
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


def _particle_frame(path: Path) -> vtkPolyData:
    """Density is the active scalar (ParaView colours by it) and velocity the active vector (Glyph)."""
    data = read_particles(path)
    poly = _polydata(columns(data), {"velocity": columns(data, ("vx", "vy", "vz")), "density": data["density"]})
    poly.GetPointData().SetActiveScalars("density")
    poly.GetPointData().SetActiveVectors("velocity")
    return poly


def _write_particles(run: RunFolder, out: Path) -> Path:
    _clear(out, "particles_*.vtp")
    files = {run.time(frame): _write_vtp(out / f"particles_{frame:05d}.vtp", _particle_frame(path))
             for frame, path in run.frames.items()}
    return write_pvd(out / "particles.pvd", files)


def _write_solid(run: RunFolder, solid: SolidFiles, out: Path) -> Path:
    """NAME.vtp when static; NAME/NNNNN.vtp and NAME.pvd when the run wrote per-frame files."""
    if not solid.frames:
        vertices, faces, fields = read_mesh(solid.mesh)
        return _write_vtp(out / f"{solid.name}.vtp", _polydata(vertices, fields, faces))
    (out / solid.name).mkdir(parents=True, exist_ok=True)
    _clear(out / solid.name, "*.vtp")
    files = {}
    for frame, path in solid.frames.items():
        vertices, faces, fields = read_mesh(path)
        files[run.time(frame)] = _write_vtp(out / solid.name / f"{frame:05d}.vtp", _polydata(vertices, fields, faces))
    return write_pvd(out / f"{solid.name}.pvd", files)


def _write_surface(run: RunFolder, out: Path) -> Path:
    _clear(out, "surface_*.vtp")
    files = {}
    for frame in run.frames:
        vertices, faces = run.surface(frame)
        files[run.time(frame)] = _write_vtp(out / f"surface_{frame:05d}.vtp", _polydata(vertices, {}, faces))
    return write_pvd(out / "surface.pvd", files)


def write_vtk(run: RunFolder, surfaces: bool = False) -> list[Path]:
    """Write DIR/vtk/ and return the files to open in ParaView (the .pvd series, static solids' .vtp)."""
    out = run.path / "vtk"
    (out / "solids").mkdir(parents=True, exist_ok=True)
    written = [_write_particles(run, out), *(_write_solid(run, solid, out / "solids") for solid in run.solids)]
    return [*written, _write_surface(run, out)] if surfaces else written
