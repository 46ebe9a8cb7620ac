"""Eq. (1) of Lee (1993) as LAMMPS's GRANULAR package (Debian's ``lmp``, 29 Sep 2021 - Update 2): the mapping.

A resolved scene and its discs' radii become the parameters of one LAMMPS input (:mod:`compare.lammps.inputs`
writes it). What each part of Eq. (1) and of the scene's recorded options becomes, and how close it gets:

+-----------------------------+----------------------------------------------------------+----------------------+
| Eq. (1) / scene             | LAMMPS                                                   | exact?               |
+=============================+==========================================================+======================+
| F_n elastic k_n δ^{3/2},    | ``pair_style granular`` ``hertz k``: F = k sqrt(R* δ) δ, | within ±(s^½ − 1),   |
| k_n constant                | R* = a_i a_j/(a_i + a_j): k = k_n/sqrt(R*) per pair of   | recorded (below)     |
|                             | atom types, a type per radius class                      |                      |
+-----------------------------+----------------------------------------------------------+----------------------+
| walls: a_j = ∞, m_e = m_i,  | ``fix wall/gran granular``, one per wall and radius      | within ±(s_w^½ − 1)  |
| the side | bottom set       | group, k = k_n/sqrt(a) of the group's radius             |                      |
+-----------------------------+----------------------------------------------------------+----------------------+
| −γ_n m_e v_n                | ``damping mass_velocity`` η_n0 = γ_n (η_n0 m_eff)        | yes                  |
+-----------------------------+----------------------------------------------------------+----------------------+
| ``normal`` literal|clamped | default | ``limit_damping`` (F_n ≥ 0)                   | yes                  |
+-----------------------------+----------------------------------------------------------+----------------------+
| −γ_s m_e v_s                | ``tangential linear_history`` x_γ,t = γ_s/γ_n            | yes; γ_n = 0 < γ_s   |
|                             |                                                          | refused              |
+-----------------------------+----------------------------------------------------------+----------------------+
| −sign(ds) min(k_s|ds|,      | ``linear_history`` k_t = k_s, μ_s = μ, cap μ_s|F_n| with | ``truncated`` only   |
| μ|F_n|)                     | the damping in F_n (``Fncrit = |Fntot|``), the spring    | (``total`` refused)  |
|                             | reset to the cap when it slides                          |                      |
+-----------------------------+----------------------------------------------------------+----------------------+
| sidewall at velocity v      | ``shear y v``: the plane's velocity, it stays in place   | yes                  |
+-----------------------------+----------------------------------------------------------+----------------------+
| wall at A sin 2πft          | ``wiggle y A 1/f`` moves it by A(1 − cos 2πf t') from    | yes, when 1/(4 f dt) |
|                             | the step t' = 0 its fix is defined: defined a quarter    | is a whole number    |
|                             | period before the run, its plane at rest − A, it is at   |                      |
|                             | A sin 2πft with velocity 2πfA cos 2πft                   |                      |
+-----------------------------+----------------------------------------------------------+----------------------+
| 2-D discs, no rotation      | ``dimension 2``, ``fix enforce2d``, ``fix nve``          | yes                  |
+-----------------------------+----------------------------------------------------------+----------------------+
| ``mass`` disc | sphere      | per-atom density ρ_3 = 3ρ/(4a), so that 4/3 π a³ ρ_3 =   | yes                  |
|                             | ρπa² | ρ_3 = ρ                                           |                      |
+-----------------------------+----------------------------------------------------------+----------------------+
| gravity (0, −g)             | ``fix gravity g vector 0 -1 0``                          | yes                  |
+-----------------------------+----------------------------------------------------------+----------------------+
| integrator                  | velocity-Verlet (``fix nve``): leapfrog's positions,     | engine               |
|                             | forces from x_n and v_{n−1/2}; full-step velocities      |                      |
+-----------------------------+----------------------------------------------------------+----------------------+

**Constant k_n for polydisperse radii.** LAMMPS's Hertz stiffness grows as sqrt(R*) and takes one coefficient per
pair of atom types; ``hertz/material`` (E, ν) has the same sqrt(R*) and adds nothing. So the discs are sorted into
radius classes, each class an atom type whose radius r_c is the geometric mean of the smallest and largest radius
in it; a class spans a factor s² (every radius within a factor s of r_c). Since R* is increasing in each radius
and homogeneous of degree one, the true R* of any pair lies within a factor s of the classes' R*, and the
realised stiffness k sqrt(R*_true) = k_n sqrt(R*_true/R*_classes) is within a factor s^{±½} of k_n: the bound
recorded in meta.json (``lammps.kn_error``). :data:`TYPE_LIMIT` classes (``pair_coeff`` for every pair of them)
keep it within 0.2 % for any radii in the schema's [0.05, 0.15]; walls need one fix per radius group, and LAMMPS
holds at most 32 groups, so the wall contacts use :data:`GROUP_LIMIT` coarser groups (unions of consecutive
types: within 1.0 %). Monodisperse discs are one class: exact. Each disc's own wall error is summarised too.

Refused (:class:`Unsupported`, naming the key): ``options.shear_history = 'total'``; a schedule; a wall moving at
constant velocity along its own normal or vibrating in two directions at once; a vibration whose quarter period
is not a whole number of steps; γ_s > 0 with γ_n = 0.

Wall positions (the ``wall_pos`` series) are those at which LAMMPS's fixes put the walls at each step
(:func:`wall_positions`: the wiggle formula of ``fix wall/gran``, and for a plane moving in itself its reference
point carried along at the velocity the fix gives it); tier 0 checks LAMMPS's walls against Lee's formula through
discs that ride them (tests/test_lammps_engine.py). Standard library and numpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reference.particles import disc_masses
from reference.scenes import WALLS

TYPE_LIMIT = 128  # atom types (radius classes): pair_coeff for each of their T(T+1)/2 pairs
GROUP_LIMIT = 29  # radius groups of the wall fixes: LAMMPS holds 32 groups, 'all' one of them, two left spare
WHOLE_STEPS = 1e-9  # a quarter period within this many steps of a whole number is whole

# The wall planes: LAMMPS's style, its coordinate and whether the wall is the low or the high side of the box.
PLANES = {"left": ("xplane", 0, "lo"), "right": ("xplane", 0, "hi"), "bottom": ("yplane", 1, "lo")}
AXES = "xy"
PARAMETER_SET = {"left": "side", "right": "side", "bottom": "bottom"}


class Unsupported(ValueError):
    """A scene that LAMMPS's granular model cannot run as the scene says; the message names the key."""


