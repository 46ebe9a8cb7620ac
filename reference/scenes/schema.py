"""The scene schema: every key a scene file may hold, its type, default and allowed range.

A scene is a nested ``dict`` (the parsed TOML file). :func:`resolve` checks it against :data:`SCHEMA`,
fills in the defaults (the paper's common parameters) and returns a complete, validated copy.
Both engines read only resolved scenes, so a value is defined here and nowhere else.

Units are CGS throughout: cm, g, s, dyn.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Callable


class SceneError(ValueError):
    """A scene file or an override is invalid; the message names the key and the allowed values."""


@dataclass(frozen=True)
class Field:
    """One leaf of the schema: ``kind`` is the expected type, ``check`` returns an error text or None."""

    kind: type | tuple
    default: Any
    doc: str
    check: Callable[[Any], str | None] | None = None


def positive(x):
    return None if x > 0 else "must be > 0"


def non_negative(x):
    return None if x >= 0 else "must be >= 0"


def one_of(*choices):
    def check(x):
        return None if x in choices else f"must be one of {', '.join(map(repr, choices))}"
    return check


def vector2(x):
    if len(x) != 2 or not all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in x):
        return "must be a list of two finite numbers [x, y]"
    return None


def contact_set(kn, ks, gn, mu, gs=0.0):
    """Schema of one parameter set of Eq. (1): k_n [dyn/cm^1.5], k_s [dyn/cm], γ_n, γ_s [1/s], μ."""
    return {
        "kn": Field(float, kn, "Hertz normal stiffness k_n [dyn cm^-3/2]", positive),
        "ks": Field(float, ks, "shear spring stiffness k_s [dyn/cm]", non_negative),
        "gn": Field(float, gn, "normal damping γ_n [1/s] (force = γ_n m_e v_n)", non_negative),
        "gs": Field(float, gs, "shear damping γ_s [1/s]", non_negative),
        "mu": Field(float, mu, "Coulomb friction coefficient μ", non_negative),
    }


def wall(motion="fixed", velocity=(0.0, 0.0), amplitude=(0.0, 0.0), frequency=0.0):
    """Schema of one rigid kinematic wall; its displacement d(t) is 0, velocity·t or amplitude·sin(2π f t)."""
    return {
        "motion": Field(str, motion, "fixed | velocity | sine", one_of("fixed", "velocity", "sine")),
        "velocity": Field(list, list(velocity), "constant velocity [vx, vy] in cm/s (motion = velocity)", vector2),
        "amplitude": Field(list, list(amplitude), "sinusoid amplitude [Ax, Ay] in cm (motion = sine)", vector2),
        "frequency": Field(float, frequency, "sinusoid frequency f in Hz (motion = sine)", non_negative),
    }


STARTS = ("random", "hexagonal", "square")
SCHEDULED_KEYS = ("contact.side.mu", "contact.bottom.mu")  # what a schedule may change during a run
LATTICES = ("hexagonal", "square")

SCHEMA: dict = {
    "name": Field(str, "scene", "scene name, used in outputs"),
    "description": Field(str, "", "one line describing the scene"),
    "box": {
        "width": Field(float, 3.0, "box width W in cm (left wall x = 0, right wall x = W)", positive),
        "n": Field(int, 150, "number of discs", positive),
        "fill_height": Field(float, 0.0, "height of the random-insertion region in cm; 0 = automatic", non_negative),
    },
    "particles": {
        "radii": Field(str, "gaussian", "gaussian | mono | explicit", one_of("gaussian", "mono", "explicit")),
        "mean": Field(float, 0.1, "mean radius (gaussian) or the radius (mono), cm", positive),
        "sd": Field(float, 0.02, "standard deviation of the gaussian radius, cm", non_negative),
        "min": Field(float, 0.05, "radii outside [min, max] are redrawn, cm", positive),
        "max": Field(float, 0.15, "radii outside [min, max] are redrawn, cm", positive),
        "density": Field(float, 0.5, "material density ρ in g/cm^3 (g/cm^2 for disc mass)", positive),
        "pos": Field(list, [], "explicit: positions [[x, y], ...] in cm"),
        "radius": Field(list, [], "explicit: radii [a, ...] in cm"),
        "vel": Field(list, [], "explicit: velocities [[vx, vy], ...] in cm/s (default zero)"),
    },
    "gravity": Field(float, 980.0, "gravitational acceleration g in cm/s^2, acting along -y", non_negative),
    "contact": {
        "particle": contact_set(kn=1e6, ks=1e4, gn=1e3, mu=0.2),
        "side": contact_set(kn=2e6, ks=1e4, gn=5e2, mu=5.0),
        "bottom": contact_set(kn=2e6, ks=1e4, gn=5e2, mu=0.2),
    },
    "walls": {"left": wall(), "right": wall(), "bottom": wall()},
    "options": {
        "mass": Field(str, "disc", "disc: m = ρπa² | sphere: m = 4/3 ρπa³", one_of("disc", "sphere")),
        "normal": Field(str, "literal", "literal: F_n may be < 0 | clamped: F_n >= 0", one_of("literal", "clamped")),
        "shear_history": Field(str, "total", "total: ds never truncated | truncated: Cundall-Strack reset at the cap",
                               one_of("total", "truncated")),
    },
    "run": {
        "dt": Field(float, 5e-5, "time step in s", positive),
        "steps": Field(int, 80000, "number of driven steps (derived when run.travel or run.cycles is given)",
                       positive),
        "travel": Field(float, 0.0, "run length in cm of sidewall travel; 0 = give run.steps", non_negative),
        "cycles": Field(float, 0.0, "run length in cycles of the drive; 0 = give run.steps", non_negative),
        "sample_every": Field(int, 100, "steps between samples of the series", positive),
        "snapshot_every": Field(int, 2000, "steps between snapshots of positions and velocities", positive),
        "skin": Field(float, 0.02, "neighbour-list skin in cm (reference engine)", positive),
        "checkpoint_every": Field(int, 20000, "steps between checkpoints, taken at the next sample (reference engine)",
                                  positive),
        "uncapped_steps": Field(int, 0, "the run's own steps when LEE1993_MAX_STEPS cut it to run.steps "
                                "(reference.scenes.capped); 0 = a full run, whose resolved scene leaves the key out. "
                                "Set by the cap only", non_negative),
    },
    "packing": {
        "ke_per_particle": Field(float, 1e-6, "settling ends when kinetic energy per disc falls below this [erg]",
                                 positive),
        "max_steps": Field(int, 400000, "settling gives up after this many steps", positive),
        "check_every": Field(int, 500, "steps between kinetic-energy checks while settling", positive),
        "start": Field(str, "random", "positions before settling: random (non-overlapping insertion) | hexagonal "
                       "(rows of monodisperse discs, every other row offset by a radius) | square (columns of "
                       "monodisperse discs); lattices fill the box from the bottom", one_of(*STARTS)),
        "jitter": Field(float, 0.0, "lattice starts: each coordinate displaced by a uniform random amount in "
                        "[-jitter, jitter] cm (drawn from the seed) before settling", non_negative),
        "as_given": Field(str, "", "explicit positions only: why they are used as given instead of settled (e.g. "
                          "'impact test: the velocities are the initial condition'); empty = settle them"),
    },
    "schedule": {
        "key": Field(str, "", "a wall friction that changes during the run: " + " | ".join(SCHEDULED_KEYS)
                     + "; empty = none (reference engine only)", one_of("", *SCHEDULED_KEYS)),
        "steps": Field(list, [], "schedule points in steps of the driven phase, the first 0 (derived when "
                       "schedule.travel or schedule.cycles is given)"),
        "travel": Field(list, [], "schedule points in cm of sidewall travel, the first 0"),
        "cycles": Field(list, [], "schedule points in cycles of the drive, the first 0"),
        "values": Field(list, [], "the key's value at each point (the first = the key's own value); linear in "
                        "between, constant after the last point"),
    },
    "observables": {
        "heap": Field(str, "tilted", "tilted: one slope (asymmetric shear) | peaked: two halves (symmetric piles)",
                      one_of("tilted", "peaked")),
        "bin_width": Field(float, 0.3, "column width of the surface profile, cm", positive),
        "transient_steps": Field(int, 0, "steps excluded from time averages (derived from the travel or cycles "
                                 "keys below when one is given)", non_negative),
        "transient_travel": Field(float, 0.0, "transient in cm of sidewall travel (shear scenes)", non_negative),
        "transient_cycles": Field(float, 0.0, "transient in cycles of the drive (vibrated scenes)", non_negative),
        "window_steps": Field(int, 0, "length of the averaging window after the transient; 0 = to the end",
                              non_negative),
        "window_travel": Field(float, 0.0, "averaging window in cm of sidewall travel", non_negative),
        "window_cycles": Field(float, 0.0, "averaging window in cycles of the drive", non_negative),
        "surface": Field(str, "highest", "surface estimator of the heap angle: highest (top of the highest disc per "
                         "column) | material (disc area per column / (column width x packing_fraction))",
                         one_of("highest", "material")),
        "stroboscopic": Field(bool, False, "vibrated scenes: heap angle of the surface at one drive phase, "
                              "averaged over the cycles of the window"),
        "strobe_phase": Field(float, 0.0, "drive phase φ in [0, 1) of the stroboscopic surface",
                              lambda x: None if 0 <= x < 1 else "must lie in [0, 1)"),
        "packing_fraction": Field(float, 0.82, "bulk area fraction of the bed for the material surface",
                                  lambda x: None if 0 < x <= 0.9069 else "must lie in (0, 0.9069] (hexagonal)"),
    },
}

KINDS = {float: (int, float), int: (int,), str: (str,), list: (list,), bool: (bool,)}

# Keys that say the same length in different units: one of each group is given, the steps key is derived from
# the others (drive.steps_of) and must agree with them if it is given too. Overriding one key of a group drops
# the others (reference.scenes.apply_overrides), so `--steps` replaces a preset's run.travel.
LENGTH_GROUPS = (
    ("run", "steps", "travel", "cycles"),
    ("observables", "transient_steps", "transient_travel", "transient_cycles"),
    ("observables", "window_steps", "window_travel", "window_cycles"),
)


def resolve(raw: dict, schema: dict = SCHEMA, prefix: str = "") -> dict:
    """Validate ``raw`` against ``schema`` and return a complete scene with defaults filled in.

    Raises :class:`SceneError` naming the dotted key for unknown keys, wrong types and values out of range.
    """
    if not isinstance(raw, dict):
        where = prefix.rstrip(".")
        raise SceneError(f"'{where}' must be a table ([{where}] in the file), not {type(raw).__name__} {raw!r}"
                         if where else f"a scene must be a table, not {type(raw).__name__}")
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        raise SceneError(f"unknown key '{prefix}{unknown[0]}' (allowed here: {', '.join(sorted(schema))})")
    out = {}
    for key, spec in schema.items():
        path = prefix + key
        if isinstance(spec, dict):
            out[key] = resolve(raw.get(key, {}), spec, path + ".")
            continue
        value = raw.get(key, copy.deepcopy(spec.default))
        out[key] = check_leaf(path, value, spec)
    if not prefix:
        resolve_lengths(raw, out)
        resolve_schedule(raw.get("schedule", {}), out)
        if not out["run"]["uncapped_steps"]:  # a full run: left out, so that its scene keeps its identity
            del out["run"]["uncapped_steps"]
        check_scene(out)
    return out


def resolve_lengths(raw: dict, scene: dict) -> None:
    """Derive the steps key of each :data:`LENGTH_GROUPS` group from its travel or cycles key, in place.

    A given steps key must equal the derived value (so a resolved scene resolves to itself); travel and cycles
    together, travel without a moving wall and cycles without a vibrating one are errors naming the key.
    """
    from .drive import steps_of
    for table, steps_key, travel_key, cycles_key in LENGTH_GROUPS:
        t = scene[table]
        if t[travel_key] > 0 and t[cycles_key] > 0:
            raise SceneError(f"give one of '{table}.{travel_key}' and '{table}.{cycles_key}', not both")
        try:
            steps = steps_of(scene, travel=t[travel_key], cycles=t[cycles_key])
        except ValueError as err:
            key = travel_key if t[travel_key] > 0 else cycles_key
            raise SceneError(f"'{table}.{key}' cannot be used: {err}") from None
        if steps is None:
            continue
        given = raw.get(table, {}).get(steps_key)
        if given is not None and given != steps:
            key = travel_key if t[travel_key] > 0 else cycles_key
            raise SceneError(f"'{table}.{steps_key}' = {given} conflicts with '{table}.{key}' = {t[key]:g} "
                             f"({steps} steps); give one of them")
        if steps_key == "steps" and steps < 1:
            raise SceneError(f"'{table}.{travel_key}/{cycles_key}' gives a run of {steps} steps")
        t[steps_key] = steps


def resolve_schedule(raw: dict, scene: dict) -> None:
    """Check ``schedule`` and derive ``schedule.steps`` from its travel or cycles points, in place.

    An empty schedule is removed from the scene (readers use ``scene.get("schedule")``). A schedule is a list
    of points (steps, or cm of travel, or cycles: one of them, the first 0, increasing)
    with the key's value at each; it must start at the key's own value, so that the packing and the first step
    see the same friction, and end within the run. A given steps list must equal the derived one.
    """
    from .drive import steps_of
    sch = scene["schedule"]
    units = [u for u in ("steps", "travel", "cycles") if sch[u]]
    if not sch["key"]:
        if units or sch["values"]:
            raise SceneError("'schedule.key' is empty: give the key a schedule changes, or no schedule points")
        del scene["schedule"]  # no schedule: left out, so that such a scene keeps its identity (scene_hash)
        return
    given = [u for u in units if u in raw]
    if sum(u != "steps" for u in given) > 1 or not units:
        raise SceneError("give the schedule points once: one of 'schedule.steps', 'schedule.travel', "
                         "'schedule.cycles'")
    unit = next((u for u in given if u != "steps"), "steps")
    points = sch[unit]
    if any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in points):
        raise SceneError(f"'schedule.{unit}' must be a list of numbers; got {points!r}")
    if points[0] != 0 or any(b <= a for a, b in zip(points, points[1:])):
        raise SceneError(f"'schedule.{unit}' must start at 0 and increase; got {points!r}")
    if unit == "steps":
        steps = [int(x) for x in points]
    else:
        try:
            steps = [0] + [steps_of(scene, **{unit: float(x)}) for x in points[1:]]
        except ValueError as err:
            raise SceneError(f"'schedule.{unit}' cannot be used: {err}") from None
        if "steps" in raw and raw["steps"] != steps:
            raise SceneError(f"'schedule.steps' = {raw['steps']} conflicts with 'schedule.{unit}' ({steps}); "
                             "give one of them")
    if any(b <= a for a, b in zip(steps, steps[1:])) or steps[-1] > scene["run"]["steps"]:
        raise SceneError(f"'schedule.{unit}' gives steps {steps}: they must increase and end within the run "
                         f"(run.steps = {scene['run']['steps']})")
    values = sch["values"]
    if len(values) != len(steps) or any(isinstance(v, bool) or not isinstance(v, (int, float)) or
                                        not math.isfinite(v) or v < 0 for v in values):
        raise SceneError(f"'schedule.values' must hold {len(steps)} numbers >= 0 (one per point); got {values!r}")
    table, name, param = sch["key"].split(".")
    start = scene[table][name][param]
    if values[0] != start:
        raise SceneError(f"'schedule.values[0]' = {values[0]:g} must equal '{sch['key']}' = {start:g} "
                         "(the value the run starts with)")
    sch["steps"], sch["values"] = steps, [float(v) for v in values]


def recorded_scene_problem(scene, schema: dict = SCHEMA, prefix: str = "") -> str | None:
    """What makes ``scene`` unfit as the scene a run recorded, or None: its shape only — every table of the
    schema a table (``schedule``, left out when empty, may be absent), every value given of its field's type.
    The schema's rules (ranges, the time-step bound) are not applied again: a run recorded under earlier,
    looser rules stays readable."""
    if not isinstance(scene, dict):
        return f"'{prefix.rstrip('.') or 'scene'}' is a {type(scene).__name__}, not a table"
    for key, spec in schema.items():
        path = prefix + key
        if isinstance(spec, dict):
            if key not in scene:
                if path == "schedule":
                    continue
                return f"'{path}' is missing"
            problem = recorded_scene_problem(scene[key], spec, path + ".")
            if problem:
                return problem
        elif key in scene:
            value, kind = scene[key], KINDS[spec.kind]
            if (isinstance(value, bool) and spec.kind is not bool) or not isinstance(value, kind):
                return f"'{path}' is {value!r}, not of type {spec.kind.__name__}"
    return None


def check_leaf(path: str, value, spec: Field):
    """Type-check one value (ints are accepted for floats) and apply the field's range check."""
    ok = KINDS[spec.kind]
    if (isinstance(value, bool) and spec.kind is not bool) or not isinstance(value, ok):
        raise SceneError(f"'{path}' must be of type {spec.kind.__name__} ({spec.doc}); got {value!r}")
    if spec.kind is float:
        value = float(value)
        if not math.isfinite(value):
            raise SceneError(f"'{path}' must be finite; got {value!r}")
    if spec.check is not None:
        problem = spec.check(value)
        if problem:
            raise SceneError(f"'{path}' {problem} ({spec.doc}); got {value!r}")
    return value


