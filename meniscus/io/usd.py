"""One USD stage per run, for Houdini, Blender, Omniverse and usdview.

/World/particles is a UsdGeom.Points with time-sampled points, velocities and a `density`
primvar; /World/solids/NAME is a UsdGeom.Mesh per solid (time-sampled points and per-vertex
primvars such as `wetness` where the run wrote per-frame files); /World/surface, on request, is
the liquid's reconstructed surface. Time code = frame number, timeCodesPerSecond = frame rate,
metres, z up: the units and axes of the run, so nothing is rescaled on import.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdGeom, Vt

from meniscus.io.ply import columns, read_mesh, read_particles
from meniscus.io.run_folder import RunFolder, SolidFiles


def _vec3f(values: np.ndarray) -> Vt.Vec3fArray:
    return Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(values, dtype=np.float32).reshape(-1, 3))


def _extent(points: np.ndarray, pad: float = 0.0) -> Vt.Vec3fArray:
    """Bounds per time sample, so viewers frame and cull correctly; empty frames get USD's empty range."""
    if len(points) == 0:
        return Vt.Vec3fArray([Gf.Vec3f(np.inf), Gf.Vec3f(-np.inf)])
    return _vec3f(np.stack([points.min(axis=0) - pad, points.max(axis=0) + pad]))


def _primvar(gprim: UsdGeom.Gprim, name: str, values: np.ndarray, time: Usd.TimeCode) -> None:
    """A per-point float attribute: Houdini and Blender import primvars as point attributes."""
    api = UsdGeom.PrimvarsAPI(gprim)
    primvar = api.GetPrimvar(name) if api.HasPrimvar(name) else api.CreatePrimvar(
        name, Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.vertex)
    primvar.Set(Vt.FloatArray.FromNumpy(np.ascontiguousarray(values, dtype=np.float32)), time)


def _new_stage(run: RunFolder) -> Usd.Stage:
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.LinearUnits.meters)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.SetTimeCodesPerSecond(run.frame_rate)
    stage.SetFramesPerSecond(run.frame_rate)  # the playback rate Houdini and Blender read
    stage.SetStartTimeCode(min(run.frames))
    stage.SetEndTimeCode(max(run.frames))
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    return stage


def _write_particles(stage: Usd.Stage, run: RunFolder) -> None:
    """The count may change between samples (emitters, sinks): valid for Points, not interpolated."""
    points = UsdGeom.Points.Define(stage, "/World/particles")
    points.CreateWidthsAttr(Vt.FloatArray([run.particle_spacing]))
    points.SetWidthsInterpolation(UsdGeom.Tokens.constant)  # one diameter, d0, for every particle
    for frame, file in run.frames.items():
        data, time = read_particles(file), Usd.TimeCode(frame)
        xyz = columns(data)
        points.GetPointsAttr().Set(_vec3f(xyz), time)
        points.GetVelocitiesAttr().Set(_vec3f(columns(data, ("vx", "vy", "vz"))), time)
        points.GetExtentAttr().Set(_extent(xyz, 0.5 * run.particle_spacing), time)
        _primvar(points, "density", data["density"], time)


def _define_mesh(stage: Usd.Stage, path: str) -> UsdGeom.Mesh:
    """A triangle mesh drawn as is: subdivisionScheme none, or renderers would smooth the facets."""
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    return mesh


def _set_faces(mesh: UsdGeom.Mesh, faces: np.ndarray, time: Usd.TimeCode) -> None:
    mesh.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(np.full(len(faces), 3, dtype=np.int32)), time)
    indices = np.ascontiguousarray(faces, dtype=np.int32).ravel()
    mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(indices), time)


def _set_points(mesh: UsdGeom.Mesh, vertices: np.ndarray, fields: dict[str, np.ndarray], time: Usd.TimeCode) -> None:
    mesh.GetPointsAttr().Set(_vec3f(vertices), time)
    mesh.GetExtentAttr().Set(_extent(vertices), time)
    for name, values in fields.items():
        _primvar(mesh, name, values, time)


def _write_solid(stage: Usd.Stage, prim_name: str, solid: SolidFiles) -> None:
    """Static points from NAME.ply as the default; one time sample per file in solids/NAME/."""
    vertices, faces, fields = read_mesh(solid.mesh)
    mesh = _define_mesh(stage, f"/World/solids/{prim_name}")
    _set_faces(mesh, faces, Usd.TimeCode.Default())
    _set_points(mesh, vertices, fields, Usd.TimeCode.Default())
    for frame, file in solid.frames.items():
        vertices, _, fields = read_mesh(file)
        _set_points(mesh, vertices, fields, Usd.TimeCode(frame))


def _prim_names(solids: list[SolidFiles]) -> list[str]:
    """USD prim names from file names (letters, digits, _ . -), kept distinct."""
    names: list[str] = []
    for solid in solids:
        name = Tf.MakeValidIdentifier(solid.name)
        while name in names:
            name += "_"
        names.append(name)
    return names


def _write_surface(stage: Usd.Stage, run: RunFolder) -> None:
    """One Mesh whose points AND topology are time-sampled.

    Houdini (SOP Import, Solaris) and Blender (a Mesh Sequence Cache on import) read changing
    topology on one prim and play it as one object; one prim per frame with visibility switching
    would become hundreds of objects in Blender and a switch network in Houdini."""
    mesh = _define_mesh(stage, "/World/surface")
    for frame in run.frames:
        vertices, faces = run.surface(frame)
        time = Usd.TimeCode(frame)
        _set_faces(mesh, faces, time)
        _set_points(mesh, vertices, {}, time)


def write_usd(run: RunFolder, path: Path | None = None, surfaces: bool = False) -> Path:
    """Write the stage to `path` (default DIR/meniscus.usdc; .usda gives text) and return it.

    Written under a temporary name and renamed, so an older stage stays whole until the new one is."""
    path = Path(path) if path is not None else run.path / "meniscus.usdc"
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")  # the suffix picks USD's file format
    stage = _new_stage(run)
    _write_particles(stage, run)
    UsdGeom.Xform.Define(stage, "/World/solids")
    for prim_name, solid in zip(_prim_names(run.solids), run.solids):
        _write_solid(stage, prim_name, solid)
    if surfaces:
        _write_surface(stage, run)
    stage.GetRootLayer().Export(str(tmp))
    os.replace(tmp, path)
    return path
