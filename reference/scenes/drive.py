"""The drive of a scene in physical units: sidewall travel (shear) and cycles (vibration), and steps.

Shear observables are windowed in cm of sidewall travel (a heap builds over about 2.5 cm of travel whatever
the wall speed), vibrated ones in cycles of the drive; a run's length may be given either way. This module
converts between those units and steps, for the schema (which resolves ``run.travel`` / ``run.cycles`` and the
``observables`` windows into steps) and for every reader of a run. Standard library only.
"""
from __future__ import annotations

import math

WALL_NAMES = ("left", "right", "bottom")
DRIVE_ORDER = ("bottom", "left", "right")  # the first vibrating wall in this order sets the drive frequency


def drive_frequency(scene: dict) -> float | None:
    """Frequency f in Hz of the first vibrating wall (bottom first), or None when nothing vibrates."""
    for name in DRIVE_ORDER:
        wall = scene["walls"][name]
        if wall["motion"] == "sine":
            return float(wall["frequency"])
    return None


def wall_speed(scene: dict) -> float | None:
    """Speed |v| in cm/s of the fastest constant-velocity wall (the sidewall travel rate), or None."""
    speeds = [math.hypot(*scene["walls"][name]["velocity"]) for name in WALL_NAMES
              if scene["walls"][name]["motion"] == "velocity"]
    speeds = [v for v in speeds if v > 0]
    return max(speeds) if speeds else None


def steps_per_cycle(scene: dict) -> float | None:
    """Steps in one drive period, 1/(f dt) (not necessarily whole), or None without vibration."""
    f = drive_frequency(scene)
    return None if f is None else 1.0 / (f * scene["run"]["dt"])


def steps_per_cm(scene: dict) -> float | None:
    """Steps per cm of wall travel, 1/(|v| dt), or None without a moving wall."""
    v = wall_speed(scene)
    return None if v is None else 1.0 / (v * scene["run"]["dt"])


def steps_of(scene: dict, travel: float = 0.0, cycles: float = 0.0) -> int | None:
    """Whole steps (rounded) that cover ``travel`` cm of wall travel or ``cycles`` cycles; None if neither > 0.

    Raises ValueError when the unit does not exist in the scene (travel without a moving wall, cycles without
    a vibrating one).
    """
    if travel > 0:
        per = steps_per_cm(scene)
        if per is None:
            raise ValueError("no wall moves at constant velocity, so there is no wall travel")
        return int(round(travel * per))
    if cycles > 0:
        per = steps_per_cycle(scene)
        if per is None:
            raise ValueError("no wall vibrates, so there are no cycles")
        return int(round(cycles * per))
    return None


def describe_steps(scene: dict, first: int, last: int) -> dict:
    """A window of steps [first, last] in every unit: steps, seconds and cm of travel or cycles.

    Returns a dict with ``steps`` (first, last), ``seconds``, and ``travel_cm`` or ``cycles`` where they exist.
    """
    dt = scene["run"]["dt"]
    out = {"steps": [int(first), int(last)], "seconds": [first * dt, last * dt]}
    if (per := steps_per_cm(scene)) is not None:
        out["travel_cm"] = [first / per, last / per]
    if (per := steps_per_cycle(scene)) is not None:
        out["cycles"] = [first / per, last / per]
    return out


def window_text(scene: dict, first: int, last: int) -> str:
    """'steps 150000-600000 (7.50-30.00 s, 3.00-12.00 cm of wall travel)' for a window of steps."""
    d = describe_steps(scene, first, last)
    extra = [f"{d['seconds'][0]:.2f}-{d['seconds'][1]:.2f} s"]
    if "travel_cm" in d:
        extra.append(f"{d['travel_cm'][0]:.2f}-{d['travel_cm'][1]:.2f} cm of wall travel")
    if "cycles" in d:
        extra.append(f"cycles {d['cycles'][0]:.1f}-{d['cycles'][1]:.1f}")
    return f"steps {int(first)}-{int(last)} ({', '.join(extra)})"