def check_scene(scene: dict) -> None:
    """Cross-field checks that no single field can make."""
    p = scene["particles"]
    if p["min"] > p["max"]:
        raise SceneError(f"'particles.min' ({p['min']}) must not exceed 'particles.max' ({p['max']})")
    if p["radii"] == "gaussian" and not p["min"] <= p["mean"] <= p["max"]:
        raise SceneError("'particles.mean' must lie within [particles.min, particles.max]")
    if p["radii"] == "explicit":
        check_explicit(scene)
    elif p["pos"] or p["radius"] or p["vel"]:
        raise SceneError("'particles.pos/radius/vel' are only allowed with particles.radii = 'explicit'")
    if 2 * p["max"] >= scene["box"]["width"]:
        raise SceneError("'box.width' must exceed the largest particle diameter (2 * particles.max)")
    check_start(scene)
    for name, w in scene["walls"].items():
        if w["motion"] == "sine" and w["frequency"] <= 0:
            raise SceneError(f"'walls.{name}.frequency' must be > 0 for motion = 'sine'")
    check_windows(scene)
    run = scene["run"]
    if run["snapshot_every"] % run["sample_every"]:
        raise SceneError("'run.snapshot_every' must be a multiple of 'run.sample_every'")
    check_time_step(scene)


def given_key(scene: dict, group: tuple) -> str:
    """The key a :data:`LENGTH_GROUPS` length is given by in a resolved scene: its travel or cycles key when
    that is > 0, else its steps key."""
    table, steps_key, travel_key, cycles_key = group
    return next((k for k in (travel_key, cycles_key) if scene[table][k] > 0), steps_key)


