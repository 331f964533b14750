"""meniscus: liquids with surface tension and wetting on triangle-mesh solids.

The fluid is advanced by minimising a total energy over particle positions (inertia, a one-sided
bulk term and, in later modules, surface energies); solids enter only through exact surface
integrals over their triangles.
"""

__version__ = "0.1.0"

from meniscus.scene import Scene, SceneError  # noqa: E402
from meniscus.simulation import Simulation  # noqa: E402

__all__ = ["Scene", "SceneError", "Simulation", "__version__"]
