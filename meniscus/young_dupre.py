"""Contact angle <-> adhesion from Young-Dupre on the model's own interface energies.

A requested `contact_angle` is turned into the solid's kappa_s by Young's law,
cos(theta) = (gamma_sv - gamma_sl) / gamma_lv, with the energies per area of the model itself
(docs/method.md, "Contact angles"): gamma_lv of a free face, gamma_sl of a face resting on a flat
solid with adhesion K_s, gamma_sv = 0 (the energy leaves out the solid's own |grad c_s|^2 part).
Each face is a slab of cubic-lattice layers, periodic along the face, whose layer heights relax to
the energy's minimum (by symmetry a lattice slab relaxes in z alone): the first layer on a solid
sits where the solid's share of the density, the compression it causes and the adhesion balance,
which an unrelaxed lattice misses. Per particle the energy is that of the simulation,

    e_k = V0 f(rho_k, rho_fluid,k + rho0 D(|b_k| / h)) + K_f V0^2 / 2 sum_j Psi(r_kj) + V0 K_s Phi_Psi(z_k),
    rho_k = m sum_j W(r_kj) + rho0 Phi_W(z_k),   b_k = V sum_j W(r_kj) (z_j - z_k),

with Phi_W, Phi_Psi the kernels' integrals over the half-space under the face (a radial Gauss
quadrature here, an independent route to what meniscus.boundary integrates triangle by triangle)
and D the uniform liquid's deficit at the layer's depth (meniscus.objective.uniform_deficit), read
from the same table as the kernels read it, its gradient included in the relaxation.
Everything is numpy (and scipy's minimisers), so the mapping follows each scene's own sigma,
spacing and bulk window instead of a table measured for one scene. What a scene asks of it (the
adhesion for an angle, whether a drop holds) is kept on disk between runs (meniscus.io.result_cache),
and scipy is imported only when something must be computed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from meniscus.io.result_cache import ResultCache, kept
from meniscus.kernels import lattice_correction, spline_w_numpy
from meniscus.objective.bulk import BINDING_PER_WINDOW, BOUND
from meniscus.objective.uniform_deficit import deficit_numpy, deficit_table
from meniscus.surface_units import psi_numpy

LAYERS = 16  # slab thickness in layers: the faces' relaxations do not reach each other
FILM_LAYERS = 4  # films up to this thickness are weighed against the bare solid (smallest_angle)
GAP = 1.0e-3  # in d0: no particle comes nearer the solid than the collision gap (meniscus.collision)
# the code the kept results depend on: a change to any of these files starts a new cache file
RESULTS = ResultCache("interfaces", ("meniscus.young_dupre", "meniscus.kernels", "meniscus.objective.bulk",
                                     "meniscus.objective.uniform_deficit", "meniscus.surface_units",
                                     "meniscus.surface_tables"))


def _half_space(f, support: float, z: np.ndarray) -> np.ndarray:
    """int over {z' < 0} of f(|x - y|) dy for x at height z >= 0: 2 pi int_z^R f(r) r (r - z) dr,
    by an 8-point Gauss rule on each of 32 pieces (f is a piecewise polynomial of low degree)."""
    nodes, weights = np.polynomial.legendre.leggauss(8)
    zz = np.minimum(z, support)[:, None, None]
    t = np.linspace(0.0, 1.0, 33)
    edges = zz + (support - zz) * t[None, :, None]
    a, b = edges[:, :-1], edges[:, 1:]
    r = 0.5 * (a + b) + 0.5 * (b - a) * nodes
    return 2 * math.pi * (0.5 * (b - a) * weights * f(r) * r * (r - zz)).sum(axis=(1, 2))


def bulk_numpy(rho: np.ndarray, rho_fluid: np.ndarray, rho0: float, stiffness: float, mu: float, held: float,
               binding_per_window: float = BINDING_PER_WINDOW):
    """f of meniscus.objective.bulk (per unit volume) in numpy, with its derivatives in rho and in
    rho_fluid: for the slab relaxations here and the studies' periodic boxes (binding_per_window:
    B / (mu HELD), another only to measure what the binding is for)."""
    s = np.maximum(rho / rho0, 1.0)
    d = np.maximum(1.0 - rho_fluid / rho0, 0.0)
    t = np.clip((d - held) / held, 0.0, 1.0)
    binding = binding_per_window * mu * held
    past = np.maximum(d - BOUND, 0.0)
    expansion = np.where(d <= held, 0.5 * mu * d * d, mu * held * held * (0.5 + t - t**3 + 0.5 * t**4))
    expansion = expansion + 0.5 * binding * past**2
    force = np.where(d <= held, mu * d, mu * held * (1.0 - t * t * (3.0 - 2.0 * t))) + binding * past
    f = 0.25 * stiffness * (s * s - 1.0) ** 2 + expansion
    return f, stiffness * s * (s * s - 1.0) / rho0, -force / rho0


@dataclass(frozen=True, eq=True)
class InterfaceModel:
    """The model's parameters that the interface energies depend on (SI units; K in J/m)."""

    spacing: float
    support: float  # h
    psi_support: float  # h_psi
    rest_density: float
    stiffness: float  # lambda
    expansion: float  # mu
    held: float  # the bulk window (meniscus.objective.bulk)
    cohesion: float  # K_f

    @property
    def _mass(self) -> float:
        return self.rest_density * self.spacing**3 * lattice_correction(self.spacing, self.support)

    def _in_plane(self) -> np.ndarray:
        n = int(math.ceil(max(self.support, self.psi_support) / self.spacing))
        k = np.arange(-n, n + 1) * self.spacing
        gx, gy = np.meshgrid(k, k, indexing="ij")
        return (gx**2 + gy**2).ravel()

    @cached_property
    def _tables(self) -> dict:
        """Splines in the height of: one layer's lattice sums of W and Psi at a vertical offset (the
        point itself included at 0: its W(0) is the density's self term, its Psi(0) a constant that
        cancels in every energy difference), and the half-space integrals Phi_W, Phi_Psi."""
        from scipy.interpolate import CubicSpline

        reach = max(self.support, self.psi_support)
        dz = np.linspace(0.0, reach, 801)
        r = np.sqrt(self._in_plane()[None, :] + dz[:, None] ** 2)
        w = lambda rr: 8.0 / (math.pi * self.support**3) * spline_w_numpy(rr / self.support)  # noqa: E731
        psi = lambda rr: psi_numpy(rr / self.psi_support) / self.psi_support**5  # noqa: E731
        clamp = ("not-a-knot", "clamped")
        return {"sum_w": CubicSpline(dz, w(r).sum(1), bc_type=((1, 0.0), (1, 0.0))),
                "sum_psi": CubicSpline(dz, psi(r).sum(1), bc_type=((1, 0.0), (1, 0.0))),
                "phi_w": CubicSpline(dz, _half_space(w, self.support, dz), bc_type=clamp),
                "phi_psi": CubicSpline(dz, _half_space(psi, self.psi_support, dz), bc_type=clamp),
                "reach": reach}

    def _at(self, name: str, x: np.ndarray, nu: int = 0) -> np.ndarray:
        """A table at |x| (odd derivative for the layer sums), zero beyond its reach."""
        t = self._tables
        ax = np.minimum(np.abs(x), t["reach"])
        v = t[name](ax, nu)
        if nu == 1:
            v = v * np.sign(x)
        return np.where(np.abs(x) < t["reach"], v, 0.0)

    def _energy(self, z: np.ndarray, solid: float | None, gradient: bool = False):
        """Each layer's energy per particle at heights z (solid: its K_s, None for no solid), and
        with `gradient` the total's gradient in z."""
        dz = z[:, None] - z[None, :]
        layer_w = self._at("sum_w", dz)
        rho_fluid = self._mass * layer_w.sum(1)
        rho = rho_fluid.copy()
        v0 = self.spacing**3
        e = 0.5 * self.cohesion * self.spacing**6 * self._at("sum_psi", dz).sum(1)
        if solid is not None:
            rho += self.rest_density * self._at("phi_w", z)
            e += solid * v0 * self._at("phi_psi", z)
        volume = self._mass / self.rest_density
        moment = -volume * (dz * layer_w).sum(1)  # b_k = V sum_j W (z_j - z_k)
        step, table = deficit_table(self.support, self.spacing)
        deficit, slope = deficit_numpy(np.abs(moment) / self.support, step, table)
        f, f_rho, f_fluid = self._bulk(rho, rho_fluid + self.rest_density * deficit)
        e = e + v0 * f
        if not gradient:
            return e
        g_pair = f_rho + f_fluid
        a = self._at("sum_w", dz, 1)
        grad = self.cohesion * self.spacing**6 * self._at("sum_psi", dz, 1).sum(1)
        grad += v0 * self._mass * ((g_pair[:, None] + g_pair[None, :]) * a).sum(1)
        if solid is not None:
            grad += v0 * (f_rho * self.rest_density * self._at("phi_w", z, 1) + solid * self._at("phi_psi", z, 1))
        # through the moments: the pull c_k = V0 f'_k rho0 D'(|b_k| / h) sign(b_k) / h, and db_k/dz_m =
        # V g'(z_m - z_k) for m != k, -V sum_j g'(z_j - z_k) for m = k, with g(u) = u sum_w(u) even in g'
        pull = v0 * f_fluid * self.rest_density * slope * np.sign(moment) / self.support
        g_prime = layer_w + dz * a
        grad += volume * (g_prime * (pull[None, :] - pull[:, None])).sum(1)
        return e, grad

    def _bulk(self, rho: np.ndarray, rho_fluid: np.ndarray):
        return bulk_numpy(rho, rho_fluid, self.rest_density, self.stiffness, self.expansion, self.held)

    def _relaxed(self, solid: float | None, layers: int = LAYERS) -> tuple[np.ndarray, np.ndarray]:
        """Heights of `layers` layers at the energy's minimum, from the lattice (first layer half a
        spacing up), and each layer's energy there."""
        scale = self.spacing
        norm = self.cohesion * self.spacing**2 + self.stiffness * self.spacing**3

        def total(u: np.ndarray):
            e, g = self._energy(u * scale, solid, gradient=True)
            return float(e.sum()) / norm, g * scale / norm

        from scipy.optimize import minimize

        start = np.arange(layers) + 0.5
        lower = GAP if solid is not None else None
        res = minimize(total, start, jac=True, method="L-BFGS-B", bounds=[(lower, None)] * layers,
                       options={"ftol": 1e-16, "gtol": 1e-12, "maxiter": 5000})
        z = res.x * scale
        return z, self._energy(z, solid)

    @lru_cache(maxsize=64)
    def _bulk_energy(self) -> float:
        """The energy per particle deep inside the liquid (the middle of the free slab)."""
        e = self._relaxed(None)[1]
        return float(e[LAYERS // 2 - 1: LAYERS // 2 + 1].mean())

    def film_excess(self, adhesion: float, layers: int) -> float:
        """The energy per area (N/m) of a film `layers` particles thick on a solid of adhesion K_s,
        beyond the same particles' bulk energy: where it is below zero (the bare solid's), the
        liquid lowers its energy by spreading as that film, whatever Young's law says of thick drops."""
        return float((self._relaxed(adhesion, layers)[1] - self._bulk_energy()).sum()) / self.spacing**2

    def adsorbed_excess(self, adhesion: float) -> float:
        """The energy (J) of one particle alone on a solid of adhesion K_s, at its best height,
        beyond a particle's bulk energy: where it is below zero, particles leave a drop for the solid."""
        from scipy.optimize import minimize_scalar

        v0 = self.spacing**3
        alone_w = 8.0 / (math.pi * self.support**3)  # the density's self term: no neighbours
        self_psi = 0.5 * self.cohesion * self.spacing**6 * psi_numpy(np.zeros(1))[0] / self.psi_support**5

        def energy(z: float) -> float:
            zz = np.array([z])
            rho_fluid = np.array([self._mass * alone_w])
            rho = rho_fluid + self.rest_density * self._at("phi_w", zz)
            return float(self_psi + v0 * self._bulk(rho, rho_fluid)[0][0] + adhesion * v0 * self._at("phi_psi", zz)[0])

        best = minimize_scalar(energy, bounds=(GAP * self.spacing, self.support), method="bounded")
        return float(best.fun) - self._bulk_energy()

    def sheet_energy(self, stretch: float, binding_per_window: float = BINDING_PER_WINDOW) -> float:
        """The energy (J) per particle of a free, flat square monolayer whose particles are
        `stretch` d0 apart (Psi's self term included, as in every energy here). The binding is for
        this: without it the sheet has less energy stretched than at d0, and nothing holds a
        film one particle thick together."""
        a = stretch * self.spacing
        n = int(math.ceil(max(self.support, self.psi_support) / a))
        k = np.arange(-n, n + 1) * a
        gx, gy = np.meshgrid(k, k, indexing="ij")
        r = np.sqrt(gx**2 + gy**2).ravel()
        rho = np.array([self._mass * (8.0 / (math.pi * self.support**3) * spline_w_numpy(r / self.support)).sum()])
        f = bulk_numpy(rho, rho, self.rest_density, self.stiffness, self.expansion, self.held, binding_per_window)[0]
        pairs = psi_numpy(r / self.psi_support).sum() / self.psi_support**5
        return float(0.5 * self.cohesion * self.spacing**6 * pairs + self.spacing**3 * f[0])

    @kept(RESULTS)
    def drop_holds(self, adhesion: float) -> bool:
        """Whether a drop keeps its particles on a solid of adhesion K_s: neither one particle alone
        on it nor a film of 1 to FILM_LAYERS layers has less energy than the same particles in bulk."""
        films = min(self.film_excess(adhesion, n) for n in range(1, FILM_LAYERS + 1))
        return films > 0.0 and self.adsorbed_excess(adhesion) > 0.0

    @kept(RESULTS)
    def smallest_angle(self) -> float:
        """The smallest angle (degrees) at which a drop holds (`drop_holds`). Below it particles leave
        a drop one by one for the solid, or it spreads as a film a particle or two thick: the
        particle scale's own wetting transition (the interface is a few particles wide, so such a
        film is not two interfaces, and a particle alone on the solid gains more adhesion than it
        loses cohesion)."""
        from scipy.optimize import brentq

        def margin(k: float) -> float:
            films = min(self.film_excess(k, n) for n in range(1, FILM_LAYERS + 1)) * self.spacing**2
            return min(films, self.adsorbed_excess(k))
        low, high = self.adhesion_for(90.0), self.adhesion_for(5.0)
        if margin(high) > 0.0:
            return 0.0
        return self.angle(float(brentq(margin, low, high, xtol=1e-4 * self.cohesion)))

    def _excess(self, e: np.ndarray) -> float:
        """Energy per area of a slab beyond its bulk (the middle layers' energy per particle)."""
        bulk = float(e[LAYERS // 2 - 1: LAYERS // 2 + 1].mean())
        return float((e - bulk).sum()) / self.spacing**2

    @lru_cache(maxsize=64)
    def gamma_lv(self) -> float:
        """The free face's energy per area (N/m)."""
        return 0.5 * self._excess(self._relaxed(None)[1])

    @lru_cache(maxsize=256)
    def gamma_sl(self, adhesion: float) -> float:
        """The energy per area (N/m) of the face on a solid of adhesion K_s (J/m)."""
        return self._excess(self._relaxed(adhesion)[1]) - self.gamma_lv()

    def angle(self, adhesion: float) -> float:
        """Young's angle (degrees) on a solid of adhesion K_s; 180 / 0 where the solid is
        non-wetting / wetting beyond Young's range."""
        c = -self.gamma_sl(adhesion) / self.gamma_lv()
        return math.degrees(math.acos(min(1.0, max(-1.0, c))))

    @kept(RESULTS)
    def adhesion_for(self, angle_degrees: float) -> float:
        """K_s (J/m) whose Young angle is `angle_degrees`."""
        from scipy.optimize import brentq

        target = math.cos(math.radians(angle_degrees))
        cos_at = lambda k: -self.gamma_sl(k) / self.gamma_lv()  # noqa: E731
        low, high = 0.0, self.cohesion
        if cos_at(low) > target:
            raise ValueError(f"a solid without adhesion already gives {self.angle(0.0):.1f} degrees")
        while cos_at(high) < target:
            high *= 2.0
            if high > 64.0 * self.cohesion:
                raise ValueError("no adhesion reaches this angle")
        return float(brentq(lambda k: cos_at(k) - target, low, high, xtol=1e-9 * self.cohesion))


@lru_cache(maxsize=16)
def shared(model: InterfaceModel) -> InterfaceModel:
    """One instance per set of parameters, so that its tables and relaxations are computed once."""
    return model
