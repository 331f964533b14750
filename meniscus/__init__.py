"""meniscus: liquids with surface tension and wetting on triangle-mesh solids.

Each time step advances the fluid by minimising one objective over the particles' positions
(paper Eq. 8: inertia, a bulk term, cohesion and adhesion; meniscus.objective); solids enter only
through exact integrals over their triangles (meniscus.boundary). docs/layout.md maps the package.

`Scene` and `Simulation` are imported on first use: the simulation brings Warp, scipy and trimesh
(about a second on a 2-core CPU), which `meniscus --help`, `meniscus scenes` and the package's other
light parts do not need.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["Scene", "SceneError", "Simulation", "__version__"]

_LAZY = {"Scene": "meniscus.scene", "SceneError": "meniscus.scene", "Simulation": "meniscus.simulation"}

if TYPE_CHECKING:
    from meniscus.scene import Scene, SceneError
    from meniscus.simulation import Simulation


def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # looked up once
        return value
    raise AttributeError(f"module 'meniscus' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
