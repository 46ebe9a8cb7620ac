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
from .scenes.drive import drive_frequency

# Unit normal of each wall, pointing into the box (towards the particles it touches).
NORMALS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
TANGENTS = np.column_stack((NORMALS[:, 1], -NORMALS[:, 0]))  # s: n rotated clockwise by π/2
AXIS = np.array([0, 0, 1])  # the coordinate that each wall's plane fixes: x, x, y


class WallMotion:
    """Prescribed motion of the three walls of each of B boxes, evaluated for all at once.

    Position x_w(t) = rest + v t + A sin(2π f t), where v is non-zero only for ``velocity`` walls and A only
    for ``sine`` walls; each term is exact for its kind (a fixed wall stays exactly at rest).
    """

    def __init__(self, scenes: list[dict]):
        self.rest = np.array([rest_positions(s["box"]["width"]) for s in scenes])            # (B, 3, 2)
        tables = [[s["walls"][name] for name in WALLS] for s in scenes]
        self.velocity = np.array([[w["velocity"] if w["motion"] == "velocity" else [0.0, 0.0] for w in row]
                                  for row in tables], float)                                # (B, 3, 2)
        self.amplitude = np.array([[w["amplitude"] if w["motion"] == "sine" else [0.0, 0.0] for w in row]
                                   for row in tables], float)                               # (B, 3, 2)
        self.omega = 2 * math.pi * np.array([[w["frequency"] if w["motion"] == "sine" else 0.0 for w in row]
                                             for row in tables], float)[..., None]          # (B, 3, 1)
        # Without a vibrating wall the sine terms are exact zeros: leaving them out gives the same values
        # (x + 0 = x; no term here is -0), and the velocities are the same at every t.
        self.vibrating = bool(np.any(self.amplitude))
        self.steady_velocity = self.velocity + 0.0
        self.steady_velocity.flags.writeable = False

    def normal_reach(self) -> np.ndarray:
        """How far each wall can come towards the box from its rest plane, (B, 3), cm (inf if unbounded)."""
        axis = np.arange(3), AXIS
        reach = np.abs(self.amplitude[:, axis[0], axis[1]])
        moving_normally = self.velocity[:, axis[0], axis[1]] != 0
        return np.where(moving_normally, np.inf, reach)

    def positions(self, t: float) -> np.ndarray:
        """Reference point of each wall at time t, (B, 3, 2), cm."""
        moved = self.rest + self.velocity * t
        return moved + self.amplitude * np.sin(self.omega * t) if self.vibrating else moved

    def velocities(self, t: float) -> np.ndarray:
        """Exact velocity of each wall at time t, (B, 3, 2), cm/s (read-only without a vibrating wall)."""
        if not self.vibrating:
            return self.steady_velocity
        return self.velocity + self.amplitude * self.omega * np.cos(self.omega * t)

    def step_velocities(self, t: float, dt: float) -> np.ndarray:
        """Mean velocity over the step that ends at t, (x(t) - x(t - dt)) / dt, (B, 3, 2).

        This is the wall velocity that a leapfrog (YADE) step pairs with the particles' v(t - dt/2).
        """
        return (self.positions(t) - self.positions(t - dt)) / dt


def rest_positions(width: float) -> np.ndarray:
    """A reference point of each wall at rest, shape (3, 2): (0, 0), (W, 0), (0, 0)."""
    return np.array([[0.0, 0.0], [width, 0.0], [0.0, 0.0]])


def positions(scene: dict, t: float) -> np.ndarray:
    """Reference point of each wall of one scene at time t, shape (3, 2), cm (the ``wall_pos`` series)."""
    return WallMotion([scene]).positions(t)[0]


def phase(scene: dict, t: float) -> float:
    """Phase φ = f t mod 1 of the drive (NaN without vibration); z_b = A sin 2πφ."""
    f = drive_frequency(scene)
    return math.nan if f is None else (f * t) % 1.0
