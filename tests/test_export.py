"""USD and VTK exports, read back with their own libraries (pxr, vtk), against the PLY frames.

The .vtp files are written without vtk (meniscus.io.vtk writes the XML itself); vtk's
vtkXMLPolyDataReader, ParaView's reader, is the judge of them here. VTK has no reader of .pvd
collections (ParaView's own vtkPVDReader is not in the vtk wheel), so a .pvd is parsed as the
XML it is and each file it names is read with vtk."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdValidation
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

from meniscus.io.export import export_run
from meniscus.io.vtk import polydata_bytes
from meniscus.io.ply import read_mesh, read_particles, write_mesh, write_particles
from tests.helpers import SMALL_SCENE, meniscus

D0 = 0.01
RATE = 30.0
COUNTS = [27, 5, 0]  # emitters add and sinks remove: the count changes between frames, and may be 0


def _blob(n: int, rng: np.random.Generator) -> np.ndarray:
    """n particles: a 3x3x3 lattice at spacing d0 (a surface to reconstruct) or random ones."""
    if n == 27:
        return np.stack(np.meshgrid(*[np.arange(3) * D0] * 3), axis=-1).reshape(-1, 3) + rng.normal(0, 1e-4, (27, 3))
    return rng.uniform(-0.05, 0.05, (n, 3))


@pytest.fixture()
def run_dir(tmp_path: Path) -> Path:
    """A run folder as `meniscus run` leaves it, with a static floor and a moving, wetting cup."""
    rng = np.random.default_rng(1)
    folder = tmp_path / "run"
    (folder / "particles").mkdir(parents=True)
    (folder / "solids" / "cup").mkdir(parents=True)
    # the scene's input mesh has since moved away: the run folder is all an export needs
    (folder / "scene.toml").write_text(f"[simulation]\nframe_rate = {RATE}\nparticle_spacing = {D0}\n"
                                       '[[fluid]]\nshape = "mesh"\nmesh = "moved_away.obj"\n')
    for frame, n in enumerate(COUNTS):
        write_particles(folder / "particles" / f"{frame:05d}.ply", _blob(n, rng), rng.normal(size=(n, 3)),
                        rng.uniform(900, 1100, n))
    quad = np.array([[0, 1, 2], [0, 2, 3]])
    write_mesh(folder / "solids" / "floor.ply", np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0.0]]), quad)
    cup = rng.uniform(size=(4, 3))
    write_mesh(folder / "solids" / "cup.ply", cup, quad)
    for frame in range(len(COUNTS)):
        write_mesh(folder / "solids" / "cup" / f"{frame:05d}.ply", cup + [0, 0, 0.1 * frame], quad,
                   {"wetness": np.linspace(0, 1, 4) * frame / 2})
    return folder


def _xyz(data: dict[str, np.ndarray], names: str = "xyz") -> np.ndarray:
    return np.column_stack([data[n] for n in names])


def test_usd_stage_holds_every_frame(run_dir: Path):
    assert export_run(run_dir, ["usd"]) == [run_dir / "meniscus.usdc"]
    stage = Usd.Stage.Open(str(run_dir / "meniscus.usdc"))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0 and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == RATE and stage.GetFramesPerSecond() == RATE
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, len(COUNTS) - 1)
    points = UsdGeom.Points(stage.GetPrimAtPath("/World/particles"))
    assert list(points.GetWidthsAttr().Get()) == pytest.approx([D0])
    density = UsdGeom.PrimvarsAPI(points).GetPrimvar("density")
    for frame, n in enumerate(COUNTS):
        data = read_particles(run_dir / "particles" / f"{frame:05d}.ply")
        xyz = np.array(points.GetPointsAttr().Get(frame), dtype=np.float32).reshape(-1, 3)
        assert len(xyz) == n
        np.testing.assert_array_equal(xyz, _xyz(data))
        velocities = np.array(points.GetVelocitiesAttr().Get(frame), dtype=np.float32).reshape(-1, 3)
        np.testing.assert_array_equal(velocities, _xyz(data, ("vx", "vy", "vz")))
        np.testing.assert_array_equal(np.array(density.Get(frame), dtype=np.float32), data["density"])


def test_usd_solids_move_and_carry_wetness(run_dir: Path):
    export_run(run_dir, ["usd"])
    stage = Usd.Stage.Open(str(run_dir / "meniscus.usdc"))
    floor = UsdGeom.Mesh(stage.GetPrimAtPath("/World/solids/floor"))
    assert floor.GetPointsAttr().GetNumTimeSamples() == 0 and floor.GetSubdivisionSchemeAttr().Get() == "none"
    _, faces, _ = read_mesh(run_dir / "solids" / "floor.ply")
    assert list(floor.GetFaceVertexIndicesAttr().Get()) == faces.ravel().tolist()
    assert list(floor.GetFaceVertexCountsAttr().Get()) == [3, 3]
    cup = UsdGeom.Mesh(stage.GetPrimAtPath("/World/solids/cup"))
    wetness = UsdGeom.PrimvarsAPI(cup).GetPrimvar("wetness")
    assert wetness.GetInterpolation() == UsdGeom.Tokens.vertex
    assert cup.GetPointsAttr().GetTimeSamples() == wetness.GetAttr().GetTimeSamples() == [0.0, 1.0, 2.0]
    for frame in range(len(COUNTS)):
        vertices, _, fields = read_mesh(run_dir / "solids" / "cup" / f"{frame:05d}.ply")
        np.testing.assert_array_equal(np.array(cup.GetPointsAttr().Get(frame), dtype=np.float32), vertices)
        np.testing.assert_array_equal(np.array(wetness.Get(frame), dtype=np.float32), fields["wetness"])


def _read_vtp(path: Path):
    """vtk's reading of the file; any error or warning vtk reports about it fails the test."""
    reader = vtkXMLPolyDataReader()
    complaints = []
    for event in ("ErrorEvent", "WarningEvent"):
        reader.AddObserver(event, lambda obj, name: complaints.append(name))
    reader.SetFileName(str(path))
    reader.Update()
    assert not complaints and reader.GetErrorCode() == 0, f"{path}: vtk reported {complaints}"
    return reader.GetOutput()


