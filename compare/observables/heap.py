"""Heap angle of a configuration, from its surface profile.

The surface profile is h_k = max(y + a) over the discs whose centres fall in column k (width ``bin_width``),
with the columns that touch a sidewall (the first and the last) dropped. A tilted pile has one slope
θ = atan(dh/dx), signed so that θ > 0 when the surface rises towards the upward-moving wall; a peaked pile
has θ = (atan s_left − atan s_right)/2 from separate fits of the two halves, θ > 0 for a heap.
Angles are in degrees.
"""
from __future__ import annotations

import math

import numpy as np


def surface_profile(pos, radius, x_left, x_right, bin_width=0.3):
    """Column centres and surface heights, each (K,), for pos (N, 2) and radius (N,) in cm.

    Columns without discs and the two columns next to the walls are left out.
    """
    n_bins = int(math.floor((x_right - x_left) / bin_width + 1e-9))
    edges = x_left + bin_width * np.arange(n_bins + 1)
    k = np.searchsorted(edges, pos[:, 0], side="right") - 1
    inside = (k >= 1) & (k <= n_bins - 2)
    top = np.full(n_bins, -np.inf)
    np.maximum.at(top, k[inside], pos[inside, 1] + radius[inside])
    keep = np.isfinite(top)
    centres = 0.5 * (edges[:-1] + edges[1:])
    return centres[keep], top[keep]


def fitted_slope(x, h):
    """Least-squares slope dh/dx of h (K,) against x (K,); NaN with fewer than two columns."""
    if len(x) < 2:
        return math.nan
    dx = x - x.mean()  # closed-form least squares: deterministic, unlike a LAPACK call
    return float(np.sum(dx * (h - h.mean())) / np.sum(dx * dx))


def tilted_angle(pos, radius, x_left, x_right, bin_width=0.3, rising="right"):
    """θ = atan(slope) in degrees, positive when the surface rises towards the ``rising`` wall."""
    x, h = surface_profile(pos, radius, x_left, x_right, bin_width)
    theta = math.degrees(math.atan(fitted_slope(x, h)))
    return theta if rising == "right" else -theta


def peaked_angle(pos, radius, x_left, x_right, bin_width=0.3):
    """θ = (atan s_left − atan s_right)/2 in degrees from fits of each half; positive for a heap."""
    x, h = surface_profile(pos, radius, x_left, x_right, bin_width)
    middle = 0.5 * (x_left + x_right)
    left, right = x < middle, x > middle
    s_left, s_right = fitted_slope(x[left], h[left]), fitted_slope(x[right], h[right])
    return math.degrees(0.5 * (math.atan(s_left) - math.atan(s_right)))


def rising_wall(scene):
    """The sidewall that moves up relative to the other ('right' when neither does)."""
    v_left = scene["walls"]["left"]["velocity"][1] if scene["walls"]["left"]["motion"] == "velocity" else 0.0
    v_right = scene["walls"]["right"]["velocity"][1] if scene["walls"]["right"]["motion"] == "velocity" else 0.0
    return "left" if v_left > v_right else "right"


def heap_angle_of_scene(pos, radius, wall_pos, scene):
    """The scene's heap angle (tilted or peaked, per ``scene.observables.heap``) of one configuration, degrees.

    pos (N, 2), radius (N,), wall_pos (3, 2) as in the run outputs.
    """
    obs = scene["observables"]
    x_left, x_right = float(wall_pos[0][0]), float(wall_pos[1][0])
    if obs["heap"] == "peaked":
        return peaked_angle(pos, radius, x_left, x_right, obs["bin_width"])
    return tilted_angle(pos, radius, x_left, x_right, obs["bin_width"], rising_wall(scene))
