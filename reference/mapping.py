"""Mapping of Eq. (1)'s parameter sets onto YADE's Hertz–Mindlin materials (the ``hertz-mindlin`` law).

YADE's ``Ip2_FrictMat_FrictMat_MindlinPhys`` derives each contact's stiffness from Young's moduli E, Poisson's
ratio ν and the radii: kno = 4/3 E* sqrt(R*), kso = 8 G* sqrt(R*), with R* = a_i a_j/(a_i + a_j) between discs
and R* ≈ a (``hertzian=True``) at a wall. Its damping is cn = 2 β sqrt(m_e · 1.5 kno sqrt δ). The choices:

* **E** so that kno equals Lee's k_n for the mean pair (two discs of the scene's mean radius; one at a wall).
  The mean radius is that of the discs the scene actually holds (:func:`reference_radius`): the mean of an
  explicit list, else ``particles.mean`` (the mean of the Gaussian, symmetric in its redraw interval, or the
  mono radius). A scene of two 1 cm discs is then exact Hertz with Lee's k_n, not ~3× stiffer.
  The particle material is fixed by the particle–particle k_n, each wall material by its own k_n.
* **ν = 0.5** for every material: the smallest kso/kno that YADE allows (kso = kno for like materials).
  Lee's shear spring is linear (k_s = 1e4 dyn/cm); Mindlin's is kso sqrt(δ) ≈ 5e4 dyn/cm at a typical
  overlap of 3e-3 cm, so the native shear springs stay stiffer than Lee's. kso cannot be set per material.
* **β** so that a head-on impact of the mean pair at ``V_REF`` has Lee's restitution (with the scene's
  ``normal`` option). Lee's e grows slowly with impact speed (ζ ∝ v0^-1/5); Mindlin's does not, so slower
  impacts are damped more in Lee's law than in the native one. Two cases need no integration: γ_n = 0 (both
  contacts conservative: e = 1, β = 0), and a ``literal`` contact damped beyond :data:`ZETA_STICK`, whose
  overlap creeps back towards 0 without ever separating (e = 0: no β matches). A contact so damped that no β
  in [0, ``BETA_MAX``] reaches its restitution has no mapping either; :class:`MappingError` names the
  parameter. Each impact is bounded (:data:`reference.impact.MAX_EVALUATIONS`).
* **β_s** so that cs = 2 β_s sqrt(m_e ks) equals γ_s m_e at the reference overlap (0 when γ_s = 0).
* μ per pair kind is passed to YADE by a ``MatchMaker`` (tan φ = μ).

Residual differences of the native model from Eq. (1): kno varies as sqrt(R*) with the radii (±20 % for
sd/mean = 0.2), damping ∝ δ^{1/4} instead of constant, kso sqrt(δ) instead of k_s, and the truncated,
incremental Cundall–Strack shear spring. Standard library, numpy and scipy.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import brentq

from .impact import ImpactNotEnded, hertz_scale, lee_force, mindlin_force, restitution
from .particles import disc_masses

NU = 0.5
V_REF = 20.0          # cm/s: reference impact speed for matching restitution
WALL_RADIUS_FACTOR = 1e8  # YADE's Ig2_Wall_Sphere_ScGeom(hertzian=True): refR1 = 1e8 * a
PAIR_KINDS = ("particle", "side", "bottom")
BETA_MAX = 20.0       # upper end of the β search: Mindlin's e(20) = 5.2e-4, at any k_n, m and v0
# In units of δ_s = (m v0²/k_n)^{2/5} and t_s = δ_s/v0, Lee's impact is x'' = -x^{3/2} - ζ x', x(0) = 0,
# x'(0) = 1, with ζ = γ_n t_s alone. With attraction (literal) it separates only for ζ < 1.12799 (bisection on
# the separation of that equation, integrated to t = 1e6 t_s); beyond, the overlap creeps back towards 0.
ZETA_STICK = 1.12799


class MappingError(ValueError):
    """No Hertz–Mindlin β reproduces the contact's restitution; the message says what to change."""