def length_text(scene: dict, group: tuple) -> str:
    """A length as the scene gives it, "'observables.transient_travel' = 5 (500000 steps)" or
    "'observables.transient_steps' = 3000": errors name the key to change, not the steps derived from it."""
    table, steps_key = group[:2]
    key, t = given_key(scene, group), scene[table]
    return f"'{table}.{key}' = {t[key]:g}" + ("" if key == steps_key else f" ({t[steps_key]} steps)")


def check_windows(scene: dict) -> None:
    """The transient leaves some of the run, and the averaging window ends within it."""
    run, obs = scene["run"], scene["observables"]
    run_group, transient_group, window_group = LENGTH_GROUPS
    key = given_key(scene, run_group)
    of_run = f"the {run['steps']}-step run" + ("" if key == "steps" else f" ('run.{key}' = {run[key]:g})")
    if obs["transient_steps"] >= run["steps"]:
        raise SceneError(f"{length_text(scene, transient_group)} leaves nothing of {of_run}")
    if obs["transient_steps"] + obs["window_steps"] > run["steps"]:
        raise SceneError(f"{length_text(scene, window_group)} runs past the end of {of_run}: transient "
                         f"{obs['transient_steps']} + window {obs['window_steps']} steps > {run['steps']}")


# Time-step bound. ω_max is the fastest contact frequency: the linear shear springs sqrt(k_s/m_e), the Hertz
# tangent stiffness 1.5 k_n sqrt(δ)/m_e at an overlap of HERTZ_REFERENCE_OVERLAP × the smallest radius, and
# the dashpots γ_n, γ_s, all for the lightest disc. Leapfrog is unstable beyond ω dt = 2; the Gear corrector
# much earlier: on an undamped spring its energy grows by ×1.14 over 200 periods at ω dt = 0.4, ×38 at 0.6
# and ×3e10 at 0.8 (measured, c0 = 3/16). We refuse ω dt > 1 and warn beyond 0.35. The paper's sidewall
# k_s = 1e6 of Fig. 2 gives ω dt ≈ 0.8 for the smallest discs (0.4 for the mean one): the limit the paper
# itself mentions; there only the Coulomb cap and sliding keep the tangential springs bounded. A stuck Eq. (1)
# shear spring grows under Gear from ω dt = 0.572 on (×1.31 per step at 0.69: compare/studies/BLOWUPS.md), which
# every disc with a < 0.070 cm reaches at those sidewalls at dt = 5e-5: the vibrated runs that blow up there are
# this, not the total-ds friction (dt = 2.5e-5 or leapfrog survive on the same packings). The presets keep the
# paper's dt; the warning says so.
HERTZ_REFERENCE_OVERLAP = 0.02
TIME_STEP_REFUSE, TIME_STEP_WARN = 1.0, 0.35


