"""`meniscus render`: the liquid's surface, pictures of synthetic run folders, movie, contact sheet, errors."""

import math
from pathlib import Path

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np
import pytest
import trimesh

from meniscus.io.ply import write_mesh, write_particles
from meniscus.render.camera import VIEW, frame_box
from meniscus.render.media import Movie
from meniscus.render.normals import corner_normals
from meniscus.render.picture import SolidMesh, render_picture
from meniscus.render.pipeline import plan
from meniscus.render.surface import reconstruct_surface
from meniscus.scene import RenderSettings, Scene
from tests.helpers import meniscus

D0 = 0.005
RATE = 30.0
SMALL = RenderSettings(width=96, height=64, spp=4)
QUAD = np.array([[0, 1, 2], [0, 2, 3]])
FLOOR = np.array([[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]])
SCENE = f"""
[simulation]
particle_spacing = {D0}
frame_rate = {RATE}
[[fluid]]
shape = "sphere"
center = [0.0, 0.0, 0.02]
radius = 0.015
[render]
width = 96
height = 64
spp = 4
"""


def _ball(radius: float, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Lattice particles d0 apart inside a sphere."""
    g = np.arange(-math.ceil(radius / D0), math.ceil(radius / D0) + 1) * D0
    x = np.stack(np.meshgrid(g, g, g), axis=-1).reshape(-1, 3)
    return x[np.linalg.norm(x, axis=1) <= radius] + centre


@pytest.fixture()
def run_dir(tmp_path: Path) -> Path:
    """A run folder as `meniscus run` leaves it: a drop that shrinks to nothing over a wetting floor."""
    folder = tmp_path / "run"
    (folder / "particles").mkdir(parents=True)
    (folder / "solids" / "floor").mkdir(parents=True)
    (folder / "scene.toml").write_text(SCENE)
    write_mesh(folder / "solids" / "floor.ply", FLOOR, QUAD)
    for frame, radius in enumerate([0.015, 0.012, 0.008, 0.0]):  # the last frame has no particles
        x = _ball(radius, (0.0, 0.0, 0.016)) if radius else np.zeros((0, 3))
        write_particles(folder / "particles" / f"{frame:05d}.ply", x, np.zeros_like(x), np.full(len(x), 1000.0))
        write_mesh(folder / "solids" / "floor" / f"{frame:05d}.ply", FLOOR, QUAD, {"wetness": np.full(4, frame / 3)})
    return folder


def test_lattice_sphere_gives_a_closed_surface_at_its_radius():
    radius = 0.025
    vertices, faces = reconstruct_surface(_ball(radius), D0)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    assert vertices.dtype == np.float32 and vertices.shape[1] == 3 and faces.shape[1] == 3
    assert mesh.is_watertight and mesh.volume > 0  # closed, and wound with normals pointing out
    assert abs(np.linalg.norm(vertices, axis=1).mean() - radius) < D0


@pytest.mark.parametrize("count", [0, 1, 3])
def test_too_few_particles_give_an_empty_surface(count: int):
    vertices, faces = reconstruct_surface(np.zeros((count, 3)), D0)
    assert vertices.shape == (0, 3) and faces.shape == (0, 3)


def test_normals_are_smooth_on_a_sphere_and_sharp_on_a_box():
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    assert np.allclose(corner_normals(box.vertices, box.faces), box.face_normals[:, None, :])
    ball = trimesh.creation.icosphere(subdivisions=3)
    radial = ball.vertices[ball.faces] / np.linalg.norm(ball.vertices[ball.faces], axis=2, keepdims=True)
    assert np.einsum("fki,fki->fk", corner_normals(ball.vertices, ball.faces), radial).min() > 0.999


def test_automatic_camera_holds_every_corner_in_view():
    lower, upper = np.array([-0.15, -0.15, 0.0]), np.array([0.15, 0.15, 0.07])
    position, target = frame_box(lower, upper, None, 35.0, 1.5)
    forward = (target - position) / np.linalg.norm(target - position)
    assert np.dot(forward, VIEW) < 0 and position[1] < lower[1] and position[2] > upper[2]  # from -y, above
    right = np.cross(forward, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    corners = np.array([[(lower, upper)[(k >> a) & 1][a] for a in range(3)] for k in range(8)]) - position
    depth = corners @ forward
    tan_x = math.tan(math.radians(17.5))
    assert np.all(np.abs(corners @ right) / depth <= tan_x) and np.all(np.abs(corners @ up) / depth <= tan_x / 1.5)
    assert np.max(np.abs(corners @ right) / depth) > 0.8 * tan_x  # and fills the picture


def test_empty_frame_renders():
    camera = (np.array([0.0, -0.3, 0.1]), np.zeros(3))
    empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64))
    assert render_picture(empty, {"floor": SolidMesh(FLOOR, QUAD)}, camera, SMALL).shape == (64, 96, 3)
    assert render_picture(empty, {}, camera, SMALL).shape == (64, 96, 3)


def test_wet_solid_renders_darker_than_dry():
    camera = (np.array([0.0, -0.08, 0.08]), np.zeros(3))
    empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64))
    dry, wet = (render_picture(empty, {"floor": SolidMesh(FLOOR, QUAD, np.full(4, w))}, camera, SMALL)
                for w in (0.0, 1.0))
    centre = (slice(24, 40), slice(36, 60))  # the floor fills the middle of the picture
    assert wet[centre].mean() < 0.85 * dry[centre].mean()


def test_movie_of_odd_sized_pictures_reads_back(tmp_path: Path):
    with Movie(tmp_path / "movie.mp4", 12.0) as movie:
        for k in range(3):
            movie.add(np.full((63, 95, 3), 80 * k, np.uint8))
    assert len(list(iio.imiter(tmp_path / "movie.mp4"))) == 3 and not list(tmp_path.glob("*.tmp*"))


def test_render_writes_pictures_movie_and_sheet(run_dir: Path):
    res = meniscus("render", str(run_dir), "--sheet", "3")
    assert res.returncode == 0, res.stderr
    out = run_dir / "render"
    assert sorted(p.name for p in out.glob("*.png")) == [f"0000{k}.png" for k in range(4)] + ["sheet.png"]
    first = iio.imread(out / "00000.png")
    assert first.shape == (64, 96, 3)  # the size of the run's [render] table
    assert first.std() > 5  # a picture, not a blank
    assert iio.imread(out / "sheet.png").shape == (128, 192, 3)  # 3 frames in a 2 x 2 grid
    reader = imageio.get_reader(out / "movie.mp4", format="FFMPEG")
    assert reader.get_meta_data()["fps"] == pytest.approx(RATE) and reader.count_frames() == 4


def test_options_and_set_override_size_frames_and_folder(run_dir: Path, tmp_path: Path):
    out = tmp_path / "pictures"
    res = meniscus("render", str(run_dir), "--width", "48", "--set", "height=32", "--set", "spp=2",
                   "--frames", "0:4:2", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.glob("*.png")) == ["00000.png", "00002.png"]
    assert iio.imread(out / "00002.png").shape == (32, 48, 3)
    reader = imageio.get_reader(out / "movie.mp4", format="FFMPEG")
    assert reader.get_meta_data()["fps"] == pytest.approx(RATE / 2) and reader.count_frames() == 2


def test_camera_of_the_render_table(run_dir: Path):
    scene = run_dir / "scene.toml"
    scene.write_text(SCENE + "camera_position = [0.1, -0.2, 0.1]\n")
    position, target = plan(run_dir).camera
    assert position.tolist() == [0.1, -0.2, 0.1] and target == pytest.approx([0.0, 0.0, 0.0155], abs=1e-3)
    scene.write_text(SCENE + "camera_position = [0.1, -0.2, 0.1]\ncamera_target = [0.1, -0.2, 0.1]\n")
    res = meniscus("render", str(run_dir))
    assert res.returncode == 2 and "render.camera_position" in res.stderr and len(res.stderr.splitlines()) == 1


def test_render_table_is_in_the_resolved_scene():
    resolved = Scene.from_dict({"fluid": [{"shape": "sphere", "radius": 0.01}], "render": {"spp": 8}}).resolved_dict()
    assert resolved["render"] == {"fov": 35.0, "width": 960, "height": 540, "spp": 8, "liquid_color": [0.92, 0.97, 1.0],
                                  "solid_color": [0.66, 0.63, 0.58], "wet_darkening": 0.5}


@pytest.mark.parametrize("args, words", [
    (["--frames", "a:b"], "--frames 'a:b'"),
    (["--frames", "10:20"], "no such frames"),
    (["--frames", "0:4:0"], "STEP"),
    (["--sheet", "9"], "--sheet 9"),
    (["--width", "0"], "--width"),
    (["--set", "fovv=30"], "--set fovv"),
    (["--set", "fov=500"], "--set fov"),
    (["--set", "camera.x=1"], "a key of the [render] table"),
    (["--set", "camera_position=[0.0, 1.0]"], "--set camera_position: expected 3 numbers (got [0.0, 1.0])"),
    (["--set", "tile=-0.01"], "--set tile"),
])
def test_bad_options_exit_2_with_one_line(run_dir: Path, args: list[str], words: str):
    res = meniscus("render", str(run_dir), *args)
    assert res.returncode == 2 and res.stderr.startswith("error: ") and words in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (run_dir / "render").exists()


def test_not_a_run_folder_exits_2(tmp_path: Path):
    res = meniscus("render", str(tmp_path))
    assert res.returncode == 2 and res.stderr.startswith("error: ") and "not a run folder" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_tiles_are_squares_of_a_round_size_on_every_face():
    from meniscus.render.picture import _tile_uv, tile_size

    assert [tile_size(d) for d in (0.68, 1.0, 0.1, 2.5)] == pytest.approx([0.02, 0.05, 0.005, 0.1])
    wall = np.array([[0.3, 0.0, 0.0], [0.3, 0.1, 0.0], [0.3, 0.1, 0.2]])  # facing x: tiled in y and z
    uv = _tile_uv(np.vstack([FLOOR, wall]), np.array([[0, 1, 2], [4, 5, 6]]), 0.01)
    assert uv[0].tolist() == pytest.approx(FLOOR[:3, :2] / 0.02)  # a checker's period is two tiles
    assert uv[1].tolist() == pytest.approx(wall[:, 1:] / 0.02)


def _drop_pictures(**look) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A half-ball of liquid on the floor, from the side and above: its picture, where the drop is
    (the pixels that an opaque black drop changes), and the picture of the floor alone."""
    x = _ball(0.02)
    drop = reconstruct_surface(x[x[:, 2] >= 0.0] + [0.0, 0.0, 0.0005], D0)
    camera = (np.array([0.0, -0.12, 0.07]), np.array([0.0, 0.0, 0.008]))
    floor = {"floor": SolidMesh(FLOOR, QUAD)}
    settings = RenderSettings(width=96, height=64, spp=16, **look)
    empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64))
    without = render_picture(empty, floor, camera, settings)
    black = render_picture(drop, floor, camera, settings.model_copy(update={"liquid_color": (0.0, 0.0, 0.0)}))
    return render_picture(drop, floor, camera, settings), np.abs(black.astype(int) - without).sum(axis=2) > 60, without


def test_water_has_a_white_highlight_and_shows_the_tiles_through_it():
    """The look of `meniscus render`: a clear dielectric whose reflection of the soft box is white, and
    through which the floor's tiles are seen (bent), where an opaque drop would hide them."""
    tiled, drop, floor = _drop_pictures(tile=0.005)
    assert drop.sum() > 600  # the drop covers a good part of the picture
    brightness = tiled.mean(axis=2)
    assert brightness[drop].max() >= 250 and floor.mean(axis=2).max() < 230  # the highlight is the water's
    plain, _, _ = _drop_pictures(tile=0.0)
    inside = drop & (brightness < 240)  # away from the highlight
    darkened = plain.mean(axis=2) - brightness  # by the darker tiles, where they are seen
    assert darkened[inside].mean() > 5.0 and darkened[~drop].mean() > 5.0
    opaque = {"liquid_color": (0.0, 0.0, 0.0)}
    assert abs((_drop_pictures(tile=0.0, **opaque)[0].mean(axis=2) - _drop_pictures(tile=0.005, **opaque)[0]
                .mean(axis=2))[inside].mean()) < 2.0  # through an opaque drop no tile is seen
