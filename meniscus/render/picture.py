"""One frame as a picture with Mitsuba 3 (`scalar_rgb`: pip only, no display, no GPU).

The liquid is clear water, a smooth dielectric (IOR 1.33) that bends what is seen through it. The
solids are diffuse, in tiles of two shades (a checker in world coordinates, so that what the water
bends can be seen bent), with an albedo that darkens where they are wet. A sky-like environment
(pale zenith, white horizon, dark ground, a broad bright patch on one side) lights everything, and
a soft box above, to the left of and in front of the subject gives the water its white highlight.
The environment is hidden from the camera and the picture is laid over a quiet backdrop, so that
lighting and background can each be what reads best.

The picture is the sum of two renders (_passes): a path tracer picks reflection or refraction at
random where light meets water, so a highlight drawn that way is a few white samples among dark ones,
and light that reaches a solid through the water from a small bright light is a few fireflies.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import mitsuba as mi
import numpy as np

from meniscus.render.normals import corner_normals
from meniscus.scene import RenderSettings

mi.set_variant("scalar_rgb")
mi.set_log_level(mi.LogLevel.Error)  # Mitsuba's own log lines would break the one-line messages

WATER_IOR = 1.33
MAX_DEPTH = 12  # bounces: enough for light to pass in and out of a drop twice
KEY_DIRECTION = np.array([-1.2, -1.5, 2.4]) / np.linalg.norm([-1.2, -1.5, 2.4])  # towards the soft box
KEY_DISTANCE = 2.0  # the soft box's distance from the target, in camera distances
KEY_HALF_SIZE = 0.4  # half its side, in the same units: a highlight that reads at 960 x 540
KEY_RADIANCE = 60.0  # white in the water's reflection: 2-3 % of it is above 1
SKY_SCALE = 0.6
LOBE, LOBE_POWER = 3.0, 6.0  # the sky's bright lobe towards the soft box: peak over the horizon's, width
TILE_SHADE = 0.8  # the darker tiles' share of the albedo
ZENITH, HORIZON, GROUND = np.array([0.72, 0.8, 0.95]), np.array([1.0, 1.0, 1.0]), np.array([0.12, 0.11, 0.1])


@dataclass(frozen=True)
class SolidMesh:
    vertices: np.ndarray
    faces: np.ndarray
    wetness: np.ndarray | None = None


def _mesh(name: str, vertices: np.ndarray, faces: np.ndarray, bsdf: mi.BSDF,
          attributes: dict[str, np.ndarray] | None = None, tile: float = 0.0) -> mi.Mesh:
    """Three vertices per face, so each corner has its own normal (smooth or creased, see normals.py)
    and, when given, its vertex's values of each attribute (e.g. "vertex_color"); with a tile size,
    texture coordinates that count tiles (see _tile_uv)."""
    mesh = mi.Mesh(name, 3 * len(faces), len(faces), has_vertex_normals=True, has_vertex_texcoords=tile > 0)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.asarray(vertices, dtype=np.float32)[faces].ravel()
    params["vertex_normals"] = corner_normals(vertices, faces).astype(np.float32).ravel()
    params["faces"] = np.arange(3 * len(faces), dtype=np.uint32)
    if tile > 0:
        params["vertex_texcoords"] = _tile_uv(vertices, faces, tile).astype(np.float32).ravel()
    params.update()
    for attribute, values in (attributes or {}).items():
        mesh.add_attribute(attribute, 3, np.asarray(values, dtype=np.float32)[faces].ravel())
    mesh.set_bsdf(bsdf)
    return mesh


def _tile_uv(vertices: np.ndarray, faces: np.ndarray, tile: float) -> np.ndarray:
    """Per corner (F, 3, 2): the world coordinates across each face's most nearly facing axis (x and y
    for a floor, y and z for a wall facing x), in units of two tiles, the period of a checkerboard.
    Tiles are squares of the same size on every solid, whatever its triangles."""
    tri = np.asarray(vertices, dtype=np.float64)[faces]
    axis = np.argmax(np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])), axis=1)
    across = np.array([[1, 2], [0, 2], [0, 1]])[axis]  # (F, 2): the two other axes
    return np.take_along_axis(tri, across[:, None, :], axis=2) / (2.0 * tile)


def tile_size(camera_distance: float) -> float:
    """The default tile: about a twentieth of the camera's distance, rounded down to 1, 2 or 5 times
    a power of ten (metres), so that a few tiles lie under a subject the camera frames."""
    raw = camera_distance / 20.0
    power = 10.0 ** np.floor(np.log10(raw))
    return float(power * max(m for m in (1.0, 2.0, 5.0) if m * power <= raw * (1 + 1e-9)))


def _solid_mesh(name: str, solid: SolidMesh, look: RenderSettings, tile: float) -> mi.Mesh:
    """A solid whose albedo is solid_color * (1 - wet_darkening * wetness), per vertex, and
    TILE_SHADE times that on every other tile."""
    wetness = np.zeros(len(solid.vertices)) if solid.wetness is None else np.clip(solid.wetness, 0.0, 1.0)
    albedo = np.outer(1.0 - look.wet_darkening * wetness, look.solid_color)
    light = {"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_color"}}
    if tile <= 0:
        return _mesh(name, solid.vertices, solid.faces, mi.load_dict(light), {"vertex_color": albedo})
    dark = {"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_shade"}}
    bsdf = mi.load_dict({"type": "blendbsdf", "weight": {"type": "checkerboard", "color0": 0.0, "color1": 1.0},
                         "bsdf_0": light, "bsdf_1": dark})
    return _mesh(name, solid.vertices, solid.faces, bsdf,
                 {"vertex_color": albedo, "vertex_shade": TILE_SHADE * albedo}, tile)


@cache
def _sky(rows: int = 64) -> mi.Bitmap:
    """Latitude-longitude environment, z up once turned by _sky_light: pale zenith, white horizon, dark
    ground, and a broad bright lobe around KEY_DIRECTION that gives the solids light from one side
    and the liquid a soft shadow. Mitsuba looks a direction up at column atan2(x, y) / 2 pi (from +y,
    towards +x) and row acos(z) / pi of the turned map."""
    theta = (np.arange(rows) + 0.5) * np.pi / rows
    phi = (np.arange(2 * rows) + 0.5) * np.pi / rows
    z = np.cos(theta)[:, None, None]
    up, down = np.clip(z, 0.0, 1.0) ** 0.5, np.clip(-z, 0.0, 1.0) ** 0.3
    colour = (1.0 - up - down) * HORIZON + up * ZENITH + down * GROUND
    direction = np.stack(np.broadcast_arrays(np.sin(theta)[:, None] * np.sin(phi)[None, :],
                                             np.sin(theta)[:, None] * np.cos(phi)[None, :],
                                             np.cos(theta)[:, None]), axis=-1)
    lobe = LOBE * np.clip(direction @ KEY_DIRECTION, 0.0, 1.0)[..., None] ** LOBE_POWER
    return mi.Bitmap((colour + lobe).astype(np.float32))


def _sky_light() -> dict:
    z_up = mi.ScalarTransform4f().rotate([1.0, 0.0, 0.0], 90.0)
    return {"type": "envmap", "bitmap": _sky(), "to_world": z_up, "scale": SKY_SCALE}


def _soft_box(target: np.ndarray, distance: float) -> dict:
    """A square facing the target from KEY_DIRECTION, bright enough that its reflection in water
    (2-3 % at these angles) is white."""
    centre = target + KEY_DISTANCE * distance * KEY_DIRECTION
    half = KEY_HALF_SIZE * distance
    up = [0.0, 0.0, 1.0] if abs(KEY_DIRECTION[2]) < 0.999 else [0.0, 1.0, 0.0]
    box = (mi.ScalarTransform4f().look_at(origin=centre.tolist(), target=target.tolist(), up=up)
           @ mi.ScalarTransform4f().scale([half, half, 1.0]))
    return {"type": "rectangle", "to_world": box,
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": KEY_RADIANCE}}}


def _camera(position: np.ndarray, target: np.ndarray, look: RenderSettings) -> dict:
    """A perspective camera, z up unless it looks straight up or down."""
    distance = float(np.linalg.norm(target - position))
    level = np.linalg.norm(np.cross(target - position, [0.0, 0.0, 1.0])) > 1e-6 * distance
    return {"type": "perspective", "fov": look.fov, "fov_axis": "x", "near_clip": 1e-3 * distance,
            "far_clip": 1e3 * distance,
            "to_world": mi.ScalarTransform4f().look_at(origin=position.tolist(), target=target.tolist(),
                                                       up=[0.0, 0.0, 1.0] if level else [0.0, 1.0, 0.0]),
            "film": {"type": "hdrfilm", "width": look.width, "height": look.height, "pixel_format": "rgba",
                     "rfilter": {"type": "gaussian"}},
            # stratified: a third less grain than independent samples at 16 spp; a count that does
            # not factor into a near-square grid is rounded up (32 -> 35)
            "sampler": {"type": "multijitter", "sample_count": look.spp}}


def _backdrop(height: int, width: int) -> np.ndarray:
    """A soft vertical grey gradient (linear RGB) behind the subject."""
    t = np.linspace(0.0, 1.0, height)[:, None, None]
    top, bottom = np.array([0.62, 0.66, 0.72]), np.array([0.30, 0.31, 0.33])
    return np.broadcast_to(top * (1 - t) + bottom * t, (height, width, 3))


def _srgb(linear: np.ndarray) -> np.ndarray:
    x = np.clip(linear, 0.0, 1.0)
    encoded = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.round(255.0 * encoded).astype(np.uint8)


def _passes(liquid: tuple[np.ndarray, np.ndarray], solids: dict[str, SolidMesh],
            camera: tuple[np.ndarray, np.ndarray], look: RenderSettings) -> tuple[dict, dict]:
    """The two scenes whose pictures add up to the frame.

    Through: everything under the sky alone, the water a dielectric that reflects and refracts it.
    Light that reaches a solid through the water comes from a light that fills the sky, so it stays
    smooth at a few dozen samples. Off: the soft box's reflection in the water and nothing else, the
    water a mirror with water's Fresnel reflectance (a conductor of index 1.33 and no absorption: the
    same reflectance, but every sample reflects instead of 1 in 30), the solids black but hiding
    what lies behind them. The soft box, in this scene only, gives the highlight without the
    fireflies its light would make through the water."""
    position, target = (np.asarray(v, dtype=np.float64) for v in camera)
    distance = float(np.linalg.norm(target - position))
    tile = tile_size(distance) if look.tile is None else look.tile
    sensor = _camera(position, target, look)
    through = {"type": "scene", "integrator": {"type": "path", "max_depth": MAX_DEPTH, "hide_emitters": True},
               "sensor": sensor, "sky": _sky_light()}
    # the reflection is the same at every sample of a pixel but for its edges: a quarter of the samples
    off_sensor = {**sensor, "sampler": {**sensor["sampler"], "sample_count": max(4, look.spp // 4)}}
    off = {"type": "scene", "integrator": {"type": "path", "max_depth": 2, "hide_emitters": True},
           "sensor": off_sensor, "key": _soft_box(target, distance)}
    black = mi.load_dict({"type": "diffuse", "reflectance": 0.0})
    for name, solid in solids.items():
        if len(solid.faces):
            through[f"solid_{name}"] = _solid_mesh(name, solid, look, tile)
            off[f"solid_{name}"] = _mesh(name, solid.vertices, solid.faces, black)
    if len(liquid[1]):
        through["liquid"] = _mesh("liquid", *liquid, mi.load_dict(
            {"type": "dielectric", "int_ior": WATER_IOR, "ext_ior": 1.0,
             "specular_transmittance": {"type": "rgb", "value": list(look.liquid_color)}}))
        off["liquid"] = _mesh("liquid", *liquid, mi.load_dict({"type": "conductor", "eta": WATER_IOR, "k": 0.0}))
    return through, off


def render_picture(liquid: tuple[np.ndarray, np.ndarray], solids: dict[str, SolidMesh],
                   camera: tuple[np.ndarray, np.ndarray], look: RenderSettings) -> np.ndarray:
    """The frame as an sRGB uint8 image (height, width, 3)."""
    through, off = _passes(liquid, solids, camera, look)
    rgba = np.array(mi.render(mi.load_dict(through)))
    rgb = rgba[..., :3] + np.array(mi.render(mi.load_dict(off)))[..., :3]
    rgb = rgb + (1.0 - rgba[..., 3:4]) * _backdrop(look.height, look.width)
    return _srgb(rgb)
