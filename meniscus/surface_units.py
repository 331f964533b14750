"""sigma (N/m) <-> kappa_f: the surface tension that a cohesion coefficient gives at a resolution.

The cohesion energy is K_f/2 V0^2 sum_ij Psi(r_ij) with K_f = kappa_f rho0 d0^4 / dt_ref^2
(meniscus.scene.Scene.surface_unit). Its value per area of a flat lattice surface is the effective
surface tension: this module sums it for a lattice half-space (the energy a particle layer at
depth k loses to its missing neighbours), once per (spacing, smoothing ratio, density), in numpy.
validation/surface_energy.py measures the same quantity on finite slabs with the solver itself.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from meniscus.objective.bulk import expansion_energy
from meniscus.kernels import lattice_weights
from meniscus.surface_tables import PSI
from meniscus.backend.warp_start import init_warp

REFERENCE_STEP = 1.0e-3  # s: a coefficient kappa means K = kappa rho0 d0^4 / REFERENCE_STEP^2


def psi_numpy(q: np.ndarray) -> np.ndarray:
    """psi(q) from the same tables the kernels use (q = r/h)."""
    q = np.asarray(q, dtype=np.float64)
    x = np.clip(q, 0.0, 1.0) * 4.0
    k = np.minimum(x.astype(int), 3)
    t = x - k
    coeffs = np.asarray(PSI)[k]  # (..., COLUMNS)
    out = np.zeros_like(q)
    for m in range(coeffs.shape[-1] - 1, -1, -1):
        out = out * t + coeffs[..., m]
    return np.where(q < 1.0, out, 0.0)


@lru_cache(maxsize=16)
def sigma_per_kappa(spacing: float, smoothing_ratio: float, rest_density: float) -> float:
    """Surface tension (N/m) per unit kappa_f for a cubic lattice at `spacing`.

    `smoothing_ratio` is Psi's support over the spacing: 2 colour_support h/d0 (h/d0 at colour
    support h/2) (Psi(r) = psi(r/h_psi)/h_psi^5 for every colour support)."""
    h = smoothing_ratio * spacing
    n = int(np.ceil(smoothing_ratio)) + 1
    k = np.arange(-n, n + 1)
    g = np.array(np.meshgrid(k, k, k, indexing="ij")).reshape(3, -1).T * spacing
    r = np.linalg.norm(g, axis=1)
    pair = psi_numpy(r / h) / h**5
    pair[r == 0] = 0.0
    unit = rest_density * spacing**4 / REFERENCE_STEP**2
    weight = 0.5 * unit * spacing**6  # K V0^2 / 2 per ordered pair, for kappa = 1
    # a particle in layer d (0 = outermost) misses the neighbours whose layer offset exceeds d
    missing = sum(pair[g[:, 2] / spacing > d].sum() for d in range(n + 1))
    return float(-weight * missing / spacing**2)


@lru_cache(maxsize=16)
def expansion_sigma(spacing: float, support: float, expansion: float, held: float) -> float:
    """The surface energy (N/m) of the bulk term's resistance to expansion (meniscus.objective.bulk)
    on the same flat lattice surface: each layer's density deficit beyond a uniform liquid's at its
    depth (meniscus.objective.uniform_deficit), the energy V0 f it keeps, per area."""
    from meniscus.objective.uniform_deficit import deficit_numpy, deficit_table

    if expansion == 0.0:
        return 0.0
    init_warp()  # expansion_energy is a Warp function: Warp starts quietly, as for a simulation
    offsets, w = lattice_weights(spacing, support)
    step, table = deficit_table(support, spacing)
    total = 0.0
    for depth in range(int(np.ceil(support / spacing)) + 1):
        present = offsets[:, 2] <= depth  # the neighbours above the surface are missing
        deficit = w[~present].sum() / w.sum()
        moment = abs((w * offsets[:, 2])[present].sum()) / w.sum() * spacing / support  # |b| / h
        beyond = max(deficit - float(deficit_numpy(np.array([moment]), step, table)[0][0]), 0.0)
        total += expansion_energy(float(beyond), float(expansion), float(held)) * spacing**3
    return total / spacing**2