def smallest_radius(particles: dict) -> float:
    if particles["radii"] == "explicit":
        return float(min(particles["radius"]))
    return particles["mean"] if particles["radii"] == "mono" or particles["sd"] == 0 else particles["min"]


def fastest_contact_rate(scene: dict) -> tuple[float, str]:
    """ω_max (1/s) of the scene's contacts and the parameter that sets it (see the bound above)."""
    p = scene["particles"]
    a = smallest_radius(p)
    m = (4.0 / 3.0 * a if scene["options"]["mass"] == "sphere" else 1.0) * math.pi * p["density"] * a * a
    rates = {}
    for kind, c in scene["contact"].items():
        m_e = m / 2 if kind == "particle" else m
        hertz = 1.5 * c["kn"] * math.sqrt(HERTZ_REFERENCE_OVERLAP * a)
        rates[f"contact.{kind}.kn"] = math.sqrt(hertz / m_e)
        rates[f"contact.{kind}.ks"] = math.sqrt(c["ks"] / m_e)
        rates[f"contact.{kind}.gn"] = c["gn"]
        rates[f"contact.{kind}.gs"] = c["gs"]
    key = max(rates, key=rates.get)
    return rates[key], key


def check_time_step(scene: dict) -> list[str]:
    """Refuse a time step beyond the stability bound (SceneError); return warnings near it."""
    rate, key = fastest_contact_rate(scene)
    dt = scene["run"]["dt"]
    if rate * dt > TIME_STEP_REFUSE:
        raise SceneError(f"'run.dt' = {dt:g} s is too large for '{key}': ω dt = {rate * dt:.2f} > "
                         f"{TIME_STEP_REFUSE} (allowed: run.dt <= {TIME_STEP_REFUSE / rate:.3g} s)")
    if rate * dt > TIME_STEP_WARN:
        return [f"run.dt = {dt:g} s is near the stability bound set by '{key}' (ω dt = {rate * dt:.2f}; "
                f"refused above {TIME_STEP_REFUSE})"]
    return []


