"""Scene files: schema, defaults, validation and one-line errors.

A scene is a TOML file (DESIGN.md). Every key is checked by pydantic models with unknown keys
forbidden; any problem becomes a `SceneError` whose message names the file, the key path and
what was expected, so the CLI can print one line and exit with code 2.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    field_validator,
    model_validator,
)


# meniscus.surface_units, meniscus.objective.bulk and meniscus.young_dupre are imported where a
# scene's surface tension is derived: they evaluate Warp functions, and reading, checking and listing
# scenes (meniscus scenes, --help) needs no Warp
if TYPE_CHECKING:
    from meniscus.young_dupre import InterfaceModel

Vec3 = tuple[float, float, float]
# TOML has types: a number is never read from a string or a boolean (Strict), an int is accepted as a float
Positive = Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)]
NonNegative = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
Finite = Annotated[float, Strict(), Field(allow_inf_nan=False)]
FiniteVec3 = tuple[Finite, Finite, Finite]


class SceneError(ValueError):
    """A problem with a scene or its inputs, phrased as one line for the user."""


class SceneWarning(UserWarning):
    """Something in a scene's inputs was repaired or is worth knowing; the run goes on."""


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False, validate_default=True)


DEVICES = "'cpu', 'cuda', 'cuda:N' or 'auto'"  # what simulation.device and --device accept


def is_device(name: str) -> bool:
    """Whether `name` is one of DEVICES."""
    return name in ("auto", "cpu", "cuda") or name.startswith("cuda:")


class SimulationSettings(_Table):
    particle_spacing: Positive = 0.005
    smoothing_ratio: Annotated[float, Strict(), Field(ge=1.5, le=4.0)] = 2.4
    rest_density: Positive = 1000.0
    gravity: FiniteVec3 = (0.0, 0.0, -9.81)
    frame_rate: Positive = 60.0
    frames: Annotated[int, Strict(), Field(ge=0)] = 120
    time_step: Positive = 0.001  # the largest step; smaller ones where the liquid is fast (solver.cfl)
    device: str = "auto"
    threads: Annotated[int, Strict(), Field(ge=0, le=1024)] = 0  # CPU threads; 0: one per core
    deterministic: Annotated[bool, Strict()] = True  # CUDA: bit-identical repeated runs (the CPU always is)
    graph: Literal["auto", "on", "off"] = "auto"  # steps captured as graphs and replayed: auto = on (meniscus.backend.graphs)

    @field_validator("device")
    @classmethod
    def _device(cls, v: str) -> str:
        if not is_device(v):
            raise ValueError(f"expected {DEVICES}, got {v!r}")
        return v


class SolverSettings(_Table):
    """The descent on positions and the velocity update (METHOD.md sections 1-2)."""

    max_iterations: Annotated[int, Strict(), Field(ge=1, le=1000)] = 40
    tolerance: Positive = 1.0e-4  # RMS preconditioned step, in units of d0
    # lambda of f = lambda/4 (s^2 - 1)^2 against compression, in Pa (expansion: meniscus.objective.bulk)
    bulk_stiffness: Positive = 2.0e5
    expansion_stiffness: NonNegative | None = None  # no longer used: it follows the surface tension; kept so old scenes load
    viscosity: Annotated[float, Strict(), Field(ge=0.0, le=1.0)] = 0.02  # XSPH factor
    # the adaptive time step: each frame's steps are short enough that the fastest particle, at its
    # speed by the frame's end under gravity, moves at most cfl kernel supports h per step; the
    # longest step is simulation.time_step, and a run that would need one below min_time_step stops
    cfl: Annotated[float, Strict(), Field(gt=0.0, le=1.0)] = 0.4
    min_time_step: Positive = 1.0e-5
    # when the triangles are integrated: at every descent iteration (exact), once a step, once a step
    # only where a particle has moved (when_moved), or every K >= 2 iterations, with a first-order
    # model of them in between (far cheaper on fine curved meshes); auto: every_step where every
    # solid stands still, exact where one moves (Scene.boundary_update)
    boundary_update: str | int = "auto"

    @field_validator("boundary_update", mode="before")
    @classmethod
    def _boundary_update(cls, v: Any) -> str | int:
        if v in ("auto", "every_iteration", "every_step", "when_moved") or (type(v) is int and 2 <= v <= 1000):
            return v
        raise ValueError("expected 'auto', 'every_iteration', 'every_step', 'when_moved' or a whole number of "
                         "iterations from 2 to 1000")