@dataclass(frozen=True)
class RadiusClasses:
    """Discs sorted into classes by radius: ``index`` (N,) the class of each disc (0 = smallest radii),
    ``radius`` (C,) each class's radius (geometric mean of its smallest and largest disc), ``spread`` s: every
    disc within a factor s of its class's radius."""

    index: np.ndarray
    radius: np.ndarray
    spread: float

    @property
    def count(self) -> int:
        return len(self.radius)


def greedy_classes(sorted_log: np.ndarray, width: float) -> np.ndarray:
    """Start of each class when sorted log-radii are covered greedily by intervals of ``width``: indices (C,)."""
    starts, k = [], 0
    while k < len(sorted_log):
        starts.append(k)
        k = int(np.searchsorted(sorted_log, sorted_log[k] + width, side="right"))
    return np.array(starts, int)


def radius_classes(radius: np.ndarray, limit: int) -> RadiusClasses:
    """At most ``limit`` classes of the smallest spread (bisection on the log-width of a greedy cover)."""
    radius = np.asarray(radius, float)
    log = np.log(radius)
    order = np.argsort(log, kind="stable")
    sorted_log = log[order]
    if len(np.unique(sorted_log)) <= limit:
        width = 0.0  # a class per distinct radius: exact
    else:
        lo, hi = 0.0, float(sorted_log[-1] - sorted_log[0])
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if len(greedy_classes(sorted_log, mid)) <= limit else (mid, hi)
        width = hi
    starts = greedy_classes(sorted_log, width)
    ends = np.append(starts[1:], len(sorted_log)) - 1
    centre = np.exp(0.5 * (sorted_log[starts] + sorted_log[ends]))
    spread = float(np.exp(0.5 * np.max(sorted_log[ends] - sorted_log[starts])))
    index = np.empty(len(radius), int)
    index[order] = np.repeat(np.arange(len(starts)), ends - starts + 1)
    return RadiusClasses(index=index, radius=centre, spread=spread)


