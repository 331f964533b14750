"""Does the model's energy give a particle arrangement a static shear stiffness, and how large is it?

The energy of a particle arrangement (docs/method.md) is, per particle i,
    V0 f(rho_i) + K_f/2 V0^2 sum_j Psi(|x_i - x_j|),
f the two-sided bulk energy of meniscus.objective.bulk (meniscus.young_dupre.bulk_numpy: compression
stiffness lambda, expansion stiffness mu held to the deficit HELD, the binding past BOUND), rho_i =
m sum_j W(r_ij) (cubic spline of support h = 2.4 d0, self term included, lattice-corrected mass; no
solid, so the fluid density is rho_i), Psi the autocorrelation of grad W_c for a colour kernel W_c of
support c h (meniscus/surface_tables.py at c = 1/2), K_f = kappa_f rho0 d0^4 / (1 ms)^2.
Every colour support is studied at the same sigma, the shipped liquid's (SIGMA): its cohesion's share
sigma_c, kappa_f and mu are the scene's (meniscus.scene.Scene.cohesion, _sigma_per_kappa,
expansion_stiffness = HOLD_FACTOR sigma_c / (d0 HELD)); sigma_c does not depend on c (the bulk term's
own surface energy depends on h only), so mu is the same at every c and kappa_f scales as 1 / (the
support's sigma per kappa). Beyond the widest colour support a scene takes, kappa_f is sigma_c over
this study's own sigma per kappa.
A liquid has no static shear modulus; this energy may: in the continuum limit both terms depend on
the volume only (int Psi dV = 0), so any shear stiffness is the particle scale's lumpiness.

What is computed (numpy, float64, one thread):
1. Infinite simple cubic, BCC and FCC lattices at the same number density, colour support h/2: the
   energy per particle e(F) under an affine deformation F by direct lattice sums; the spacing that
   minimises e under isotropic scaling; there C44 = (1/V) d2e/dgamma2 for the simple shear
   x += gamma y (and again from the 45-degree pure shear), C' = (C11 - C12)/2 from the axis-aligned
   pure shear, the bulk modulus, each split into the density term and the cohesion term, by central
   differences at several steps (convergence); the isotropic (Voigt, Reuss, Hill) averages; the
   largest stress along the simple-shear path (the ideal shear strength).
2. The same with a colour kernel of support h, and a scan of supports 0.5-1 h (Psi computed here by
   the radial convolution, exact Gauss-Legendre on each polynomial piece, checked against the
   shipped table first), each with its kappa_f for the same sigma, at the drop's Laplace pressure
   2 sigma/R.
3. Disordered packings at the colour supports DISORDERED_SUPPORTS (the old default 0.625 h and the
   default 0.75 h): periodic cubes from random positions (four seeds each), of the fewest particles
   (at least 216) whose cell stays wider than twice the interaction reach under the shear applied,
   relaxed to a local minimum over the positions and the volume (L-BFGS, then Newton steps on the
   exact Hessian), with G from the Born (affine) term minus the non-affine relaxation
   (G = (1/V)[d2E/dgamma2 - Xi . H^+ Xi], H the Hessian), again from the relaxed energies at
   strains of +-FINITE_STRAINS (which differ where so small a strain already rearranges the
   packing), and its stress under a growing quasi-static shear (a yield stress: the first drop by a
   tenth of the curve's range); a box whose relaxation crystallises
   (q6 > 0.48, BCC-like) is reported but left out of the mean and spread. Also the unrelaxed affine
   G of a jittered simple cubic lattice (colour support h/2).
4. The capillary stresses sigma/R and 2 sigma/R, the elastocapillary numbers G R / sigma for the
   2196-particle drop (R = 8 d0) and a drop of about 20,000 particles (R = 17 d0), the strains
   sigma/(R G), and the l = 2 mode of an elastic sphere with surface tension (Lamb 1882, with the
   capillary normal stress added), against the measured period (MEASURED_PERIOD,
   validation/checks/rayleigh.py) and Rayleigh's; the G that the measured period implies.
5. If validation/out/fig2/run_000/particles/00060.ply exists (a settled 2196-particle droplet from
   validation/studies/fig2_sweep.py), the local bond order (Steinhardt q4, q6) of its interior.

Run: python -m validation.studies.shear_rigidity   (prints the tables; --json for all numbers,
--quick for one disordered packing per colour support instead of four, --large to add one at the
default colour support with two more particles per side)
     python -m validation.studies.shear_rigidity --box SUPPORT SEED   (one disordered packing at
colour support SUPPORT (in h) from random positions of seed SEED, as JSON: about half an hour on
one core at 0.75 h)
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
import scipy.linalg
from scipy.interpolate import CubicSpline
from scipy.linalg import expm
from scipy.optimize import brentq, minimize, minimize_scalar
from scipy.special import spherical_jn

from meniscus.kernels import lattice_correction, spline_dw_numpy, spline_w_numpy
from meniscus.objective.bulk import HELD, expansion_stiffness
from meniscus.scene import COLOUR_SUPPORT, WIDEST_COLOUR_SUPPORT, Scene
from meniscus.surface_tables import DPSI
from meniscus.surface_units import REFERENCE_STEP, psi_numpy, sigma_per_kappa
from meniscus.young_dupre import bulk_numpy

D0 = 0.005
RATIO = 2.4
H = RATIO * D0
RHO0 = 1000.0
STIFFNESS = 2.0e5  # lambda, Pa
SIGMA = 4.27  # N/m, the shipped liquid's: every colour support is studied at this sigma
DISORDERED_SUPPORTS = (0.625, COLOUR_SUPPORT)  # the old default and the default, in h
MAX_SHEAR = 0.2  # the largest strain the disordered boxes are sheared to
SCALE_RANGE = (0.96, 1.04)  # the disordered boxes' isotropic scaling from spacing d0, searched within
RELAX_GTOL = 1e-9  # J/m: a relaxed box's |grad E| (a particle's capillary force is of order sigma d0, 2e-2)
PRESSURE_TOL = 0.5  # Pa: a relaxed box's residual pressure
FINITE_STRAINS = (1e-4, 2e-3)  # the relaxed modulus again from energies at +- these strains
STRESS_GTOL = 1e-7  # J/m: the same along the stress curve (a stress error of order 1e-5 Pa)
MASS = RHO0 * D0**3 * lattice_correction(D0, H)
DENSITY_SCALE = MASS * 8 / (np.pi * H**3)  # m W(0): rho = DENSITY_SCALE (1 + sum_j w(q_ij))
V0 = D0**3
UNIT = RHO0 * D0**4 / REFERENCE_STEP**2  # K = kappa * UNIT
MEASURED_PERIOD = 0.148  # s, validation/checks/rayleigh.py (VALIDATION.md)
DROPLET_PARTICLES = 2196
CUBE_PARTICLES = 1728


# --- kernels ---------------------------------------------------------------------------------

def d2w_q(q):
    """d2w/dq2 of meniscus.kernels.spline_w_numpy (only the exact Hessians here need it)."""
    q = np.asarray(q, dtype=np.float64)
    return np.where(q <= 0.5, 36 * q - 12, np.where(q < 1.0, 12 * (1 - q), 0.0))


def _dpsi_piece(q):
    """q as float64, and for each q its DPSI piece's coefficients and local variable t = 4q - piece."""
    q = np.asarray(q, dtype=np.float64)
    x = np.clip(q, 0.0, 1.0) * 4.0
    k = np.minimum(x.astype(int), 3)
    return q, x - k, np.asarray(DPSI)[k]