def _point_arrays(poly) -> dict[str, np.ndarray]:
    data = poly.GetPointData()
    return {data.GetArrayName(k): vtk_to_numpy(data.GetArray(k)) for k in range(data.GetNumberOfArrays())}


def _cells(cells) -> tuple[np.ndarray, np.ndarray]:
    """A vtkCellArray's point indices and where each cell ends."""
    return vtk_to_numpy(cells.GetConnectivityArray()), vtk_to_numpy(cells.GetOffsetsArray())[1:]


def _check_vtp(path: Path, points: np.ndarray, fields: dict[str, np.ndarray], faces: np.ndarray | None = None):
    """The file read by vtk holds exactly these points, point arrays (names, components, values) and cells."""
    poly = _read_vtp(path)
    assert poly.GetNumberOfPoints() == len(points)
    if len(points):
        np.testing.assert_array_equal(vtk_to_numpy(poly.GetPoints().GetData()), np.asarray(points, np.float32))
    arrays = _point_arrays(poly)
    assert list(arrays) == list(fields)
    for name, values in fields.items():
        assert arrays[name].shape == np.asarray(values).shape, name  # components: 1 -> (N,), 3 -> (N, 3)
        np.testing.assert_array_equal(arrays[name], np.asarray(values, np.float32))
    if faces is None:  # one vertex cell per point
        assert poly.GetNumberOfVerts() == len(points) and poly.GetNumberOfPolys() == 0
        if len(points):
            connectivity, ends = _cells(poly.GetVerts())
            np.testing.assert_array_equal(connectivity, np.arange(len(points)))
            np.testing.assert_array_equal(ends, np.arange(1, len(points) + 1))
    else:
        assert poly.GetNumberOfPolys() == len(faces) and poly.GetNumberOfVerts() == 0
        connectivity, ends = _cells(poly.GetPolys())
        np.testing.assert_array_equal(connectivity, np.asarray(faces).ravel())
        np.testing.assert_array_equal(ends, 3 * np.arange(1, len(faces) + 1))
    return poly


def _pvd(path: Path) -> list[tuple[float, str]]:
    return [(float(d.get("timestep")), d.get("file")) for d in ET.parse(path).getroot().iter("DataSet")]


def test_vtp_frames_and_pvd_times(run_dir: Path):
    written = export_run(run_dir, ["vtk"])
    out = run_dir / "vtk"
    assert written == [out / "particles.pvd", out / "solids" / "cup.pvd", out / "solids" / "floor.vtp"]
    for pvd in (out / "particles.pvd", out / "solids" / "cup.pvd"):
        root = ET.parse(pvd).getroot()
        assert (root.get("type"), root.get("byte_order")) == ("Collection", "LittleEndian")
    assert _pvd(out / "particles.pvd") == [(f / RATE, f"particles_{f:05d}.vtp") for f in range(len(COUNTS))]
    for (time, name), n in zip(_pvd(out / "particles.pvd"), COUNTS):
        data = read_particles(run_dir / "particles" / f"{round(time * RATE):05d}.ply")
        poly = _check_vtp(out / name, _xyz(data), {"velocity": _xyz(data, ("vx", "vy", "vz")),
                                                   "density": data["density"]})
        assert poly.GetNumberOfPoints() == n
        assert poly.GetPointData().GetScalars().GetName() == "density"  # what ParaView colours by
        assert poly.GetPointData().GetVectors().GetName() == "velocity"  # what Glyph orients by
    vertices, faces, fields = read_mesh(run_dir / "solids" / "floor.ply")
    assert fields == {}
    _check_vtp(out / "solids" / "floor.vtp", vertices, {}, faces)
    assert _pvd(out / "solids" / "cup.pvd") == [(f / RATE, f"cup/{f:05d}.vtp") for f in range(len(COUNTS))]
    for time, name in _pvd(out / "solids" / "cup.pvd"):
        vertices, faces, fields = read_mesh(run_dir / "solids" / "cup" / f"{round(time * RATE):05d}.ply")
        assert list(fields) == ["wetness"]
        _check_vtp(out / "solids" / name, vertices, fields, faces)