class HealthSettings(_Table):
    """When a run counts as unstable and stops (meniscus.health)."""

    max_motion_per_step: Positive = 1.0  # no longer used: the time step adapts instead (solver.cfl); kept so old scenes load
    max_compression: Positive = 1.0  # largest rho / rho0 - 1 (a block thrown at a wall at 7 m/s reaches 0.51)


class OutputSettings(_Table):
    checkpoint_every: Annotated[int, Strict(), Field(ge=0)] = 10  # frames between checkpoints; 0: none


Fraction = Annotated[float, Strict(), Field(ge=0.0, le=1.0)]
Color = tuple[Fraction, Fraction, Fraction]
Pixels = Annotated[int, Strict(), Field(ge=8, le=8192)]


class RenderSettings(_Table):
    """`meniscus render` (meniscus.render): camera, picture size, samples and colours."""

    camera_position: FiniteVec3 | None = None  # None: framing every solid and the fluid of all frames
    camera_target: FiniteVec3 | None = None  # None: the centre of that framing
    fov: Annotated[float, Strict(), Field(gt=1.0, lt=170.0)] = 35.0  # horizontal field of view, degrees
    width: Pixels = 960
    height: Pixels = 540
    spp: Annotated[int, Strict(), Field(ge=1, le=65536)] = 64  # samples per pixel
    liquid_color: Color = (0.92, 0.97, 1.0)  # tint of the light passing into or out of the liquid
    solid_color: Color = (0.66, 0.63, 0.58)  # dry albedo of the solids
    wet_darkening: Fraction = 0.5  # share of the albedo lost where wetness is 1
    tile: NonNegative | None = None  # side of the solids' checker tiles in metres; 0: plain; None: from the camera's distance


COLOUR_SUPPORT = 0.75  # default colour kernel support in h: Psi's Fourier content negligible at the lattice scale (docs/method.md)
WIDEST_COLOUR_SUPPORT = 0.8


class SurfaceTension(_Table):
    """kappa_f of paper Eq. 8 (dimensionless; K_f = kappa_f rho0 d0^4 / (1 ms)^2, docs/method.md),
    or sigma in N/m, turned into kappa_f by the flat-surface energy at the scene's resolution."""

    cohesion: NonNegative | None = None
    sigma: NonNegative | None = None
    # support of the colour kernel W_c, in units of h; the pair kernel Psi of cohesion and adhesion
    # reaches twice it. Narrower than the default, Psi keeps Fourier content at the particle spacing
    # and the arrangement acts as a soft solid (contact lines pin, drops ring fast: docs/method.md)
    colour_support: Annotated[float, Strict(), Field(ge=0.5, le=WIDEST_COLOUR_SUPPORT)] = COLOUR_SUPPORT

    @model_validator(mode="after")
    def _one_of(self) -> "SurfaceTension":
        if self.cohesion is not None and self.sigma is not None:
            raise ValueError("give 'cohesion' or 'sigma', not both")
        return self


class FluidBlock(_Table):
    shape: Literal["sphere", "box", "mesh"]
    center: FiniteVec3 = (0.0, 0.0, 0.0)
    radius: Positive | None = None
    size: tuple[Positive, Positive, Positive] | None = None
    mesh: str | None = None
    particles: Annotated[int, Strict(), Field(ge=1)] | None = None  # sphere: exactly this many, nearest the centre
    velocity: FiniteVec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _shape_keys(self) -> "FluidBlock":
        need = {"sphere": "radius", "box": "size", "mesh": "mesh"}[self.shape]
        if self.shape == "sphere" and self.particles is not None:
            return self
        if getattr(self, need) is None:
            raise ValueError(f"{need}: missing; shape {self.shape!r} needs the key '{need}'")
        return self