def dpsi_table(q):
    """d psi/dq from the shipped DPSI table (the fitted polynomial that meniscus.surface_kernel resamples)."""
    q, t, c = _dpsi_piece(q)
    out = np.zeros_like(q)
    for m in range(c.shape[-1] - 1, -1, -1):
        out = out * t + c[..., m]
    return np.where(q < 1.0, out, 0.0)


def d2psi_table(q):
    """d2 psi/dq2: the derivative of the DPSI polynomial (t = 4q - piece)."""
    q, t, c = _dpsi_piece(q)
    out = np.zeros_like(q)
    for m in range(c.shape[-1] - 1, 0, -1):
        out = out * t + m * c[..., m]
    return np.where(q < 1.0, 4.0 * out, 0.0)


_GX, _GW = np.polynomial.legendre.leggauss(8)  # exact for the degree-7 integrand on each piece


def psi_convolution(q, colour_support: float) -> np.ndarray:
    """psi(q) = h^5 Psi(q h) for a colour cubic spline of support colour_support * h (h = 1):
    Psi(d) = -(W_c * Lap W_c)(d) = -(2 pi/d) int_0^hc r W_c(r) [Q(r+d) - Q(|r-d|)] dr with
    Q(s) = s W_c'(s) + W_c(s); each piece of the integrand is a polynomial of degree 7, so an
    8-point Gauss-Legendre rule per piece is exact."""
    hc = colour_support
    s3, s4, s5 = 8 / (np.pi * hc**3), 8 / (np.pi * hc**4), 8 / (np.pi * hc**5)
    W = lambda r: s3 * spline_w_numpy(r / hc)
    Q = lambda r: r * s4 * spline_dw_numpy(r / hc) + W(r)
    dQ = lambda r: r * s5 * d2w_q(r / hc) + 2 * s4 * spline_dw_numpy(r / hc)  # r Lap W
    out = []
    for d in np.atleast_1d(np.asarray(q, dtype=np.float64)):
        if d >= 2 * hc:
            out.append(0.0)
            continue
        cuts = {0.0, hc / 2, hc, d, abs(d - hc / 2), d + hc / 2, abs(d - hc), hc / 2 - d, hc - d}
        cuts = sorted(c for c in cuts if 0.0 <= c <= hc)
        total = 0.0
        for a, b in itertools.pairwise(cuts):
            if b - a < 1e-15:
                continue
            r = (a + b) / 2 + (b - a) / 2 * _GX
            if d < 1e-12:
                f = r * W(r) * 2 * dQ(r) * r  # limit d -> 0 of (Q(r+d) - Q(r-d)) / d = 2 Q'(r)
                total += -(2 * np.pi) * ((b - a) / 2 * _GW * f / r).sum()
            else:
                f = r * W(r) * (Q(r + d) - Q(np.abs(r - d)))
                total += -(2 * np.pi / d) * ((b - a) / 2 * _GW * f).sum()
        out.append(total)
    return np.array(out)


class Psi:
    """psi(q), dpsi/dq, d2psi/dq2 for a colour support (in h): the shipped table at 1/2, a C2 spline of the
    exact convolution otherwise (its support is 2 * colour_support), evaluated on its uniform knots
    directly (the boxes evaluate it on every pair at every step)."""

    KNOTS = 4000

    def __init__(self, colour_support: float = 0.5):
        self.colour_support = colour_support
        self.support = 2 * colour_support
        if colour_support == 0.5:
            self.value, self.slope, self.curvature = psi_numpy, dpsi_table, d2psi_table
        else:
            q = np.linspace(0.0, self.support, self.KNOTS + 1)
            spline = CubicSpline(q, psi_convolution(q, colour_support), bc_type=((1, 0.0), (1, 0.0)))
            self._step, self._coeffs = q[1] - q[0], np.ascontiguousarray(spline.c.T)  # (KNOTS, 4), highest power first
            self.value, self.slope, self.curvature = self._value, self._slope, self._curvature

    def _piece(self, x):
        x = np.asarray(x, dtype=np.float64)
        k = np.minimum((np.minimum(x, self.support) / self._step).astype(int), self.KNOTS - 1)
        return x, x - k * self._step, self._coeffs[k]

    def _value(self, x):
        x, t, c = self._piece(x)
        return np.where(x < self.support, ((c[..., 0] * t + c[..., 1]) * t + c[..., 2]) * t + c[..., 3], 0.0)

    def _slope(self, x):
        x, t, c = self._piece(x)
        return np.where(x < self.support, (3 * c[..., 0] * t + 2 * c[..., 1]) * t + c[..., 2], 0.0)

    def _curvature(self, x):
        x, t, c = self._piece(x)
        return np.where(x < self.support, 6 * c[..., 0] * t + 2 * c[..., 1], 0.0)


def check_psi_table() -> dict:
    """The numpy convolution against the shipped table (support h/2): values and slopes."""
    q = np.linspace(0.0, 0.999, 1000)
    exact = psi_convolution(q, 0.5)
    scale = np.abs(exact).max()
    err = np.abs(psi_numpy(q) - exact).max() / scale
    fd = (psi_convolution(q + 1e-6, 0.5) - psi_convolution(q - 1e-6, 0.5)) / 2e-6
    err_slope = np.abs(dpsi_table(q[1:-1]) - fd[1:-1]).max() / np.abs(fd).max()
    zero_integral = float((4 * np.pi * q**2 * exact).sum() * (q[1] - q[0]) / (scale / 3))
    assert err < 1e-5, f"psi table vs convolution: {err:.2e}"
    assert err_slope < 1e-4, f"dpsi table vs convolution: {err_slope:.2e}"
    return {"max_rel_error_psi": float(err), "max_rel_error_dpsi": float(err_slope),
            "int_psi_dV_over_scale": zero_integral}


def sigma_per_kappa_for(psi: Psi) -> float:
    """surface_units.sigma_per_kappa for any psi (half-space sum on the cubic lattice at d0)."""
    n = int(np.ceil(RATIO * psi.support)) + 1
    k = np.arange(-n, n + 1)
    g = np.array(np.meshgrid(k, k, k, indexing="ij")).reshape(3, -1).T * D0
    r = np.linalg.norm(g, axis=1)
    pair = psi.value(r / H) / H**5
    pair[r == 0] = 0.0
    missing = sum(pair[g[:, 2] / D0 > d].sum() for d in range(n + 1))
    return float(-0.5 * UNIT * D0**6 * missing / D0**2)


# --- the liquid at one colour support ---------------------------------------------------------

@lru_cache(maxsize=None)
def psi_for(colour_support: float) -> Psi:
    return Psi(colour_support)


class Liquid(NamedTuple):
    colour_support: float  # in h
    psi: Psi
    kappa: float  # kappa_f
    mu: float  # the expansion stiffness, Pa
    cohesive_sigma: float  # sigma_c, N/m


def shipped_scene(colour_support: float) -> Scene:
    return Scene.from_dict({"simulation": {"particle_spacing": D0}, "surface_tension": {"sigma": SIGMA, "colour_support": colour_support},
                            "fluid": [{"shape": "sphere", "particles": DROPLET_PARTICLES}]})