def nested_groups(radius: np.ndarray, types: RadiusClasses, limit: int) -> tuple[RadiusClasses, list]:
    """The wall groups: at most ``limit`` classes of the discs, each a union of consecutive ``types``; returns
    the groups and, per group, its (first, last) type (0-based)."""
    lo = np.array([radius[types.index == t].min() for t in range(types.count)])
    hi = np.array([radius[types.index == t].max() for t in range(types.count)])

    def cover(width):
        spans, t = [], 0
        while t < types.count:
            u = t
            while u + 1 < types.count and math.log(hi[u + 1] / lo[t]) <= width:
                u += 1
            spans.append((t, u))
            t = u + 1
        return spans

    span = math.log(hi[-1] / lo[0])
    if types.count <= limit:
        spans = [(t, t) for t in range(types.count)]
    else:
        a, b = 0.0, span
        for _ in range(60):
            mid = 0.5 * (a + b)
            a, b = (a, mid) if len(cover(mid)) <= limit else (mid, b)
        spans = cover(b)
    centre = np.array([math.sqrt(lo[t] * hi[u]) for t, u in spans])
    spread = max(math.sqrt(hi[u] / lo[t]) for t, u in spans)
    of_type = np.empty(types.count, int)
    for g, (t, u) in enumerate(spans):
        of_type[t:u + 1] = g
    return RadiusClasses(index=of_type[types.index], radius=centre, spread=spread), spans


def with_truncated_history(scene: dict) -> dict:
    """``scene`` with ``options.shear_history = 'truncated'``, the one history LAMMPS has (a copy)."""
    return {**scene, "options": {**scene["options"], "shear_history": "truncated"}}


def check_scene(scene: dict) -> None:
    """Raise :class:`Unsupported` naming the key when LAMMPS's granular model cannot run ``scene`` as it says."""
    if scene["options"]["shear_history"] != "truncated":
        raise Unsupported("'options.shear_history' = 'total' has no LAMMPS counterpart: linear_history is reset at "
                          "the Coulomb cap; give options.shear_history=truncated (the reference's twin of it)")
    if scene.get("schedule"):
        raise Unsupported(f"'schedule.key' = '{scene['schedule']['key']}': a scheduled parameter is run by the "
                          "reference engine only")
    for kind, c in scene["contact"].items():
        if c["gs"] > 0 and c["gn"] == 0:
            raise Unsupported(f"'contact.{kind}.gs' = {c['gs']:g} with contact.{kind}.gn = 0: LAMMPS's tangential "
                              "damping is x_gammat times the normal one, so it cannot be > 0 without normal damping")
    for name in WALLS:
        wall_motion(scene, name)


def wall_motion(scene: dict, name: str) -> dict:
    """How LAMMPS moves wall ``name``: {"keyword": "" | "shear AXIS V" | "wiggle AXIS A PERIOD", "normal": the
    wall's coordinate, "shift": how far its plane is placed from rest (−A for a wiggle along the normal), "quarter":
    the steps of a quarter period (0 without a wiggle)}. Raises :class:`Unsupported` naming the key."""
    w, (_, normal, _) = scene["walls"][name], PLANES[name]
    tangent = 1 - normal
    out = {"keyword": "", "normal": normal, "shift": 0.0, "quarter": 0}
    if w["motion"] == "velocity":
        if w["velocity"][normal] != 0:
            raise Unsupported(f"'walls.{name}.velocity' = {w['velocity']} moves the wall along its normal; LAMMPS's "
                              "fix wall/gran shear moves a plane only within itself")
        if w["velocity"][tangent] != 0:
            out["keyword"] = f"shear {AXES[tangent]} {w['velocity'][tangent]!r}"
    elif w["motion"] == "sine":
        moving = [axis for axis in (0, 1) if w["amplitude"][axis] != 0]
        if len(moving) == 2:
            raise Unsupported(f"'walls.{name}.amplitude' = {w['amplitude']} vibrates the wall in two directions; "
                              "LAMMPS's fix wall/gran wiggle moves it along one")
        if moving:
            axis, amplitude, f = moving[0], w["amplitude"][moving[0]], w["frequency"]
            quarter = 1.0 / (4.0 * f * scene["run"]["dt"])
            if abs(quarter - round(quarter)) > WHOLE_STEPS:
                raise Unsupported(f"'walls.{name}.frequency' = {f:g}: LAMMPS's wiggle moves a wall by A(1 - cos 2 pi "
                                  "f t) from the step its fix is defined, so the drive A sin 2 pi f t is that wiggle a "
                                  f"quarter period later, 1/(4 f run.dt) = {quarter:g} steps, which must be a whole "
                                  "number")
            out.update(keyword=f"wiggle {AXES[axis]} {amplitude!r} {1.0 / f!r}", quarter=int(round(quarter)),
                       shift=-amplitude if axis == normal else 0.0)
    return out