class Keyframe(_Table):
    """Where a moving solid is at `time`: a rigid motion applied after its placement, about its pivot."""

    time: NonNegative
    translation: FiniteVec3 = (0.0, 0.0, 0.0)
    rotation: FiniteVec3 = (0.0, 0.0, 0.0)  # degrees, x then y then z


class Solid(_Table):
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$", max_length=100)] | None = None  # file name
    shape: Literal["plane", "box", "sphere", "cylinder", "face"] | None = None  # face: the built-in head
    mesh: str | None = None
    size: tuple[Positive, ...] | None = None  # plane [x, y]; box [x, y, z]
    radius: Positive | None = None
    height: Positive | None = None
    segments: Annotated[int, Strict(), Field(ge=1, le=2000)] = 1  # plane/box: grid cells per side; sphere: subdivisions
    container: Annotated[bool, Strict()] = False  # a closed mesh whose inside holds the fluid (the solid is outside)
    adhesion: NonNegative | None = None  # kappa_s of this solid (same units as cohesion); default 0
    contact_angle: Annotated[float, Strict(), Field(gt=0.0, lt=180.0)] | None = None  # degrees, instead of adhesion
    translation: FiniteVec3 = (0.0, 0.0, 0.0)
    rotation: FiniteVec3 = (0.0, 0.0, 0.0)
    scale: Positive | tuple[Positive, Positive, Positive] = 1.0
    motion: list[Keyframe] = Field(default_factory=list)  # keyframes, linear in time (rotations by slerp)
    pivot: FiniteVec3 | None = None  # centre of the keyframed rotations; default: the placed mesh's centre
    mesh_sequence: str | None = None  # a deforming mesh: file pattern with {frame}, e.g. "wave/{frame:04d}.obj"
    sequence_rate: Positive | None = None  # mesh_sequence files per second; default: simulation.frame_rate
    # tangential drag: the share of the slip along the solid that a step of simulation.time_step removes
    # within d0 of it (shorter steps remove less each, the same per unit time): 0 slip, 1 no-slip
    friction: Annotated[float, Strict(), Field(ge=0.0, le=1.0)] = 0.0
    # particle spacings by which the simulated surface may depart from the mesh: flat regions merged, curved
    # ones simplified (fewer triangles; meniscus.flat_patches, meniscus.simplification)
    flat_tolerance: Annotated[float, Strict(), Field(ge=0.0, le=0.1)] = 0.001
    wetness: Annotated[bool, Strict()] = False  # track per-vertex wetness, written per frame in solids/NAME/
    drying_time: Positive = 10.0  # seconds for wetness to fall to 1/e once nothing touches it

    @model_validator(mode="after")
    def _source(self) -> "Solid":
        if sum(x is not None for x in (self.shape, self.mesh, self.mesh_sequence)) != 1:
            raise ValueError("give exactly one of 'shape', 'mesh' or 'mesh_sequence'")
        if self.mesh_sequence is not None and self.motion:
            raise ValueError("motion: a mesh_sequence moves by its files; give one or the other")
        times = [k.time for k in self.motion]
        if times != sorted(times) or len(set(times)) != len(times):
            raise ValueError(f"motion: keyframe times must increase, got {times}")
        if self.adhesion is not None and self.contact_angle is not None:
            raise ValueError("give 'adhesion' or 'contact_angle', not both")
        sizes = {"plane": 2, "box": 3}
        if self.shape in sizes and self.size is not None and len(self.size) != sizes[self.shape]:
            raise ValueError(f"size: a {self.shape}'s 'size' has {sizes[self.shape]} numbers")
        return self