@lru_cache(maxsize=None)
def liquid(colour_support: float) -> Liquid:
    """kappa_f and mu for the shipped liquid (sigma = SIGMA) at this colour support: the scene's,
    or, beyond the widest support a scene takes, sigma_c (the widest scene's: it does not depend on
    the colour support) over this study's sigma per kappa."""
    psi = psi_for(colour_support)
    scene = shipped_scene(min(colour_support, WIDEST_COLOUR_SUPPORT))
    assert scene.spacing == D0 and scene.support == H and scene.model.simulation.rest_density == RHO0
    assert scene.model.solver.bulk_stiffness == STIFFNESS and scene.expansion_held == HELD
    sigma_c = scene.cohesion * scene._sigma_per_kappa
    mu = expansion_stiffness(sigma_c, D0)
    assert abs(mu - scene.expansion_stiffness) < 1e-9 * mu, (mu, scene.expansion_stiffness)
    if colour_support <= WIDEST_COLOUR_SUPPORT:
        kappa = scene.cohesion
        # this study's Psi (a spline of the exact convolution) against the scene's (the table, scaled)
        mine = sigma_per_kappa_for(psi)
        assert abs(mine - scene._sigma_per_kappa) < 1e-4 * mine, (colour_support, mine, scene._sigma_per_kappa)
    else:
        kappa = sigma_c / sigma_per_kappa_for(psi)
    return Liquid(colour_support, psi, kappa, mu, sigma_c)


# --- the energy of one particle in an infinite lattice ----------------------------------------

def lattice_offsets(kind: str, reach: float) -> np.ndarray:
    """Offsets (units of the simple cubic spacing at the same number density) within `reach`."""
    n = int(np.ceil(reach)) + 3
    k = np.arange(-n, n + 1)
    g = np.array(np.meshgrid(k, k, k, indexing="ij")).reshape(3, -1).T.astype(np.float64)
    if kind == "sc":
        pts = g
    elif kind == "bcc":
        pts = (g[:, None, :] + np.array([[0, 0, 0], [0.5, 0.5, 0.5]])[None]).reshape(-1, 3) * 2 ** (1 / 3)
    elif kind == "fcc":
        basis = np.array([[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])
        pts = (g[:, None, :] + basis[None]).reshape(-1, 3) * 4 ** (1 / 3)
    else:
        raise ValueError(kind)
    r = np.linalg.norm(pts, axis=1)
    return pts[(r > 0) & (r < reach)]


def bulk_f(rho, mu: float):
    """f of the two-sided bulk energy (meniscus.objective.bulk, binding included) on a fluid-only
    density, expansion stiffness mu."""
    return bulk_numpy(rho, rho, RHO0, STIFFNESS, mu, HELD)[0]


def bulk_fp(rho, mu: float):
    """df/drho of bulk_f."""
    _, f_rho, f_fluid = bulk_numpy(rho, rho, RHO0, STIFFNESS, mu, HELD)
    return f_rho + f_fluid


class Lattice:
    def __init__(self, kind: str, liq: Liquid):
        psi = liq.psi
        self.kind, self.psi, self.mu, self.weight = kind, psi, liq.mu, 0.5 * liq.kappa * UNIT * V0**2
        # reach: the longer of the two supports, with room for strains up to about 60 %
        self.offsets = lattice_offsets(kind, 1.7 * RATIO * max(1.0, psi.support))

    def energy(self, F: np.ndarray, a: float) -> np.ndarray:
        """[density term, cohesion term] per particle (J) at spacing a and deformation F."""
        r = np.linalg.norm(self.offsets @ F.T, axis=1) * a
        rho = self._density_at(r)
        coh = self.weight * (self.psi.value(r / H).sum() + self.psi.value(np.zeros(1))[0]) / H**5
        return np.array([V0 * bulk_f(rho, self.mu), coh])

    def density(self, a: float) -> float:
        return float(self._density_at(np.linalg.norm(self.offsets, axis=1) * a))

    @staticmethod
    def _density_at(r: np.ndarray) -> float:
        """rho of a lattice site whose neighbours are at distances r."""
        return DENSITY_SCALE * (1.0 + spline_w_numpy(r / H).sum())

    def equilibrium(self, pressure: float = 0.0) -> float:
        """The spacing that minimises e + pressure * a^3 under isotropic scaling."""
        res = minimize_scalar(lambda a: self.energy(np.eye(3), a).sum() + pressure * a**3,
                              bounds=(0.8 * D0, 1.25 * D0), method="bounded", options={"xatol": 1e-14})
        assert 0.81 * D0 < res.x < 1.24 * D0, f"{self.kind}: no equilibrium spacing at {pressure} Pa"
        return float(res.x)


_R45 = np.array([[1, -1, 0], [1, 1, 0], [0, 0, math.sqrt(2)]]) / math.sqrt(2)
PATHS = {  # F(t); each modulus is (1/V) d2e/dt2 at t = 0 (divided by 9 for the bulk modulus)
    "C44 simple shear": lambda t: np.eye(3) + np.array([[0, t, 0], [0, 0, 0], [0, 0, 0]]),
    "C44 45-deg pure shear": lambda t: _R45 @ expm(np.diag([t / 2, -t / 2, 0])) @ _R45.T,
    "C' pure shear": lambda t: expm(np.diag([t / 2, -t / 2, 0.0])),
    "bulk modulus": lambda t: math.exp(t) * np.eye(3),
}
STEPS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4)


def lattice_moduli(lat: Lattice, pressure: float = 0.0) -> dict:
    """Moduli at the isotropic equilibrium under `pressure` (the shear paths keep the volume, so the
    pressure does no work along them and (1/V) d2e/dgamma2 is the stiffness at that pressure)."""
    a = lat.equilibrium(pressure)
    V = a**3
    e0 = lat.energy(np.eye(3), a)
    out = {"kind": lat.kind, "pressure_Pa": pressure, "a/d0": a / D0, "rho/rho0": lat.density(a) / RHO0,
           "e_density_J": e0[0], "e_cohesion_J": e0[1], "moduli_Pa": {}}
    for name, F in PATHS.items():
        scale = 1 / 9 if name == "bulk modulus" else 1.0
        conv = []
        for st in STEPS:
            d2 = (lat.energy(F(st), a) - 2 * e0 + lat.energy(F(-st), a)) / st**2 / V * scale
            conv.append([st, float(d2[0]), float(d2[1]), float(d2.sum())])
        out["moduli_Pa"][name] = {"density": conv[-2][1], "cohesion": conv[-2][2], "total": conv[-2][3],
                                  "convergence [step, density, cohesion, total]": conv}
    c44, cp = out["moduli_Pa"]["C44 simple shear"]["total"], out["moduli_Pa"]["C' pure shear"]["total"]
    out["G_voigt"] = (2 * cp + 3 * c44) / 5
    out["G_reuss"] = 5 / (2 / cp + 3 / c44) if cp > 0 and c44 > 0 else float("nan")
    out["G_hill"] = 0.5 * (out["G_voigt"] + out["G_reuss"])
    for part in ("density", "cohesion"):
        c44p = out["moduli_Pa"]["C44 simple shear"][part]
        cpp = out["moduli_Pa"]["C' pure shear"][part]
        out[f"G_voigt_{part}"] = (2 * cpp + 3 * c44p) / 5
    # ideal shear strength: the first maximum of the stress (1/V) de/dgamma along x += gamma y
    gam = np.linspace(0.0, 1.0, 1001)
    e = np.array([lat.energy(PATHS["C44 simple shear"](g), a).sum() for g in gam])
    tau = np.gradient(e, gam) / V
    peaks = [k for k in range(1, len(gam) - 1) if tau[k] >= tau[k - 1] and tau[k] > tau[k + 1] and tau[k] > 0]
    k = peaks[0] if peaks else int(np.argmax(tau))
    out["ideal_strength_Pa"], out["ideal_strength_strain"] = float(tau[k]), float(gam[k])
    return out



# --- disordered packings: a periodic box ------------------------------------------------------