def wall_reduced_radius(a):
    """R* of a disc of radius a at a wall as YADE computes it with ``hertzian=True``."""
    return a * WALL_RADIUS_FACTOR / (WALL_RADIUS_FACTOR + 1.0)


def shear_modulus(e: float, nu: float = NU) -> float:
    return e / (2.0 * (1.0 + nu))


def reference_radius(scene: dict) -> float:
    """The radius of the mean pair (cm): the mean of an explicit radius list, else ``particles.mean``."""
    p = scene["particles"]
    if p["radii"] == "explicit":
        return float(np.mean(p["radius"]))
    return float(p["mean"])


def young_moduli(scene: dict) -> dict:
    """Young's modulus of the particle material and of each wall material (dyn/cm²), keyed by pair kind."""
    a = reference_radius(scene)
    c = scene["contact"]
    e_star_pp = c["particle"]["kn"] / (4.0 / 3.0 * math.sqrt(a / 2.0))
    e_p = 2.0 * (1.0 - NU ** 2) * e_star_pp
    moduli = {"particle": e_p}
    for kind in ("side", "bottom"):
        e_star_w = c[kind]["kn"] / (4.0 / 3.0 * math.sqrt(wall_reduced_radius(a)))
        inverse = 1.0 / e_star_w - (1.0 - NU ** 2) / e_p
        if inverse <= 0:
            raise ValueError(f"contact.{kind}.kn is too large for a Hertz–Mindlin wall material: "
                             f"it needs k_n,wall < {4/3*math.sqrt(a)*e_p/(1-NU**2):.4g}")
        moduli[kind] = (1.0 - NU ** 2) / inverse
    return moduli


def effective_moduli(e1: float, e2: float) -> tuple[float, float]:
    """E* and G* of a contact between two materials of the same ν (YADE's combination rules)."""
    e_star = e1 * e2 / ((1.0 - NU ** 2) * e2 + (1.0 - NU ** 2) * e1)
    g_star = 1.0 / ((2.0 - NU) / shear_modulus(e1) + (2.0 - NU) / shear_modulus(e2))
    return e_star, g_star


def mean_pair(scene: dict, kind: str) -> tuple[float, float]:
    """Effective mass (g) and k_n of the mean pair of a kind: two mean discs, or one mean disc at a wall."""
    m = float(disc_masses(np.array([reference_radius(scene)]), scene["particles"]["density"],
                          scene["options"]["mass"])[0])
    return (m / 2.0 if kind == "particle" else m), scene["contact"][kind]["kn"]


def damping_number(kn: float, gn: float, m_e: float, v0: float = V_REF) -> float:
    """ζ = γ_n t_s of Lee's impact (see :data:`ZETA_STICK`): k_n in dyn/cm^1.5, γ_n in 1/s, m_e in g, v0 in cm/s."""
    return gn * (m_e * v0 ** 2 / kn) ** 0.4 / v0


def lee_restitution(kn: float, gn: float, m_e: float, end: str) -> float:
    """Lee's restitution of the pair at V_REF (k_n in dyn/cm^1.5, γ_n in 1/s, m_e in g); raises MappingError
    for an impact that does not end, worded for the caller to name the contact set."""
    zeta = damping_number(kn, gn, m_e)
    if end == "overlap" and zeta >= ZETA_STICK:
        raise MappingError(f"gn = {gn:g} 1/s damps the mean pair's impact at {V_REF:g} cm/s so much that it never "
                           f"separates (options.normal = 'literal': the overlap creeps back towards 0); lower gn "
                           f"below {gn * ZETA_STICK / zeta:.4g}, or set options.normal = 'clamped'")
    try:
        return restitution(lee_force(kn, gn, m_e), m_e, V_REF, end=end)
    except ImpactNotEnded as err:
        raise MappingError(f"gn = {gn:g} 1/s: the mean pair's impact at {V_REF:g} cm/s is too slow to compute "
                           f"({err}); lower gn") from None