# Memory bound. A run holds per disc its state, forces and neighbour list: a peak of about 1 KiB measured for
# 500-2000 discs in rows, STATE_BYTES_PER_DISC allows four times that for dense piles. The recorder keeps per
# sample ~20 numbers as Python objects (SAMPLE_BYTES) and per snapshot 4 floats of 8 bytes per disc (positions
# and velocities) and its contacts, 24 bytes each (reference.outputs.CONTACT_DTYPES), about 2 a disc in a pile
# (1.8 measured in asym-shear), CONTACTS_PER_DISC allowing for denser ones, all three times over while the
# series are written (the lists, the arrays, the compressed archive). A scene that would need more than
# MEMORY_SHARE of the memory available (MemAvailable) is refused.
STATE_BYTES_PER_DISC, SAMPLE_BYTES, SNAPSHOT_COPIES = 4096, 1024, 3
CONTACTS_PER_DISC, CONTACT_BYTES = 3, 24
SNAPSHOT_BYTES_PER_DISC = 4 * 8 + CONTACTS_PER_DISC * CONTACT_BYTES
MEMORY_SHARE = 0.5


def run_bytes(scene: dict) -> int:
    """Estimated peak memory of one run of ``scene`` (settling included), bytes (see the bound above)."""
    run, n = scene["run"], scene["box"]["n"]
    snapshots = run["steps"] // run["snapshot_every"] + 1
    samples = run["steps"] // run["sample_every"] + 1
    return n * (STATE_BYTES_PER_DISC + SNAPSHOT_COPIES * snapshots * SNAPSHOT_BYTES_PER_DISC) + samples * SAMPLE_BYTES