class Box:
    """n particles in a periodic cell (columns = cell vectors), minimum image (the cell's widths
    across each pair of faces above twice the cut-off, asserted), with a Verlet list: the pairs
    within the cut-off plus a skin and their images, kept while the cell stays the same and no
    particle has moved by half the skin."""

    def __init__(self, liq: Liquid, n: int):
        self.psi, self.K, self.mu, self.n = liq.psi, liq.kappa * UNIT, liq.mu, n
        self.cut = interaction_reach(liq.psi)
        self.i, self.j = np.triu_indices(n, 1)
        self._list = None

    def _build(self, X, cell):
        inv = np.linalg.inv(cell)
        widths = 1.0 / np.linalg.norm(inv, axis=1)  # the distances between opposite faces
        skin = 0.999 * min(0.3 * D0, 0.5 * widths.min() - self.cut)  # every pair within cut + skin is a minimum image
        ds = (X @ inv.T)[self.i] - (X @ inv.T)[self.j]
        shift = -np.round(ds)
        r = np.linalg.norm((ds + shift) @ cell.T, axis=1)
        k = r < self.cut + skin
        self._list = (X.copy(), cell.copy(), skin, self.i[k], self.j[k], shift[k] @ cell.T, widths.min())

    def pairs(self, X, cell):
        """The pairs within the cut-off: (i, j, x_i - x_j (nearest image), distance). The list holds
        while the cell is the list's times a factor c and each pair's distance, scaled back by c,
        has moved by less than the skin left over from the cut-off / c."""
        c = None
        if self._list is not None:
            X_ref, cell_ref, skin = self._list[:3]
            c = cell[0, 0] / cell_ref[0, 0]
            if not np.allclose(cell, c * cell_ref, rtol=1e-13, atol=0.0):
                c = None
            elif 2 * np.abs(X / c - X_ref).max() + self.cut * max(1 / c - 1, 0.0) >= skin:
                c = None
        if c is None:
            self._build(X, cell)
            c = 1.0
        i, j, image, width = self._list[3], self._list[4], self._list[5], self._list[6]
        assert c * width > 2 * self.cut, f"cell {c * width / D0:.3f} d0 wide, reach {self.cut / D0:.3f} d0"
        d = X[i] - X[j] + c * image
        r = np.sqrt((d * d).sum(1))
        k = r < self.cut
        return i[k], j[k], d[k], r[k]

    def densities(self, i, j, wv):
        """rho of every particle from its pairs' w(q) (self term included)."""
        return DENSITY_SCALE * (1.0 + np.bincount(i, wv, self.n) + np.bincount(j, wv, self.n))

    def energy(self, X, cell, grad: bool = False, parts: bool = False, virial: bool = False):
        """E (J); with grad, (E, dE/dX); with virial as well, dE/d ln(scale) under an isotropic scaling."""
        i, j, d, r = self.pairs(X, cell)
        q = r / H
        wv = spline_w_numpy(q)
        rho = self.densities(i, j, wv)
        eb = V0 * bulk_f(rho, self.mu).sum()
        ec = self.K * V0**2 * (self.psi.value(q).sum() + 0.5 * self.n * self.psi.value(np.zeros(1))[0]) / H**5
        if parts:
            return np.array([eb, ec])
        if not grad:
            return eb + ec
        fp = bulk_fp(rho, self.mu)
        coef = V0 * (fp[i] + fp[j]) * MASS * 8 / (np.pi * H**4) * spline_dw_numpy(q) + self.K * V0**2 * self.psi.slope(q) / H**6
        f = d * (coef / np.maximum(r, 1e-30))[:, None]
        g = np.zeros_like(X)
        for c in range(3):
            g[:, c] = np.bincount(i, f[:, c], self.n) - np.bincount(j, f[:, c], self.n)
        if virial:
            return eb + ec, g, float((coef * r).sum())
        return eb + ec, g

    def hessian(self, X, cell) -> np.ndarray:
        """d2E/dx2 (3n x 3n, J/m^2), exact: each pair's radial term with the bulk's f' of both
        particles, and V0 sum_k f''(rho_k) (d rho_k/dx)(d rho_k/dx)^T (f'' by central differences
        of bulk_numpy's derivative)."""
        i, j, d, r = self.pairs(X, cell)
        n, q, u = self.n, r / H, d / r[:, None]
        A = DENSITY_SCALE
        rho = self.densities(i, j, spline_w_numpy(q))
        fp, step = bulk_fp(rho, self.mu), 1e-7 * RHO0
        fpp = (bulk_fp(rho + step, self.mu) - bulk_fp(rho - step, self.mu)) / (2 * step)
        a = A * spline_dw_numpy(q) / H  # d rho_i / d r = d rho_j / d r for the pair
        slope = V0 * (fp[i] + fp[j]) * a + self.K * V0**2 * self.psi.slope(q) / H**6
        curv = V0 * (fp[i] + fp[j]) * A * d2w_q(q) / H**2 + self.K * V0**2 * self.psi.curvature(q) / H**7
        uu = u[:, :, None] * u[:, None, :]
        block = curv[:, None, None] * uu + (slope / r)[:, None, None] * (np.eye(3) - uu)
        hess = np.zeros((n * n, 3, 3))
        grad_rho = np.zeros((n * n, 3))  # [k * n + l]: d rho_k / d x_l
        for rows, cols, sign in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
            flat = rows * n + cols
            for b in range(3):
                for c in range(3):
                    hess[:, b, c] += np.bincount(flat, sign * block[:, b, c], n * n)
        for rows, cols, sign in ((i, i, 1.0), (j, i, 1.0), (i, j, -1.0), (j, j, -1.0)):  # d r / d x_i = u = -d r / d x_j
            flat = rows * n + cols
            for b in range(3):
                grad_rho[:, b] += np.bincount(flat, (sign * a) * u[:, b], n * n)
        hess = hess.reshape(n, n, 3, 3).transpose(0, 2, 1, 3).reshape(3 * n, 3 * n)
        g = grad_rho.reshape(n, 3 * n)
        hess += V0 * g.T @ (fpp[:, None] * g)
        return 0.5 * (hess + hess.T)

    def lbfgs(self, X, cell, evaluations: int = 20000):
        def fun(v):
            e, g = self.energy(v.reshape(-1, 3) * D0, cell, grad=True)
            return e, g.ravel() * D0
        res = minimize(fun, X.ravel() / D0, jac=True, method="L-BFGS-B",
                       options=lbfgs_options(evaluations))
        return res.x.reshape(-1, 3) * D0

    def relax(self, X, cell, gtol: float = RELAX_GTOL, rounds: int = 4, required: bool = True):
        """A local minimum at this cell, to |grad E| < gtol: Newton steps on the exact Hessian (from
        a minimum strained a little they stay in its basin, where L-BFGS's long trial steps may jump
        out), and where they do not get there, L-BFGS and Newton again (the landscape of a wide
        colour kernel is too flat for L-BFGS alone to reach a minimum). Returns X, E, |grad E|;
        asserts |grad E| < gtol if required."""
        for _ in range(rounds):
            X, E, residual = self.newton(X, cell, gtol)
            if residual < gtol:
                break
            X = self.lbfgs(X, cell)
        assert residual < gtol or not required, f"no minimum in {rounds} rounds of Newton and L-BFGS: |grad E| {residual:.2e} J/m"
        return X, E, residual

    def relax_volume(self, X, cell):
        """A local minimum over the positions and an isotropic scaling of the cell (L-BFGS, the
        scaling's derivative the virial), then at that cell by relax, and the scaling corrected to
        a residual pressure below PRESSURE_TOL. Returns X, cell, E."""
        def fun(v):
            f = math.exp(v[-1])
            e, g, w = self.energy(v[:-1].reshape(-1, 3) * D0 * f, cell * f, grad=True, virial=True)
            return e, np.append(g.ravel() * D0 * f, w)
        bounds = [(None, None)] * X.size + [(math.log(SCALE_RANGE[0]), math.log(SCALE_RANGE[1]))]
        res = minimize(fun, np.append(X.ravel() / D0, 0.0), jac=True, method="L-BFGS-B", bounds=bounds,
                       options=lbfgs_options(20000))
        s = float(res.x[-1])
        X, E, _ = self.relax(res.x[:-1].reshape(-1, 3) * D0 * math.exp(s), cell * math.exp(s))
        # L-BFGS leaves the volume near, not at, the least energy: secant steps in ln(scale) on the
        # relaxed pressure, from the affine dP/d ln(scale)
        p = self.pressure(X, cell * math.exp(s))
        eps = 1e-6
        slope = (self.pressure(X * math.exp(eps), cell * math.exp(s + eps))
                 - self.pressure(X * math.exp(-eps), cell * math.exp(s - eps))) / (2 * eps)
        for _ in range(8):
            if abs(p) < PRESSURE_TOL:
                break
            ds = -p / slope
            Y, E_new, _ = self.relax(X * math.exp(ds), cell * math.exp(s + ds))
            p_new = self.pressure(Y, cell * math.exp(s + ds))
            slope = (p_new - p) / ds if p_new != p else slope
            X, E, p, s = Y, E_new, p_new, s + ds
        f = math.exp(s)
        assert SCALE_RANGE[0] < f < SCALE_RANGE[1], f"the volume of least energy is out of range: scale {f}"
        return X, cell * f, E

    def pressure(self, X, cell) -> float:
        """-dE/dV at fixed fractional positions (Pa)."""
        return -self.energy(X, cell, grad=True, virial=True)[2] / (3 * abs(np.linalg.det(cell)))

    def newton(self, X, cell, gtol: float, steps: int = 60):
        """Newton steps on the exact Hessian (the three translations pinned by a penalty on the
        centroid), with a backtracking line search and no particle moved more than 0.1 d0 in a step;
        where the Hessian is not positive definite, the step of its eigenvectors' absolute
        eigenvalues (saddle-free Newton), until |grad E| < gtol. Returns X, E, |grad E|."""
        n = len(X)
        pin = np.kron(np.ones((n, n)), np.eye(3)) / n**2  # d2/dx2 of |centroid displacement|^2 / 2
        e, g = self.energy(X, cell, grad=True)
        for _ in range(steps):
            if np.linalg.norm(g) < gtol:
                break
            hess = self.hessian(X, cell)
            hess += (1e-3 * np.abs(np.diag(hess)).mean() * n) * pin
            try:
                step = -scipy.linalg.cho_solve(scipy.linalg.cho_factor(hess), g.ravel())
            except np.linalg.LinAlgError:
                ev, U = np.linalg.eigh(hess)
                step = -U @ ((U.T @ g.ravel()) / np.maximum(np.abs(ev), 1e-8 * ev[-1]))
            step = step.reshape(-1, 3)
            scale = min(1.0, 0.1 * D0 / np.abs(step).max())
            for _ in range(40):
                e_new, g_new = self.energy(X + scale * step, cell, grad=True)
                if e_new <= e:
                    break
                scale *= 0.5
            else:
                break  # no decrease along the step: at the round-off of the energy
            X, e, g = X + scale * step, e_new, g_new
        return X, float(e), float(np.linalg.norm(g))


