"""One frame as a picture with Mitsuba 3 (`scalar_rgb`: pip only, no display, no GPU).

The liquid is a smooth dielectric (water, IOR 1.33), the solids are diffuse with an albedo that
darkens where they are wet. A sky-like environment (pale zenith, white horizon, dark ground)
gives the water something to refract and reflect; a directional key light casts the shadows.
Neither has a small bright spot on purpose: a path that leaves a surface, passes through the
water and finds such a spot by chance is a firefly at low sample counts (a caustic that needs
thousands of samples per pixel). The environment is hidden from the camera and the picture is
laid over a quiet backdrop, so that lighting and background can each be what reads best.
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
KEY_DIRECTION = np.array([-1.2, -1.5, 2.4]) / np.linalg.norm([-1.2, -1.5, 2.4])  # towards the key light
KEY_IRRADIANCE = 1.5  # on a surface facing the key light; the sky gives about as much
SKY_SCALE = 0.5
ZENITH, HORIZON, GROUND = np.array([0.72, 0.8, 0.95]), np.array([1.0, 1.0, 1.0]), np.array([0.12, 0.11, 0.1])


@dataclass(frozen=True)
class SolidMesh:
    vertices: np.ndarray
    faces: np.ndarray
    wetness: np.ndarray | None = None


def _mesh(name: str, vertices: np.ndarray, faces: np.ndarray, bsdf: mi.BSDF,
          colors: np.ndarray | None = None) -> mi.Mesh:
    """Three vertices per face, so each corner has its own normal (smooth or creased, see normals.py)
    and, when given, its vertex's colour as the attribute "vertex_color"."""
    mesh = mi.Mesh(name, 3 * len(faces), len(faces), has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.asarray(vertices, dtype=np.float32)[faces].ravel()
    params["vertex_normals"] = corner_normals(vertices, faces).astype(np.float32).ravel()
    params["faces"] = np.arange(3 * len(faces), dtype=np.uint32)
    params.update()
    if colors is not None:
        mesh.add_attribute("vertex_color", 3, np.asarray(colors, dtype=np.float32)[faces].ravel())
    mesh.set_bsdf(bsdf)
    return mesh


def _liquid_bsdf(look: RenderSettings) -> mi.BSDF:
    return mi.load_dict({"type": "dielectric", "int_ior": WATER_IOR, "ext_ior": 1.0,
                         "specular_transmittance": {"type": "rgb", "value": list(look.liquid_color)}})


def _solid_mesh(name: str, solid: SolidMesh, look: RenderSettings) -> mi.Mesh:
    """A solid whose albedo is solid_color * (1 - wet_darkening * wetness), per vertex."""
    wetness = np.zeros(len(solid.vertices)) if solid.wetness is None else np.clip(solid.wetness, 0.0, 1.0)
    albedo = np.outer(1.0 - look.wet_darkening * wetness, look.solid_color)
    bsdf = mi.load_dict({"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_color"}})
    return _mesh(name, solid.vertices, solid.faces, bsdf, albedo)


@cache
def _sky(rows: int = 64) -> mi.Bitmap:
    """Latitude-longitude environment (z up once turned by _lights): pale zenith, white horizon, dark ground."""
    z = np.cos((np.arange(rows) + 0.5) * np.pi / rows)[:, None, None]
    up, down = np.clip(z, 0.0, 1.0) ** 0.5, np.clip(-z, 0.0, 1.0) ** 0.3
    colour = (1.0 - up - down) * HORIZON + up * ZENITH + down * GROUND
    return mi.Bitmap(np.repeat(colour, 2 * rows, axis=1).astype(np.float32))


def _lights() -> dict:
    z_up = mi.ScalarTransform4f().rotate([1.0, 0.0, 0.0], 90.0)
    return {
        "sky": {"type": "envmap", "bitmap": _sky(), "to_world": z_up, "scale": SKY_SCALE},
        "key": {"type": "directional", "direction": (-KEY_DIRECTION).tolist(),
                "irradiance": {"type": "rgb", "value": KEY_IRRADIANCE}},
    }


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


def render_picture(liquid: tuple[np.ndarray, np.ndarray], solids: dict[str, SolidMesh],
                   camera: tuple[np.ndarray, np.ndarray], look: RenderSettings) -> np.ndarray:
    """The frame as an sRGB uint8 image (height, width, 3)."""
    position, target = (np.asarray(v, dtype=np.float64) for v in camera)
    scene = {"type": "scene", "integrator": {"type": "path", "max_depth": MAX_DEPTH, "hide_emitters": True},
             "sensor": _camera(position, target, look), **_lights()}
    for name, solid in solids.items():
        if len(solid.faces):
            scene[f"solid_{name}"] = _solid_mesh(name, solid, look)
    if len(liquid[1]):
        scene["liquid"] = _mesh("liquid", *liquid, _liquid_bsdf(look))
    rgba = np.array(mi.render(mi.load_dict(scene)))
    rgb = rgba[..., :3] + (1.0 - rgba[..., 3:4]) * _backdrop(look.height, look.width)
    return _srgb(rgb)