def hertz_coefficient(kn: float, r_star: np.ndarray) -> np.ndarray:
    """LAMMPS's ``hertz`` k that gives k_n δ^{3/2} at reduced radius r_star: F = k sqrt(R* δ) δ."""
    return kn / np.sqrt(r_star)


def granular_model(k: float, c: dict, normal_option: str) -> str:
    """The granular model words of one contact: hertz k, mass_velocity γ_n, linear_history k_s x_γt μ."""
    xgammat = c["gs"] / c["gn"] if c["gn"] > 0 else 0.0
    words = (f"hertz {k!r} {c['gn']!r} damping mass_velocity tangential linear_history {c['ks']!r} {xgammat!r} "
             f"{c['mu']!r}")
    return words + (" limit_damping" if normal_option == "clamped" else "")


def density3(radius: np.ndarray, density: float, mass_option: str) -> np.ndarray:
    """Per-atom density that makes LAMMPS's sphere mass 4/3 π a³ ρ_3 the scene's disc or sphere mass."""
    return disc_masses(radius, density, mass_option) / (4.0 / 3.0 * math.pi * radius ** 3)


@dataclass
class Mapping:
    """A scene's LAMMPS parameters for one packing's radii (:func:`map_scene`)."""

    scene: dict
    radius: np.ndarray
    types: RadiusClasses
    groups: RadiusClasses
    group_types: list          # per group: (first, last) type, 0-based
    motions: dict              # wall name -> :func:`wall_motion`
    start_step: int            # LAMMPS's step at the start of the driven phase

    @property
    def pair_models(self) -> list[tuple[int, int, str]]:
        """(I, J, model words) for every pair of types, 1-based, I <= J."""
        c, normal = self.scene["contact"]["particle"], self.scene["options"]["normal"]
        r = self.types.radius
        out = []
        for i in range(self.types.count):
            for j in range(i, self.types.count):
                k = float(hertz_coefficient(c["kn"], r[i] * r[j] / (r[i] + r[j])))
                out.append((i + 1, j + 1, granular_model(k, c, normal)))
        return out

    def wall_model(self, name: str, group: int) -> str:
        c = self.scene["contact"][PARAMETER_SET[name]]
        return granular_model(float(hertz_coefficient(c["kn"], self.groups.radius[group])), c,
                              self.scene["options"]["normal"])

    def wall_plane(self, name: str) -> str:
        """'xplane 0.0 NULL', 'xplane NULL 3.0' or 'yplane 0.0 NULL', shifted for a wiggle along the normal."""
        style, _, side = PLANES[name]
        rest = self.scene["box"]["width"] if name == "right" else 0.0
        at = repr(rest + self.motions[name]["shift"])
        return f"{style} {at} NULL" if side == "lo" else f"{style} NULL {at}"

    def creation_steps(self) -> dict:
        """The LAMMPS step at which each wall's fixes are defined: a quarter period before the run for a wiggle."""
        return {name: self.start_step - m["quarter"] for name, m in self.motions.items()}

    def kn_errors(self) -> dict:
        """The stiffness the classes give, relative to k_n: bounds for every pair and wall contact, and each disc's
        own error at a wall (realised k / k_n − 1 = sqrt(a / r_group) − 1)."""
        wall = np.sqrt(self.radius / self.groups.radius[self.groups.index]) - 1.0
        return {"particle_bound": math.sqrt(self.types.spread) - 1.0, "wall_bound": math.sqrt(self.groups.spread) - 1.0,
                "wall_max_abs": float(np.max(np.abs(wall))), "wall_mean_abs": float(np.mean(np.abs(wall)))}

    def meta(self) -> dict:
        """The mapping's parameters for meta.json."""
        return {"types": self.types.count, "type_radius_cm": self.types.radius.tolist(),
                "type_spread": self.types.spread,
                "wall_groups": self.groups.count, "group_radius_cm": self.groups.radius.tolist(),
                "group_types": [[t + 1, u + 1] for t, u in self.group_types], "group_spread": self.groups.spread,
                "kn_error": self.kn_errors(),
                "walls": {name: {"plane": self.wall_plane(name), "motion": m["keyword"] or "fixed",
                                 "defined_at_step": self.creation_steps()[name]} for name, m in self.motions.items()},
                "start_step": self.start_step,
                "per_atom_density": "3 rho / (4 a) (disc mass)" if self.scene["options"]["mass"] == "disc" else "rho",
                "pair": "granular hertz k = kn / sqrt(R* of the types' radii), damping mass_velocity gn, "
                        "tangential linear_history ks gs/gn mu" +
                        (", limit_damping" if self.scene["options"]["normal"] == "clamped" else "")}