def lbfgs_options(evaluations: int) -> dict:
    """scipy's L-BFGS-B options for the boxes: up to `evaluations` evaluations, stopped by them
    rather than by its own tolerances (the relaxations' tolerances are checked here)."""
    return {"maxiter": evaluations, "maxfun": evaluations, "gtol": 1e-12, "ftol": 1e-16, "maxcor": 30}


def simple_shear(t: float) -> np.ndarray:
    return PATHS["C44 simple shear"](t)


def interaction_reach(psi: Psi) -> float:
    """The longer of the density kernel's and Psi's supports (m)."""
    return H * max(1.0, psi.support)


def box_side(liq: Liquid) -> int:
    """The fewest particles per side (at least 6) at which a cube of spacing down to SCALE_RANGE[0] d0,
    sheared up to MAX_SHEAR, stays wider than twice the interaction reach."""
    n = 6
    while n * SCALE_RANGE[0] * D0 / math.sqrt(1 + MAX_SHEAR**2) <= 2 * interaction_reach(liq.psi):
        n += 1
    return n


def disordered_packing(seed: int, liq: Liquid, n_side: int | None = None, d_gamma: float = 0.005) -> dict:
    """Random positions in a periodic cube (box_side particles per side unless given), relaxed to a
    local minimum over the positions and the volume (Box.relax_volume); the Born and relaxed shear
    moduli (the exact Hessian, checked against central differences of the gradient); the relaxed
    modulus again from energies at +-FINITE_STRAINS; the stress under a quasi-static simple shear up to
    MAX_SHEAR in steps of d_gamma."""
    n_side = n_side or box_side(liq)
    strain_steps = round(MAX_SHEAR / d_gamma)
    n = n_side**3
    box = Box(liq, n)
    rng = np.random.default_rng(seed)
    L = n_side * D0
    X = box.lbfgs(rng.uniform(0, L, (n, 3)), np.eye(3) * L, evaluations=5000)  # out of the overlaps first
    X, cell, E0 = box.relax_volume(X, np.eye(3) * L)
    sc = cell[0, 0] / L
    V = float(np.linalg.det(cell))
    pressure = box.pressure(X, cell)  # what the volume's relaxation leaves
    born_parts = {}
    for st in (1e-3, 1e-4, 1e-5):
        born_parts[st] = (box.energy(X @ simple_shear(st).T, simple_shear(st) @ cell, parts=True)
                          - 2 * box.energy(X, cell, parts=True)
                          + box.energy(X @ simple_shear(-st).T, simple_shear(-st) @ cell, parts=True)) / st**2 / V
    born = born_parts[1e-4]
    st = 1e-6
    xi = ((box.energy(X @ simple_shear(st).T, simple_shear(st) @ cell, grad=True)[1]
           - box.energy(X @ simple_shear(-st).T, simple_shear(-st) @ cell, grad=True)[1]) / (2 * st)).ravel()
    hess = box.hessian(X, cell)
    hs, x0 = 1e-9, X.ravel()
    for k in np.random.default_rng(seed).choice(3 * n, 6, replace=False):  # against the gradient's differences
        dx = np.zeros(3 * n)
        dx[k] = hs
        fd = (box.energy((x0 + dx).reshape(-1, 3), cell, grad=True)[1]
              - box.energy((x0 - dx).reshape(-1, 3), cell, grad=True)[1]).ravel() / (2 * hs)
        assert np.abs(fd - hess[k]).max() < 1e-4 * np.abs(hess[k]).max(), (k, np.abs(fd - hess[k]).max(), np.abs(hess[k]).max())
    ev, U = np.linalg.eigh(hess)
    keep = ev > 1e-6 * ev[-1]  # the three translations are the zero modes
    c = U.T @ xi
    nonaffine = float((c[keep] ** 2 / ev[keep]).sum() / V)
    g_relaxed = float(born.sum() - nonaffine)
    g_finite = {}
    for st in FINITE_STRAINS:
        plus, minus = (box.relax(X @ simple_shear(t).T, simple_shear(t) @ cell)[1] for t in (st, -st))
        g_finite[st] = float((plus + minus - 2 * E0) / st**2 / V)
    # the smallest strain's within 2% unless even it rearranges the packing (reported, not asserted)
    finite_agrees = bool(abs(g_finite[FINITE_STRAINS[0]] - g_relaxed) < 0.02 * abs(g_relaxed))

    def stress(Y, c_now):
        d = 1e-6
        Fp, Fm = simple_shear(d), simple_shear(-d)
        return (box.energy(Y @ Fp.T, Fp @ c_now) - box.energy(Y @ Fm.T, Fm @ c_now)) / (2 * d) / V

    curve, Y, unrelaxed = [[0.0, float(stress(X, cell))]], X.copy(), []
    for k in range(1, strain_steps + 1):
        Y, _, residual = box.relax(Y @ simple_shear(d_gamma).T, simple_shear(k * d_gamma) @ cell, STRESS_GTOL,
                                   rounds=2, required=False)
        if residual >= STRESS_GTOL:  # a step whose relaxation found no minimum: its stress is kept, and reported
            unrelaxed.append([k * d_gamma, residual])
        curve.append([k * d_gamma, float(stress(Y, simple_shear(k * d_gamma) @ cell))])
    taus = np.array(curve)
    threshold = 0.1 * np.abs(taus[:, 1] - taus[0, 1]).max()  # a yield: a drop by a tenth of the curve's range
    drop = next((k for k in range(1, len(taus)) if taus[k, 1] < taus[k - 1, 1] - threshold), len(taus) - 1)
    return {"colour_support": liq.colour_support, "seed": seed, "particles": n, "a/d0": float(L * sc / n_side / D0),
            "rho_mean/rho0": float(box_density(box, X, cell).mean() / RHO0),
            "energy_per_particle_J": float(E0 / n), "residual_pressure_Pa": float(pressure),
            "born_G_density": float(born[0]), "born_G_cohesion": float(born[1]),
            "born_G_convergence [step, density, cohesion]": [[k, float(v[0]), float(v[1])] for k, v in born_parts.items()],
            "nonaffine_Pa": nonaffine, "G_relaxed": g_relaxed, "G_relaxed_finite_strain [strain, G]": list(g_finite.items()),
            "finite_strain_agrees": finite_agrees,
            "lowest_hessian_eigenvalues": [float(v) for v in ev[:5]],
            "first_yield_stress_Pa": float(taus[drop - 1, 1] - taus[0, 1]), "yield_drop_threshold_Pa": float(threshold),
            "first_yield_strain": float(taus[drop - 1, 0]),
            "mean_flow_stress_Pa": float(taus[len(taus) // 2:, 1].mean() - taus[0, 1]),
            "stress_curve [gamma, tau]": curve, "stress curve unrelaxed [gamma, |grad E|]": unrelaxed,
            "q4_q6": bond_order(X, cell)}


def box_density(box: Box, X, cell):
    i, j, _, r = box.pairs(X, cell)
    return box.densities(i, j, spline_w_numpy(r / H))


def jittered_lattice(amplitude: float, seeds=(0, 1, 2), n_side: int = 6) -> dict:
    """Affine (unrelaxed) G of a simple cubic lattice with each particle moved by a uniform random
    offset of up to +-amplitude*d0 per axis, at the lattice's equilibrium spacing (colour support h/2)."""
    a = Lattice("sc", liquid(0.5)).equilibrium()
    box = Box(liquid(0.5), n_side**3)
    k = np.arange(n_side)
    base = np.array(np.meshgrid(k, k, k, indexing="ij")).reshape(3, -1).T * a
    cell = np.eye(3) * n_side * a
    V = n_side**3 * a**3
    out = []
    for seed in seeds:
        X = base + np.random.default_rng(seed).uniform(-amplitude, amplitude, base.shape) * D0
        st = 1e-4
        d2 = (box.energy(X @ simple_shear(st).T, simple_shear(st) @ cell, parts=True) - 2 * box.energy(X, cell, parts=True)
              + box.energy(X @ simple_shear(-st).T, simple_shear(-st) @ cell, parts=True)) / st**2 / V
        out.append(d2)
    out = np.array(out)
    return {"amplitude/d0": amplitude, "G_affine_density": float(out[:, 0].mean()),
            "G_affine_cohesion": float(out[:, 1].mean()), "G_affine": float(out.sum(1).mean()),
            "G_affine_std": float(out.sum(1).std())}


# --- local structure --------------------------------------------------------------------------

def bond_order(X, cell=None, cutoff: float = 1.35 * D0, select=None) -> list[float]:
    """Mean Steinhardt q4, q6 over particles (neighbours within `cutoff`; periodic if cell)."""
    from scipy.special import sph_harm_y

    n = len(X)
    if cell is not None:
        S = X @ np.linalg.inv(cell).T
        ds = S[:, None, :] - S[None, :, :]
        ds -= np.round(ds)
        d = ds @ cell.T
    else:
        d = X[:, None, :] - X[None, :, :]
    r = np.linalg.norm(d, axis=2)
    nb = (r < cutoff) & (r > 0)
    idx = np.arange(n) if select is None else np.nonzero(select)[0]
    res = []
    for l in (4, 6):
        q = []
        for i in idx:
            v = d[i, nb[i]]
            if len(v) == 0:
                continue
            theta = np.arccos(np.clip(v[:, 2] / np.linalg.norm(v, axis=1), -1, 1))
            phi = np.arctan2(v[:, 1], v[:, 0])
            qlm = np.array([sph_harm_y(l, m, theta, phi).mean() for m in range(-l, l + 1)])
            q.append(math.sqrt(4 * math.pi / (2 * l + 1) * (np.abs(qlm) ** 2).sum()))
        res.append(float(np.mean(q)))
    return res


def lattice_bond_order(kind: str) -> list[float]:
    lat = Lattice(kind, liquid(0.5))
    a = lat.equilibrium()
    pts = np.vstack([np.zeros(3), lat.offsets * a])
    return bond_order(pts, select=np.arange(len(pts)) == 0)


def droplet_bond_order(path: Path) -> dict | None:
    if not path.exists():
        return None
    from meniscus.io.ply import read_positions

    X = read_positions(path).astype(np.float64)
    c = X.mean(axis=0)
    r = np.linalg.norm(X - c, axis=1)
    # interior: at least 2.5 d0 inside the outermost particle in the same direction (roughly: the
    # particles whose distance from the centroid is below the 60th percentile)
    inner = r < np.quantile(r, 0.6)
    return {"file": str(path), "interior_particles": int(inner.sum()), "q4_q6": bond_order(X, select=inner)}


# --- l = 2 mode of an elastic sphere with surface tension -------------------------------------

def _jl(l, x, order=0):
    j = spherical_jn(l, x)
    if order == 0:
        return j
    jp = spherical_jn(l, x, derivative=True)
    return jp if order == 1 else -2 / x * jp - (1 - l * (l + 1) / x**2) * j


def sphere_determinant(omega, l, G, rho, R, sigma, bulk=None):
    """Lamb's (1882) frequency equation for the spheroidal modes of a homogeneous sphere, with the
    capillary normal stress of the surface added to the free-surface condition:
    sigma_rr + sigma (l-1)(l+2) u_r / R^2 = 0, sigma_r_theta = 0 at r = R. The displacement is
    A grad(phi) + B curl curl (r j_l(k_T r) Y_l); phi = j_l(k_L r) Y_l (compressible, bulk modulus
    `bulk`) or r^l Y_l with the pressure rho omega^2 phi (incompressible, bulk=None). With G = 0
    the first row alone gives Rayleigh's omega^2 = l(l-1)(l+2) sigma/(rho R^3)."""
    omega = np.asarray(omega, dtype=np.float64)
    kT = omega * math.sqrt(rho / G)
    xT = kT * R
    cap = sigma * (l - 1) * (l + 2) / R**2
    L1 = l * (l + 1)
    b1 = 2 * G * L1 * (kT * _jl(l, xT, 1) / R - _jl(l, xT) / R**2) + cap * L1 * _jl(l, xT) / R
    b2 = kT**2 * _jl(l, xT, 2) + (L1 - 2) * _jl(l, xT) / R**2
    if bulk is None:
        a1 = -rho * omega**2 * R**l + 2 * G * l * (l - 1) * R ** (l - 2) + cap * l * R ** (l - 1)
        a2 = 2 * (l - 1) * R ** (l - 2)
    else:
        lam = bulk - 2 * G / 3
        kL = omega * math.sqrt(rho / (lam + 2 * G))
        xL = kL * R
        a1 = -lam * kL**2 * _jl(l, xL) + 2 * G * kL**2 * _jl(l, xL, 2) + cap * kL * _jl(l, xL, 1)
        a2 = 2 * kL * _jl(l, xL, 1) / R - 2 * _jl(l, xL) / R**2
    return a1 * b2 - a2 * b1


def lowest_mode(l, G, rho, R, sigma, bulk=None) -> float:
    """The lowest omega (rad/s) of the l mode."""
    top = 8 * math.sqrt(G / rho) / R + 2 * math.sqrt(max(l * (l - 1) * (l + 2), 1) * sigma / (rho * R**3))
    w = np.linspace(1e-6 * top, top, 40001)
    d = sphere_determinant(w, l, G, rho, R, sigma, bulk)
    k = int(np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0][0])
    return brentq(lambda x: float(sphere_determinant(x, l, G, rho, R, sigma, bulk)), w[k], w[k + 1], xtol=1e-12)


def check_sphere_modes() -> dict:
    """Lamb's l = 2 gravest mode at Poisson ratio 1/4 (omega R / c_T = 2.640) and the incompressible
    limit; Rayleigh from the capillary row at G = 0."""
    G, rho, R = 1000.0, 1000.0, 0.04
    cT = math.sqrt(G / rho)
    eta_quarter = lowest_mode(2, G, rho, R, 0.0, bulk=2 * G * 1.25 / (3 * 0.5)) * R / cT
    eta_inc = lowest_mode(2, G, rho, R, 0.0) * R / cT
    eta_near = lowest_mode(2, G, rho, R, 0.0, bulk=2 * G * 1.4999 / (3 * 0.0002)) * R / cT
    assert abs(eta_quarter - 2.640) < 2e-3, eta_quarter
    assert abs(eta_near - eta_inc) < 1e-3 * eta_inc, (eta_near, eta_inc)
    return {"eta_l2_poisson_0.25": eta_quarter, "eta_l2_incompressible": eta_inc}


def rayleigh_omega(sigma, rho, R, l=2) -> float:
    return math.sqrt(l * (l - 1) * (l + 2) * sigma / (rho * R**3))


def g_for_period(period, sigma, rho, R, bulk=None) -> float:
    """The G at which the lowest l = 2 mode with surface tension has this period."""
    target = 2 * math.pi / period
    return brentq(lambda g: lowest_mode(2, g, rho, R, sigma, bulk) - target, 1.0, 1e5, xtol=1e-6)


# --- the report -------------------------------------------------------------------------------

def summarise(packings: list[dict]) -> dict:
    """Means and spreads (standard deviation over the seeds) of the packings that did not crystallise."""
    amorphous = [d for d in packings if not d["crystallised"]]
    out = {"packings": len(packings), "crystallised (left out)": len(packings) - len(amorphous),
           "particles": sorted({d["particles"] for d in packings}),
           "finite strain disagrees": sum(not d["finite_strain_agrees"] for d in amorphous)}
    for k in ("G_relaxed", "born_G_density", "born_G_cohesion", "nonaffine_Pa", "first_yield_stress_Pa",
              "first_yield_strain", "mean_flow_stress_Pa"):
        v = [d[k] for d in amorphous]
        out[k] = float(np.mean(v)) if v else float("nan")
        out[k + " std"] = float(np.std(v)) if v else float("nan")
    return out


def drop_radius(particles: int) -> float:
    """The radius of a sphere of `particles` particle volumes V0 (m)."""
    return (3 * particles * V0 / (4 * math.pi)) ** (1 / 3)


def one_box(support: float, seed: int) -> dict:
    """The disordered packing of `seed` at colour support `support` (h), printed as JSON, with
    G R / sigma at the droplet's radius and at 20 d0."""
    box = disordered_packing(seed, liquid(support))
    r_drop = drop_radius(DROPLET_PARTICLES)
    box["G R / sigma (droplet, 20 d0)"] = [box["G_relaxed"] * r / SIGMA for r in (r_drop, 20 * D0)]
    box["first yield stress / (sigma / R_droplet)"] = box["first_yield_stress_Pa"] * r_drop / SIGMA
    print(json.dumps(box, indent=1, default=float))
    return box


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    if "--box" in argv:
        k = argv.index("--box")
        return one_box(float(argv[k + 1]), int(argv[k + 2]))
    out: dict = {"psi_check": check_psi_table(), "sphere_mode_check": check_sphere_modes()}
    half = liquid(0.5)
    assert abs(sigma_per_kappa_for(half.psi) - sigma_per_kappa(D0, RATIO, RHO0)) < 1e-9 * sigma_per_kappa(D0, RATIO, RHO0)
    sigma = SIGMA
    r_drop, r_cube = drop_radius(DROPLET_PARTICLES), drop_radius(CUBE_PARTICLES)
    laplace = 2 * sigma / r_drop
    out["sigma_N_per_m"], out["R_droplet"], out["R_cube_ball"] = sigma, r_drop, r_cube
    out["cohesive sigma_c N/m"], out["mu_Pa"], out["HELD"] = half.cohesive_sigma, half.mu, HELD

    lattices = {"kappa_f": half.kappa}
    for kind in ("sc", "bcc", "fcc"):
        lattices[kind] = lattice_moduli(Lattice(kind, half))
        lattices[kind + " at 2 sigma/R"] = lattice_moduli(Lattice(kind, half), laplace)
    for kind in ("sc", "bcc", "fcc"):
        m = lattices[kind]["moduli_Pa"]
        assert abs(m["C44 simple shear"]["total"] - m["C44 45-deg pure shear"]["total"]) < 1e-3 * abs(m["C44 simple shear"]["total"]) + 1e-3
    out["lattices colour support h/2"] = lattices

    full = liquid(1.0)
    wide = {"sigma_per_kappa": sigma_per_kappa_for(full.psi), "kappa_f for the same sigma": full.kappa}
    for kind in ("sc", "bcc", "fcc"):
        wide[kind + " at 2 sigma/R"] = lattice_moduli(Lattice(kind, full), laplace)
    out["lattices colour support h"] = wide

    scan = {}
    for beta in (0.5, 0.625, 0.75, 0.875, 1.0):
        liq = liquid(beta)
        row = {"kappa_f": liq.kappa, "mu": liq.mu}
        for kind in ("sc", "bcc", "fcc"):
            r = lattice_moduli(Lattice(kind, liq), laplace)
            row[kind] = {"C44": r["moduli_Pa"]["C44 simple shear"]["total"], "Cprime": r["moduli_Pa"]["C' pure shear"]["total"],
                         "C44 cohesion": r["moduli_Pa"]["C44 simple shear"]["cohesion"], "G_voigt": r["G_voigt"],
                         "G_hill": r["G_hill"], "a/d0": r["a/d0"]}
        scan[beta] = row
    out["colour support scan (same sigma, at 2 sigma/R)"] = scan

    out["jittered sc (affine)"] = [jittered_lattice(a) for a in (0.05, 0.1)]
    seeds = (1, 2, 3, 4) if "--quick" not in argv else (1,)
    out["disordered"], out["disordered summary"] = {}, {}
    for beta in DISORDERED_SUPPORTS:
        liq = liquid(beta)
        packings = [disordered_packing(s, liq) for s in seeds]
        for d in packings:  # a relaxation from random positions sometimes crystallises (BCC q6 = 0.51)
            d["crystallised"] = bool(d["q4_q6"][1] > 0.48)
        out["disordered"][beta] = packings
        out["disordered summary"][beta] = {"kappa_f": liq.kappa, "mu": liq.mu, **summarise(packings)}
    if "--large" in argv:  # the size check: two more particles per side at the default colour support
        liq = liquid(COLOUR_SUPPORT)
        out["disordered large"] = disordered_packing(1, liq, n_side=box_side(liq) + 2)
    out["bond_order reference (q4, q6)"] = {k: lattice_bond_order(k) for k in ("sc", "bcc", "fcc")}
    out["droplet bond order"] = droplet_bond_order(Path("validation/out/fig2/run_000/particles/00060.ply"))

    # stresses, strains, periods
    bcc = lattices["bcc"]
    g_values = {"BCC Hill, h/2": bcc["G_hill"]}
    for beta in DISORDERED_SUPPORTS:
        g_values[f"BCC Hill at 2 sigma/R, {beta} h"] = scan[beta]["bcc"]["G_hill"]
        g_values[f"disordered relaxed, {beta} h"] = out["disordered summary"][beta]["G_relaxed"]
    g_values["BCC Voigt at 2 sigma/R, h"] = wide["bcc at 2 sigma/R"]["G_voigt"]
    out["G R / sigma"] = {k: {"R = 8 d0": g * 8 * D0 / sigma, "R = 17 d0": g * 17 * D0 / sigma} for k, g in g_values.items()}
    stresses = {"sigma/R (R = 0.040)": sigma / 0.040, "2 sigma/R (R = 0.040)": 2 * sigma / 0.040,
                "sigma/R droplet": sigma / r_drop, "sigma/R cube ball": sigma / r_cube}
    out["capillary_stress_Pa"] = stresses
    out["strain sigma/(R G), R = 0.040"] = {k: sigma / (0.040 * g) if g > 0 else float("nan") for k, g in g_values.items()}
    periods = {"Rayleigh": 2 * math.pi / rayleigh_omega(sigma, RHO0, 0.040), "measured": MEASURED_PERIOD}
    for k, g in g_values.items():
        if not g > 0:
            continue
        periods[f"elastic only, {k}"] = 2 * math.pi / lowest_mode(2, g, RHO0, 0.040, 0.0)
        if g * 0.040 / sigma < 1:  # capillary-dominated: the lowest root is then a slow shear mode, not
            continue  # the drop's capillary oscillation, which stays near Rayleigh's period
        periods[f"elastic + capillary, {k}"] = 2 * math.pi / lowest_mode(2, g, RHO0, 0.040, sigma)
        periods[f"elastic + capillary, compressible K, {k}"] = 2 * math.pi / lowest_mode(
            2, g, RHO0, 0.040, sigma, bulk=bcc["moduli_Pa"]["bulk modulus"]["total"])
    out["l2_period_s (R = 0.040)"] = periods
    out["G that gives the measured period (with sigma)"] = g_for_period(MEASURED_PERIOD, sigma, RHO0, 0.040)
    if "--json" in argv:
        print(json.dumps(out, indent=1, default=float))
    else:
        report(out)
    return out


def report(out: dict) -> None:
    print(f"psi table vs convolution: {out['psi_check']['max_rel_error_psi']:.1e} (values), "
          f"{out['psi_check']['max_rel_error_dpsi']:.1e} (slopes); Lamb check: {out['sphere_mode_check']}")
    print(f"sigma = {out['sigma_N_per_m']:.4f} N/m (cohesion's share {out['cohesive sigma_c N/m']:.4f}), "
          f"mu = {out['mu_Pa']:.1f} Pa, HELD = {out['HELD']}; R droplet {out['R_droplet']:.4f} m, cube ball {out['R_cube_ball']:.4f} m")
    for title in ("lattices colour support h/2", "lattices colour support h"):
        print(f"\n{title}")
        for kind, r in out[title].items():
            if not isinstance(r, dict):
                print(f"  {kind}: {r:.4g}")
                continue
            m = r["moduli_Pa"]
            print(f"  {kind:14s} a/d0 {r['a/d0']:.5f} rho/rho0 {r['rho/rho0']:.5f}  "
                  + "  ".join(f"{n} {v['total']:.1f} ({v['density']:.1f} + {v['cohesion']:.1f})" for n, v in m.items())
                  + f"  G_V {r['G_voigt']:.1f} G_H {r['G_hill']:.1f}  "
                  + f"  ideal strength {r['ideal_strength_Pa']:.0f} Pa at gamma {r['ideal_strength_strain']:.3f}")
        conv = out[title][next(k for k in out[title] if isinstance(out[title][k], dict))]
        print("  convergence (first lattice, C44 total by step):",
              [(c[0], round(c[3], 3)) for c in conv["moduli_Pa"]["C44 simple shear"]["convergence [step, density, cohesion, total]"]])
    print("\ncolour support scan (kappa_f for the same sigma; moduli at 2 sigma/R):")
    for beta, row in out["colour support scan (same sigma, at 2 sigma/R)"].items():
        print(f"  support {beta} h: kappa_f {row['kappa_f']:.4f} mu {row['mu']:.0f}  " + "  ".join(
            f"{k}: C44 {v['C44']:.2f} (cohesion {v['C44 cohesion']:.2f}) C' {v['Cprime']:.2f} G_V {v['G_voigt']:.2f} G_H {v['G_hill']:.2f}"
            for k, v in row.items() if isinstance(v, dict)))
    print("\njittered sc, affine:", out["jittered sc (affine)"])
    print("\ndisordered packings:")
    large = [out["disordered large"]] if "disordered large" in out else []
    for d in [d for packings in out["disordered"].values() for d in packings] + large:
        print({k: v for k, v in d.items() if k != "stress_curve [gamma, tau]"})
        print("  stress curve:", " ".join(f"{g:.3f}:{t:.2f}" for g, t in d["stress_curve [gamma, tau]"]))
    print("\ndisordered, the packings that did not crystallise (mean, std over seeds):")
    for beta, summary in out["disordered summary"].items():
        print(f"  support {beta} h:", summary)
    print("\nbond order (q4, q6):", out["bond_order reference (q4, q6)"], out["droplet bond order"])
    print("\nG R / sigma:")
    for k, v in out["G R / sigma"].items():
        print(f"  {k}: " + "  ".join(f"{r} {x:.4g}" for r, x in v.items()))
    for key in ("capillary_stress_Pa", "strain sigma/(R G), R = 0.040", "l2_period_s (R = 0.040)"):
        print(f"\n{key}:")
        for k, v in out[key].items():
            print(f"  {k}: {v:.4g}")
    print(f"\nG that gives the measured period with sigma: {out['G that gives the measured period (with sigma)']:.1f} Pa")


if __name__ == "__main__":
    main()
