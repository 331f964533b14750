"""meniscus: liquids with surface tension and wetting on triangle-mesh solids.

Each time step advances the fluid by minimising one objective over the particles' positions
(paper Eq. 8: inertia, a bulk term, cohesion and adhesion; meniscus.objective); solids enter only
through exact integrals over their triangles (meniscus.boundary). docs/layout.md maps the package.
"""

__version__ = "0.1.0"

from meniscus.scene import Scene, SceneError  # noqa: E402
from meniscus.simulation import Simulation  # noqa: E402

__all__ = ["Scene", "SceneError", "Simulation", "__version__"]