@pytest.mark.parametrize("points, fields, faces", [
    (np.zeros((0, 3)), {"velocity": np.zeros((0, 3)), "density": np.zeros(0)}, None),  # a frame with no particles
    (np.zeros((0, 3)), {}, np.zeros((0, 3), int)),  # a surface with no triangles
    (np.random.default_rng(2).normal(size=(1000, 3)),
     {"a <b> & \"c\"": np.arange(1000.0), "normal": np.random.default_rng(3).normal(size=(1000, 3))}, None),
    (np.random.default_rng(4).normal(size=(50, 3)), {"wetness": np.linspace(0, 1, 50)},
     np.random.default_rng(5).integers(0, 50, (80, 3))),
])
def test_vtp_writer_against_vtk_reader(tmp_path: Path, points, fields, faces):
    """Empty pieces, names that need escaping in XML, 3-component fields, many triangles."""
    path = tmp_path / "piece.vtp"
    path.write_bytes(polydata_bytes(points, fields, faces))
    _check_vtp(path, points, fields, faces)


def test_surfaces_change_topology_over_time(run_dir: Path, monkeypatch):
    import meniscus.render.surface

    made = []
    reconstruct = meniscus.render.surface.reconstruct_surface
    monkeypatch.setattr(meniscus.render.surface, "reconstruct_surface", lambda x, d0: made.append(len(x)) or reconstruct(x, d0))
    export_run(run_dir, ["usd", "vtk"], surfaces=True)
    assert made == list(COUNTS)  # once per frame for both formats
    stage = Usd.Stage.Open(str(run_dir / "meniscus.usdc"))
    surface = UsdGeom.Mesh(stage.GetPrimAtPath("/World/surface"))
    assert surface.GetPointsAttr().GetTimeSamples() == [0.0, 1.0, 2.0]
    assert surface.GetFaceVertexIndicesAttr().GetTimeSamples() == [0.0, 1.0, 2.0]
    assert len(surface.GetFaceVertexCountsAttr().Get(0)) > 0  # the lattice has a surface
    assert len(surface.GetFaceVertexCountsAttr().Get(2)) == 0  # no particles, no surface
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    assert not UsdValidation.ValidationContext(validators).Validate(stage)  # USD's own checks pass
    assert len(_pvd(run_dir / "vtk" / "surface.pvd")) == len(COUNTS)


def test_export_command_and_its_errors(run_dir: Path, tmp_path: Path):
    res = meniscus("export", str(run_dir), "--format", "usd")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == [f"wrote {run_dir / 'meniscus.usdc'}"]
    for args, words in [((str(tmp_path),), "not a run folder"), ((str(run_dir), "--format", "obj"), "unknown format")]:
        res = meniscus("export", *args)
        assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, res.stderr
        assert res.stderr.startswith("error: ") and words in res.stderr


SCENE = SMALL_SCENE.replace("frames = 2", "frames = 1")


def test_run_writes_the_formats_it_is_asked_for(tmp_path: Path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    res = meniscus("run", str(scene), "--out", str(tmp_path / "bad"), "--format", "fbx")
    assert res.returncode == 2 and "unknown format" in res.stderr and not (tmp_path / "bad").exists()
    out = tmp_path / "out"
    res = meniscus("run", str(scene), "--out", str(out), "--format", "usd", "--format", "vtk")
    assert res.returncode == 0, res.stderr
    assert f"wrote {out / 'meniscus.usdc'}" in res.stdout.splitlines()
    stage = Usd.Stage.Open(str(out / "meniscus.usdc"))
    points = UsdGeom.Points(stage.GetPrimAtPath("/World/particles"))
    assert points.GetPointsAttr().GetTimeSamples() == [0.0, 1.0]
    np.testing.assert_array_equal(np.array(points.GetPointsAttr().Get(1), dtype=np.float32),
                                  _xyz(read_particles(out / "particles" / "00001.ply")))
    assert stage.GetPrimAtPath("/World/solids/floor").IsA(UsdGeom.Mesh)
    assert len(_pvd(out / "vtk" / "particles.pvd")) == 2 and (out / "vtk" / "solids" / "floor.vtp").is_file()