@functools.lru_cache(maxsize=256)
def matched_betan(kn: float, gn: float, m_e: float, normal: str) -> float:
    """β for which YADE's Mindlin damping gives Lee's restitution at V_REF for this pair (k_n in dyn/cm^1.5,
    γ_n in 1/s, m_e in g); raises MappingError, worded for the caller to name the contact set."""
    if gn == 0.0:
        return 0.0                       # undamped: both laws conservative, e = 1
    target = lee_restitution(kn, gn, m_e, "overlap" if normal == "literal" else "force")
    if target >= 1.0 - 1e-12:
        return 0.0
    e_of = functools.lru_cache(maxsize=None)(           # brentq's first two calls then cost nothing more
        lambda beta: restitution(mindlin_force(kn, beta, m_e), m_e, V_REF, end="force", rtol=1e-9))
    if e_of(0.0) <= target:
        return 0.0                       # damping below the integration's resolution of e
    if e_of(BETA_MAX) >= target:
        raise MappingError(f"gn = {gn:g} 1/s gives the mean pair restitution {target:.3g} at {V_REF:g} cm/s, "
                           f"below the {e_of(BETA_MAX):.3g} of the strongest Hertz-Mindlin damping searched "
                           f"(beta = {BETA_MAX:g}): lower gn")
    return brentq(lambda beta: e_of(beta) - target, 0.0, BETA_MAX, xtol=1e-8)


def mindlin_materials(scene: dict) -> dict:
    """Everything YADE needs, per pair kind: E of the non-particle side, ν, β_n, β_s and μ.

    Returns ``{"nu": ν, "young": {kind: E}, "betan": {kind: β}, "betas": {kind: β_s}, "mu": {kind: μ}}``.
    """
    young = young_moduli(scene)
    betan, betas = {}, {}
    for kind in PAIR_KINDS:
        m_e, kn = mean_pair(scene, kind)
        c = scene["contact"][kind]
        try:
            betan[kind] = matched_betan(kn, c["gn"], m_e, scene["options"]["normal"])
        except MappingError as err:
            raise MappingError(f"contact.{kind}.{err}") from None
        d_ref, _ = hertz_scale(m_e, kn, V_REF)
        e_other = young["particle" if kind == "particle" else kind]
        _, g_star = effective_moduli(young["particle"], e_other)
        a = reference_radius(scene)
        r_star = a / 2.0 if kind == "particle" else wall_reduced_radius(a)
        ks_ref = 8.0 * g_star * math.sqrt(r_star) * math.sqrt(d_ref)
        betas[kind] = c["gs"] * m_e / (2.0 * math.sqrt(m_e * ks_ref)) if c["gs"] > 0 else 0.0
    return {"nu": NU, "young": young, "betan": betan, "betas": betas,
            "mu": {k: scene["contact"][k]["mu"] for k in PAIR_KINDS}}


def mindlin_contact_parameters(scene: dict, kind: str, a_i, a_j=None) -> dict:
    """Per-contact kno, kso (dyn/cm^1.5) and β_n, β_s, μ as YADE's Ip2 computes them; a_i, a_j (M,) radii,
    a_j None for a wall of the given kind."""
    mat = mindlin_materials_cached(scene)
    e_other = mat["young"]["particle" if kind == "particle" else kind]
    e_star, g_star = effective_moduli(mat["young"]["particle"], e_other)
    a_i = np.asarray(a_i, float)
    r_star = wall_reduced_radius(a_i) if a_j is None else a_i * a_j / (a_i + a_j)
    root = np.sqrt(r_star)
    return {"kno": 4.0 / 3.0 * e_star * root, "kso": 8.0 * g_star * root, "betan": mat["betan"][kind],
            "betas": mat["betas"][kind], "mu": mat["mu"][kind]}


def mindlin_materials_cached(scene: dict) -> dict:
    key = repr((scene["particles"], scene["contact"], scene["options"]))
    if key not in _MATERIALS:
        _MATERIALS[key] = mindlin_materials(scene)
    return _MATERIALS[key]


_MATERIALS: dict = {}
