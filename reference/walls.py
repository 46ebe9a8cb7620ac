"""Rigid kinematic walls: prescribed positions and velocities, and the geometry of disc–wall contacts.

Three axis-aligned planes in the order of :data:`reference.scenes.WALLS`: left (x = 0 at rest), right
(x = W at rest) and bottom (y = 0 at rest). Each wall is displaced by d(t) = 0, v·t or A·sin(2π f t);
forces never move a wall. Positions are exact at every time t (no accumulated round-off), so the vibrated
plate is at y_b = A sin 2πft at every step. Standard library and numpy only (YADE's Python imports it).
"""
from __future__ import annotations

import math

import numpy as np

from .scenes import WALLS

# Unit normal of each wall, pointing into the box (towards the particles it touches).
NORMALS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
TANGENTS = np.column_stack((NORMALS[:, 1], -NORMALS[:, 0]))  # s: n rotated clockwise by π/2
AXIS = np.array([0, 0, 1])  # the coordinate that each wall's plane fixes: x, x, y


def displacement(wall: dict, t: float) -> np.ndarray:
    """Displacement d(t) of one wall from its rest position, shape (2,), cm."""
    if wall["motion"] == "velocity":
        return np.asarray(wall["velocity"], float) * t
    if wall["motion"] == "sine":
        return np.asarray(wall["amplitude"], float) * math.sin(2 * math.pi * wall["frequency"] * t)
    return np.zeros(2)


def velocity(wall: dict, t: float) -> np.ndarray:
    """Velocity d'(t) of one wall, shape (2,), cm/s."""
    if wall["motion"] == "velocity":
        return np.asarray(wall["velocity"], float)
    if wall["motion"] == "sine":
        w = 2 * math.pi * wall["frequency"]
        return np.asarray(wall["amplitude"], float) * w * math.cos(w * t)
    return np.zeros(2)


def rest_positions(width: float) -> np.ndarray:
    """A reference point of each wall at rest, shape (3, 2): (0, 0), (W, 0), (0, 0)."""
    return np.array([[0.0, 0.0], [width, 0.0], [0.0, 0.0]])


def positions(scene: dict, t: float) -> np.ndarray:
    """Reference point of each wall at time t, shape (3, 2), cm (the ``wall_pos`` series)."""
    rest = rest_positions(scene["box"]["width"])
    return rest + np.array([displacement(scene["walls"][name], t) for name in WALLS])


def velocities(scene: dict, t: float) -> np.ndarray:
    """Velocity of each wall at time t, shape (3, 2), cm/s."""
    return np.array([velocity(scene["walls"][name], t) for name in WALLS])


def step_velocities(scene: dict, t: float, dt: float) -> np.ndarray:
    """Mean wall velocity over the step that ends at t, (x(t) - x(t - dt)) / dt, shape (3, 2).

    This is the wall velocity that a leapfrog (YADE) step pairs with the particles' v(t - dt/2).
    """
    return (positions(scene, t) - positions(scene, t - dt)) / dt


def drive_frequency(scene: dict) -> float | None:
    """Frequency of the first vibrating wall (bottom first), or None when nothing vibrates."""
    for name in ("bottom", "left", "right"):
        if scene["walls"][name]["motion"] == "sine":
            return scene["walls"][name]["frequency"]
    return None


def phase(scene: dict, t: float) -> float:
    """Phase φ = f t mod 1 of the drive (NaN without vibration); z_b = A sin 2πφ."""
    f = drive_frequency(scene)
    return math.nan if f is None else (f * t) % 1.0


def gaps(pos: np.ndarray, wall_pos: np.ndarray) -> np.ndarray:
    """Distance of each disc centre from each wall plane, shape (N, 3); pos (N, 2), wall_pos (3, 2)."""
    plane = wall_pos[np.arange(3), AXIS]  # (3,)
    return (pos[:, AXIS] - plane) * NORMALS[np.arange(3), AXIS]