class Emitter(_Table):
    """A disc nozzle: layers of lattice particles, d0 apart along `direction`, enter at `speed`."""

    center: FiniteVec3
    direction: FiniteVec3 = (0.0, 0.0, -1.0)
    radius: Positive
    speed: Positive
    start: NonNegative = 0.0
    stop: Positive | None = None  # seconds; default: until the run ends
    particles: Annotated[int, Strict(), Field(ge=1, le=10_000_000)] | None = None  # budget; default: all it can make

    @field_validator("direction")
    @classmethod
    def _direction(cls, v: Vec3) -> Vec3:
        if math.hypot(*v) < 1e-12:
            raise ValueError("expected a non-zero direction")
        return v

    @model_validator(mode="after")
    def _times(self) -> "Emitter":
        if self.stop is not None and self.stop <= self.start:
            raise ValueError(f"stop: must come after start ({self.start:g} s), got {self.stop:g}")
        return self


class Sink(_Table):
    """Removes particles once a frame: a box (those outside it, or inside with remove = "inside")
    or a plane (those behind it: the normal points into the region that is kept)."""

    shape: Literal["box", "plane"]
    center: FiniteVec3 = (0.0, 0.0, 0.0)  # box centre, or a point of the plane
    size: tuple[Positive, Positive, Positive] | None = None
    normal: FiniteVec3 = (0.0, 0.0, 1.0)
    remove: Literal["outside", "inside"] = "outside"

    @model_validator(mode="after")
    def _shape_keys(self) -> "Sink":
        if self.shape == "box" and self.size is None:
            raise ValueError("size: missing; a box sink needs the key 'size'")
        if self.shape == "plane" and math.hypot(*self.normal) < 1e-12:
            raise ValueError("normal: expected a non-zero normal")
        return self


class Domain(_Table):
    """The box the simulation keeps: a particle outside it at a frame's end is removed and counted.
    Without a [domain] table: the box around every solid, fluid block and emitter, padded on each side
    by its largest extent."""

    min: FiniteVec3
    max: FiniteVec3

    @model_validator(mode="after")
    def _ordered(self) -> "Domain":
        if any(lo >= hi for lo, hi in zip(self.min, self.max)):
            raise ValueError(f"expected min below max on every axis, got min {list(self.min)} and max {list(self.max)}")
        return self


class SceneModel(_Table):
    simulation: SimulationSettings = SimulationSettings()
    solver: SolverSettings = SolverSettings()
    surface_tension: SurfaceTension = SurfaceTension()
    health: HealthSettings = HealthSettings()
    output: OutputSettings = OutputSettings()
    render: RenderSettings = RenderSettings()
    fluid: list[FluidBlock] = Field(default_factory=list)
    solid: list[Solid] = Field(default_factory=list)
    emitter: list[Emitter] = Field(default_factory=list)
    sink: list[Sink] = Field(default_factory=list)
    domain: Domain | None = None

    @model_validator(mode="after")
    def _has_fluid(self) -> "SceneModel":
        if not self.fluid and not self.emitter:
            raise ValueError("a scene needs at least one [[fluid]] block or [[emitter]]")
        names = [s.name for s in self.solid if s.name is not None]
        if len(set(names)) != len(names):
            raise ValueError(f"solid names must differ (each is a file name in solids/): {names}")
        return self