def map_scene(scene: dict, radius, types: int = TYPE_LIMIT, groups: int = GROUP_LIMIT) -> Mapping:
    """The LAMMPS parameters of ``scene`` for discs of ``radius`` (N,), with at most ``types`` radius classes and
    ``groups`` wall groups (the benchmark's speed peer: one of each); raises :class:`Unsupported`."""
    check_scene(scene)
    radius = np.asarray(radius, float)
    classes = radius_classes(radius, types)
    groups, spans = nested_groups(radius, classes, groups)
    motions = {name: wall_motion(scene, name) for name in WALLS}
    quarter = max(m["quarter"] for m in motions.values())
    every = scene["run"]["snapshot_every"]  # a multiple of sample_every: outputs fall on multiples of both
    start = every * math.ceil(quarter / every) if quarter else 0
    return Mapping(scene=scene, radius=radius, types=classes, groups=groups, group_types=spans, motions=motions,
                   start_step=start)


def wall_positions(mapping: Mapping, steps: np.ndarray) -> np.ndarray:
    """Where LAMMPS's fixes have the walls at driven steps ``steps`` (T,): (T, 3, 2) cm, walls left, right, bottom.

    A wiggle along the normal: the fix's plane lo + A − A cos(ω n dt), n the steps since the fix was defined, lo
    the plane given (rest − A). A plane moving within itself (shear, or wiggle along it) stays where it is; its
    reference point is carried along at the fix's velocity (v t, or the integral of A ω sin(ω n dt) from the run's
    start)."""
    scene = mapping.scene
    dt, width = scene["run"]["dt"], scene["box"]["width"]
    steps = np.asarray(steps, float)
    out = np.zeros((len(steps), 3, 2))
    out[:, 1, 0] = width
    for w, name in enumerate(WALLS):
        m, wall = mapping.motions[name], scene["walls"][name]
        if not m["keyword"]:
            continue
        word, axis = m["keyword"].split()[:2]
        axis = AXES.index(axis)
        if word == "shear":
            out[:, w, axis] += wall["velocity"][axis] * steps * dt
            continue
        amplitude, omega = wall["amplitude"][axis], 2.0 * math.pi * wall["frequency"]
        n = steps + m["quarter"]
        if axis == m["normal"]:
            out[:, w, axis] += m["shift"] + amplitude - amplitude * np.cos(omega * n * dt)
        else:
            out[:, w, axis] += amplitude * (math.cos(omega * m["quarter"] * dt) - np.cos(omega * n * dt))
    return out