def available_bytes() -> int | None:
    """MemAvailable of /proc/meminfo in bytes; None where the system does not say."""
    try:
        with open("/proc/meminfo") as fh:
            return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError, IndexError):
        return None


def check_memory(scene: dict) -> None:
    """Refuse (SceneError) a scene whose run would need more than MEMORY_SHARE of the available memory."""
    need, free = run_bytes(scene), available_bytes()
    if free is not None and need > MEMORY_SHARE * free:
        run = scene["run"]
        raise SceneError(f"'box.n' = {scene['box']['n']} discs over 'run.steps' = {run['steps']} (a snapshot every "
                         f"{run['snapshot_every']}, a sample every {run['sample_every']}) would need about "
                         f"{need / 2**30:.3g} GiB, more than {MEMORY_SHARE:g} of the {free / 2**30:.3g} GiB "
                         "available; reduce box.n or run.steps, or raise run.snapshot_every")


# Lattice jitter bound: two neighbours displaced towards each other overlap by up to 2 × jitter. Keeping that
# within the overlap at which the time step is checked (HERTZ_REFERENCE_OVERLAP × the radius) means the first
# settling steps are no stiffer than the step was checked for: jitter <= HERTZ_REFERENCE_OVERLAP / 2 × radius.
JITTER_LIMIT = HERTZ_REFERENCE_OVERLAP / 2