def _known_keys(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def _location(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    model: type[BaseModel] | None = SceneModel
    for part in loc:
        if model is None or isinstance(part, int):
            continue
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        ann = field.annotation
        args = getattr(ann, "__args__", ()) or ()
        candidates = [ann, *args]
        model = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
    return model


def _tuple_length(loc: tuple[Any, ...]) -> int | None:
    """How many items the field at `loc` (a fixed-length tuple such as a vector or a colour) holds."""
    model = _model_at(loc[:-1]) if loc else None
    field = None if model is None else model.model_fields.get(str(loc[-1]))
    if field is None:
        return None
    for candidate in (field.annotation, *(getattr(field.annotation, "__args__", ()) or ())):
        args = getattr(candidate, "__args__", None)
        if getattr(candidate, "__origin__", None) is tuple and args and Ellipsis not in args:
            return len(args)
    return None


def describe_error(first: dict[str, Any], within: tuple[str, ...] = ()) -> tuple[tuple[Any, ...], str]:
    """The key path and the message of one pydantic error (of SceneModel, or of its table at `within`,
    e.g. ("render",)), with a list of the wrong length said as such ('expected 3 numbers') instead of
    as its first missing item or as too long."""
    loc, msg = tuple(first["loc"]), first["msg"]
    got = first.get("input")
    if first["type"] in ("missing", "too_long", "too_short") and isinstance(got, list | tuple):
        # a list of the wrong length: pydantic names its first missing item, or the list as too long
        field_loc = loc[:-1] if first["type"] == "missing" and loc and isinstance(loc[-1], int) else loc
        length = _tuple_length((*within, *field_loc))
        if length is not None:
            return field_loc, f"expected {length} numbers"
    return loc, msg


def format_validation_error(source: str, err: ValidationError) -> str:
    """The first problem of a pydantic error as 'file: key: what was expected'."""
    first = err.errors()[0]
    loc, msg = describe_error(first)
    where = _location(loc)
    if first["type"] == "extra_forbidden":
        parent = _model_at(loc[:-1])
        hint = ""
        if parent is not None:
            close = difflib.get_close_matches(str(loc[-1]), _known_keys(parent), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
        return f"{_blame(source, where)}: unknown key{hint}"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
        # a check across keys names the key it is about as "key: ..." (see FluidBlock, Solid)
        key, _, rest = msg.partition(": ")
        model = _model_at(loc)
        if rest and model is not None and key in model.model_fields:
            where, msg = f"{where}.{key}" if loc else key, rest
    got = first.get("input")
    got_txt = "" if isinstance(got, dict) or f"got {got!r}" in msg else f" (got {got!r})"
    return f"{_blame(source, where)}: {msg}{got_txt}"


def _blame(source: str, where: str) -> str:
    """'file: key', or '--set key' for a value the command line gave."""
    return f"{source} {where}" if source == "--set" else f"{source}: {where}"


def _blamed(source: str, overrides: list[str], err: ValidationError) -> str:
    """Who gave the bad value: '--set' when the key (or a key inside it) came from the command line's
    --set, else the scene file."""
    loc = [str(p) for p in err.errors()[0]["loc"]]
    for text in overrides:
        path = [str(p) for p in parse_override(text)[0]]
        if loc[: len(path)] == path or (err.errors()[0]["type"] != "extra_forbidden" and path[: len(loc)] == loc):
            return "--set"
    return source


def parse_override(text: str) -> tuple[list[str | int], Any]:
    """Parse 'a.b[0].c=value' (or 'a.b.0.c=value'); the value is read as TOML, else as a string."""
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected key.path=value")
    key, raw = text.split("=", 1)
    path: list[str | int] = []
    for part in key.replace("[", ".").replace("]", "").split("."):
        if part == "":
            continue
        path.append(int(part) if part.isdigit() else part)
    if not path:
        raise SceneError(f"--set {text!r}: empty key path")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return path, value


def apply_override(data: dict[str, Any], path: list[str | int], value: Any, text: str) -> None:
    node: Any = data
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise SceneError(f"--set {text!r}: index [{part}] does not exist")
            node = node[part]
        else:
            if not isinstance(node, dict):
                raise SceneError(f"--set {text!r}: '{part}' is not a table")
            node = node.setdefault(part, [] if isinstance(nxt, int) else {})
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise SceneError(f"--set {text!r}: index [{last}] does not exist")
        node[last] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise SceneError(f"--set {text!r}: '{last}' is not inside a table")


BUILT_IN_SCENES = Path(__file__).parent / "scenes"  # shipped in the package: found by name from any folder


def built_in_scenes() -> dict[str, Path]:
    """The scenes shipped with meniscus, by name (the file's stem: "droplet", "teardrops", ...)."""
    return {path.stem: path for path in sorted(BUILT_IN_SCENES.glob("*.toml"))}


def scene_description(path: str | Path) -> str:
    """A scene file's first sentence of its leading comment (the lines starting with '#' before any
    setting): what `meniscus scenes` prints. Empty when the file starts with a setting."""
    lines = []
    for line in Path(path).read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    end = re.search(r"(?<!Fig)\.\s+(?=[A-Z])", text)  # "Paper Fig. 2 set-up: ..." is one sentence
    return text if end is None else text[:end.start() + 1]


def find_scene(scene: str | Path) -> Path:
    """The scene file that `scene` names: a file that exists wins, else the built-in scene of that name
    (a folder of that name is no scene: `meniscus run droplet --out droplet`, run twice, is the droplet).

    A bare word that is neither raises SceneError listing the built-in names; a path that does not
    exist is left for Scene.load to report as a file it cannot read."""
    path = Path(scene)
    if path.is_file():
        return path
    shipped = built_in_scenes()
    if str(scene) in shipped:
        return shipped[str(scene)]
    if path.name == str(scene) and not path.suffix:
        close = difflib.get_close_matches(str(scene), list(shipped), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise SceneError(f"{scene}: no such scene file, and not a built-in scene ({hint}the built-in ones: "
                         f"{', '.join(shipped)}; see `meniscus scenes`)")
    return path


class Scene:
    """A validated scene: its settings and the folder that relative paths start from."""

    def __init__(self, model: SceneModel, base_dir: Path, source: str = "<scene>") -> None:
        self.model = model
        self.base_dir = base_dir
        self.source = source

    @classmethod
    def load(cls, path: str | Path, overrides: list[str] | None = None, check_files: bool = True) -> "Scene":
        """`path`: a scene file, or the name of a built-in scene ("droplet"; see find_scene).

        check_files=False reads the settings of a run's scene.toml whose input meshes may have moved."""
        path = find_scene(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise SceneError(f"{path}: cannot read the scene file ({exc.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: not valid TOML: {exc}") from None
        return cls.from_dict(data, base_dir=path.parent, source=str(path), overrides=overrides, check_files=check_files)

    @classmethod
    def from_dict(
        cls,
        data: dict[str, Any],
        base_dir: str | Path = ".",
        source: str = "<scene>",
        overrides: list[str] | None = None,
        check_files: bool = True,
    ) -> "Scene":
        data = _deep_copy(data)
        for text in overrides or []:
            path, value = parse_override(text)
            apply_override(data, path, value, text)
        try:
            model = SceneModel.model_validate(data)
        except ValidationError as err:
            raise SceneError(format_validation_error(_blamed(source, overrides or [], err), err)) from None
        scene = cls(model, Path(base_dir), source)
        if check_files:
            scene._check_paths()
        scene._check_time_steps()
        scene._check_contact_angles()
        return scene

    def _check_time_steps(self) -> None:
        smallest, largest = self.model.solver.min_time_step, self.model.simulation.time_step
        if smallest > largest:
            raise SceneError(f"{self.source}: solver.min_time_step: expected at most simulation.time_step = "
                             f"{largest:g} s (got {smallest:g})")

    def _check_contact_angles(self) -> None:
        for i in range(len(self.model.solid)):
            self.solid_adhesion(i)

    def solid_adhesion(self, index: int) -> float:
        """kappa_s of solid `index`: its `adhesion`, or the one its `contact_angle` calls for."""
        spec = self.model.solid[index]
        if spec.contact_angle is None:
            return spec.adhesion or 0.0
        cohesion = self.cohesion
        if cohesion <= 0.0:
            raise SceneError(f"{self.source}: solid[{index}].contact_angle: needs [surface_tension] cohesion > 0")
        try:
            return self.interfaces.adhesion_for(spec.contact_angle) / self.surface_unit
        except ValueError as exc:
            raise SceneError(f"{self.source}: solid[{index}].contact_angle: {exc} (got {spec.contact_angle})") from None

    def warn_about_unused_keys(self) -> None:
        """A SceneWarning for a key that is accepted for old scene files but no longer has an effect."""
        if self.model.health.max_motion_per_step != HealthSettings().max_motion_per_step:
            warnings.warn(f"{self.source}: health.max_motion_per_step no longer has an effect: fast liquid no longer "
                          "stops a run, the time step adapts to it (solver.cfl, solver.min_time_step)", SceneWarning,
                          stacklevel=2)
        if self.model.solver.expansion_stiffness is not None:
            warnings.warn(f"{self.source}: solver.expansion_stiffness no longer has an effect: the interior resists "
                          "expanding as strongly as the tension of its own surface needs (docs/method.md)",
                          SceneWarning, stacklevel=2)

    def warn_about_contact_angles(self) -> None:
        """A SceneWarning for each requested angle at which a drop does not hold at this resolution
        (meniscus.young_dupre.InterfaceModel.drop_holds): the liquid leaves it for the solid."""
        for i, spec in enumerate(self.model.solid):
            if spec.contact_angle is None or spec.contact_angle >= 90.0:
                continue
            model = self.interfaces
            if not model.drop_holds(model.adhesion_for(spec.contact_angle)):
                warnings.warn(f"{self.source}: solid[{i}].contact_angle = {spec.contact_angle:g}: below "
                              f"{model.smallest_angle():.0f} degrees a drop does not hold at this particle spacing: "
                              "particles leave it one by one for the solid, or it spreads as a film a particle or two "
                              "thick (docs/method.md, \"Contact angles\")", SceneWarning, stacklevel=2)

    def _check_paths(self) -> None:
        for kind, items in (("fluid", self.model.fluid), ("solid", self.model.solid)):
            for i, item in enumerate(items):
                if item.mesh is not None and not self.resolve(item.mesh).is_file():
                    raise SceneError(f"{self.source}: {kind}[{i}].mesh: file not found: {self.resolve(item.mesh)}")
        for i, solid in enumerate(self.model.solid):
            if solid.mesh_sequence is not None:
                first = self.sequence_file(i, 0)
                if not first.is_file():
                    raise SceneError(f"{self.source}: solid[{i}].mesh_sequence: its first file is missing: {first}")

    def sequence_file(self, index: int, frame: int) -> Path:
        """File `frame` of solid `index`'s mesh_sequence."""
        pattern = self.model.solid[index].mesh_sequence or ""
        try:
            if "{frame" not in pattern:
                raise ValueError(pattern)
            return self.resolve(pattern.format(frame=frame))
        except (KeyError, IndexError, ValueError):
            raise SceneError(f"{self.source}: solid[{index}].mesh_sequence: expected a pattern with {{frame}}, "
                             f"e.g. 'wave/{{frame:04d}}.obj', got {pattern!r}") from None

    def resolve(self, relative: str) -> Path:
        p = Path(relative)
        return p if p.is_absolute() else (self.base_dir / p)

    # Derived quantities used throughout the solver.
    @property
    def spacing(self) -> float:
        return self.model.simulation.particle_spacing

    @property
    def boundary_update(self) -> str | int:
        """solver.boundary_update with "auto" resolved: "every_step" where every solid stands still
        (the triangles integrated once a step, at its start, and modelled to first order for the
        trials: on a fine mesh the integrals dominate a step), "every_iteration" where a solid
        moves (the per-step model measurably lags a moving wall). docs/method.md gives the figures."""
        update = self.model.solver.boundary_update
        if update != "auto":
            return update
        moving = any(s.motion or s.mesh_sequence is not None for s in self.model.solid)
        return "every_iteration" if moving else "every_step"

    @property
    def expansion_held(self) -> float:
        """The deficit up to which the interior is held in full (meniscus.objective.bulk)."""
        from meniscus.objective.bulk import HELD

        return HELD

    @property
    def _cohesive_sigma(self) -> float:
        """The cohesion's share of sigma, N/m. Given sigma, it solves
        sigma_c + (the bulk term's surface energy at the stiffness sigma_c sets) = sigma. The
        stiffness is proportional to sigma_c (meniscus.objective.bulk.expansion_stiffness) and the
        bulk term's energy to the stiffness (each of its parts carries mu), so the second term is
        sigma_c times its value at sigma_c = 1 N/m, and sigma_c = sigma / (1 + that value)."""
        st = self.model.surface_tension
        if st.sigma is None:
            return (st.cohesion or 0.0) * self._sigma_per_kappa
        return st.sigma / (1.0 + self._bulk_sigma(1.0))

    def _bulk_sigma(self, cohesive_sigma: float) -> float:
        """The bulk term's own surface energy (N/m) at the window a cohesion of this sigma sets."""
        from meniscus.objective.bulk import HELD, expansion_stiffness
        from meniscus.surface_units import expansion_sigma

        return expansion_sigma(self.spacing, self.support, expansion_stiffness(cohesive_sigma, self.spacing), HELD)

    @property
    def _sigma_per_kappa(self) -> float:
        from meniscus.surface_units import sigma_per_kappa

        sim = self.model.simulation
        return sigma_per_kappa(self.spacing, self.psi_support / self.spacing, sim.rest_density)

    @property
    def interfaces(self) -> InterfaceModel:
        """The model's interface energies, from which `contact_angle` is turned into adhesion."""
        from meniscus.young_dupre import InterfaceModel, shared

        return shared(InterfaceModel(self.spacing, self.support, self.psi_support, self.model.simulation.rest_density,
                                     self.model.solver.bulk_stiffness, self.expansion_stiffness, self.expansion_held,
                                     self.cohesion * self.surface_unit))

    @property
    def expansion_stiffness(self) -> float:
        """mu of meniscus.objective.bulk: what holds the interior against the tension of its surface."""
        from meniscus.objective.bulk import expansion_stiffness

        return expansion_stiffness(self._cohesive_sigma, self.spacing)

    @property
    def support(self) -> float:
        return self.model.simulation.smoothing_ratio * self.spacing

    @property
    def cohesion(self) -> float:
        """kappa_f: as given, or from sigma (N/m) through meniscus.surface_units."""
        st = self.model.surface_tension
        if st.sigma is not None:
            return self._cohesive_sigma / self._sigma_per_kappa
        return st.cohesion or 0.0

    @property
    def sigma(self) -> float:
        """The liquid's surface tension, N/m: cohesion's and the bulk term's own (meniscus.surface_units)."""
        st = self.model.surface_tension
        if st.sigma is not None:
            return st.sigma
        return self._cohesive_sigma + self._bulk_sigma(self._cohesive_sigma)

    @property
    def psi_support(self) -> float:
        """Support of the cohesion pair kernel Psi: twice the colour kernel's (h at colour support h/2)."""
        return 2.0 * self.model.surface_tension.colour_support * self.support

    @property
    def surface_unit(self) -> float:
        """K0 = rho0 d0^4 / dt_ref^2 (J/m), dt_ref = 1 ms: a surface coefficient kappa means K = kappa K0.

        Eq. 8 weighs the surface terms against 1/2 |x - x*|^2 / d0^2; multiplied by m d0^2 / dt^2
        it becomes the SI objective, so the paper's kappa maps to K = kappa K0 at the paper's
        1 ms step. Fixing dt_ref keeps the physics independent of the step a user picks.
        """
        from meniscus.surface_units import REFERENCE_STEP

        return self.model.simulation.rest_density * self.spacing**4 / REFERENCE_STEP**2

    @property
    def frame_dt(self) -> float:
        return 1.0 / self.model.simulation.frame_rate

    @property
    def substeps(self) -> int:
        return max(1, math.ceil(self.frame_dt / self.model.simulation.time_step - 1e-9))

    def resolved_dict(self) -> dict[str, Any]:
        """The scene with every default filled in and mesh paths made absolute (for scene.toml)."""
        data = self.model.model_dump(mode="json", exclude_none=True)
        for kind in ("fluid", "solid"):
            for item in data.get(kind, []):
                for key in ("mesh", "mesh_sequence"):
                    if key in item:
                        item[key] = str(self.resolve(item[key]).absolute())
        return data


def _deep_copy(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _deep_copy(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_deep_copy(v) for v in obj]
    return obj
