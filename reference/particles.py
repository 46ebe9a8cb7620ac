"""Discs: radii drawn per the scene's ``particles`` table, and masses per the ``mass`` option."""
from __future__ import annotations

import numpy as np


def disc_masses(radius: np.ndarray, density: float, mass_option: str) -> np.ndarray:
    """Mass of each disc (N,), g: ρπa² (``disc``) or 4/3 ρπa³ (``sphere``)."""
    if mass_option == "sphere":
        return 4.0 / 3.0 * np.pi * density * radius ** 3
    return np.pi * density * radius ** 2


def draw_radii(particles: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    """Radii (n,) in cm: Gaussian (mean, sd) redrawn outside [min, max], all equal (mono), or the explicit list."""
    if particles["radii"] == "explicit":
        return np.asarray(particles["radius"], float)
    if particles["radii"] == "mono" or particles["sd"] == 0:
        return np.full(n, particles["mean"])
    radius = np.empty(0)
    while len(radius) < n:
        draw = rng.normal(particles["mean"], particles["sd"], 2 * n)
        radius = np.concatenate([radius, draw[(draw >= particles["min"]) & (draw <= particles["max"])]])
    return radius[:n]