def check_start(scene: dict) -> None:
    """The packing start fits the particles: lattices need monodisperse generated discs, explicit positions
    settle unless ``packing.as_given`` says why not (and velocities would be lost by settling)."""
    p, cfg = scene["particles"], scene["packing"]
    if p["radii"] == "explicit":
        if cfg["start"] != "random":
            raise SceneError(f"'packing.start' = '{cfg['start']}' cannot be used with particles.radii = 'explicit' "
                             "(the scene gives the positions)")
        if p["vel"] and not cfg["as_given"]:
            raise SceneError("'particles.vel' would be lost by settling: give 'packing.as_given' (why the explicit "
                             "state is used as given) or drop the velocities")
    elif cfg["as_given"]:
        raise SceneError("'packing.as_given' applies only to explicit positions (particles.radii = 'explicit')")
    if cfg["start"] in LATTICES:
        if p["radii"] != "mono":
            raise SceneError(f"'packing.start' = '{cfg['start']}' needs monodisperse discs: "
                             f"set particles.radii = 'mono' (got '{p['radii']}')")
        if cfg["jitter"] > JITTER_LIMIT * p["mean"]:
            raise SceneError(f"'packing.jitter' = {cfg['jitter']:g} cm exceeds {JITTER_LIMIT:g} x the radius "
                             f"({JITTER_LIMIT * p['mean']:g} cm): neighbours would overlap beyond the overlap the "
                             "time-step check assumes")
    elif cfg["jitter"] > 0:
        raise SceneError("'packing.jitter' applies only to lattice starts (packing.start = 'hexagonal' or 'square')")


def check_explicit(scene: dict) -> None:
    """An explicit particle list: n finite positions, n finite positive radii, optional n finite velocities,
    centres inside the box (0 < x < W, y > 0)."""
    p, n, width = scene["particles"], scene["box"]["n"], scene["box"]["width"]
    if len(p["pos"]) != n or len(p["radius"]) != n:
        raise SceneError(f"'particles.pos' and 'particles.radius' must each hold box.n = {n} entries")
    if p["vel"] and len(p["vel"]) != n:
        raise SceneError(f"'particles.vel' must hold box.n = {n} entries or be empty")
    for k, (xy, a) in enumerate(zip(p["pos"], p["radius"])):
        if vector2(xy):
            raise SceneError(f"'particles.pos[{k}]' must be [x, y]")
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a) or a <= 0:
            raise SceneError(f"'particles.radius[{k}]' must be a finite number > 0; got {a!r}")
        if not (0 < xy[0] < width and xy[1] > 0):
            raise SceneError(f"'particles.pos[{k}]' = {xy} lies outside the box 0 < x < {width}, y > 0")
    for k, v in enumerate(p["vel"]):
        if vector2(v):
            raise SceneError(f"'particles.vel[{k}]' must be [vx, vy]")
