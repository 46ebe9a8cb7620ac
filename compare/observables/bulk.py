"""Bulk observables that any two engines running the same scene must share, from the raw series and snapshots.

* kinetic energy per disc (erg): the ``kinetic_energy`` series (T,) divided by N, time-averaged;
* centre-of-mass height (cm) above the bottom wall: mass-weighted mean of the snapshot heights (S, N);
* packing fraction in height: the disc area in horizontal slabs of the box (exact circle–slab areas, so a disc
  straddling two slabs is split between them), divided by the slab's area, per snapshot, then time-averaged.

Heights are measured from the bottom wall's position at the snapshot (interpolated from the ``wall_pos`` series),
so a vibrated bottom does not move the profile. Every time average uses the blocking error of
:func:`compare.observables.stats.time_average`. Standard library and numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from compare.observables import stats

SLAB_RADII = 4.0          # slab height in mean radii (two diameters): a few discs per slab in a 3 cm box
LAYER_FRACTION = 0.8      # packing fraction used to estimate the layer's height from n, a and the width
TOP_MARGIN = 1.5          # slabs cover this many layer heights (room for dilation and saltation)


@dataclass(frozen=True)
class Profile:
    """A time-averaged profile: slab centres (B,) in cm, mean (B,), se (B,), the number of snapshots and the
    smallest number of blocks behind any bin's error; reliable when every bin's error is."""

    centres: np.ndarray
    mean: np.ndarray
    se: np.ndarray
    n: int
    reliable: bool


EXACT = 1e-12  # relative spread below which a windowed series is constant: its mean is exact (se 0, reliable)


def average(t: np.ndarray, x: np.ndarray, start: int, end: int | None) -> stats.Estimate:
    """stats.time_average of x (T,) over [start, end]; a constant series (spread <= EXACT of its size, e.g. a
    disc layer at rest) has an exact mean, which the blocking test alone would call unreliable."""
    e = stats.time_average(t, x, start, end)
    used = x[stats.window_mask(t, start, end) & np.isfinite(x)]
    if len(used) > 1 and np.ptp(used) <= EXACT * max(abs(e.mean), 1e-300):
        return stats.Estimate(e.mean, 0.0, e.n, e.window, True)
    return e


def kinetic_energy_per_disc(series: dict, start: int, end: int | None) -> stats.Estimate:
    """Mean kinetic energy per disc (erg) over steps [start, end]."""
    n = len(series["radius"])
    return average(np.asarray(series["step"], float), np.asarray(series["kinetic_energy"], float) / n, start, end)


def bottom_at_snapshots(series: dict) -> np.ndarray:
    """Height of the bottom wall (cm) at each snapshot (S,), interpolated in steps from the sampled series."""
    return np.interp(series["snap_step"], series["step"], np.asarray(series["wall_pos"], float)[:, 2, 1])


def com_height(series: dict, masses: np.ndarray, start: int, end: int | None) -> stats.Estimate:
    """Centre-of-mass height above the bottom wall (cm), masses (N,) in g, over the snapshots in [start, end]."""
    y = np.asarray(series["snap_pos"], float)[:, :, 1] - bottom_at_snapshots(series)[:, None]
    return average(np.asarray(series["snap_step"], float), y @ masses / masses.sum(), start, end)


def slab_edges(scene: dict) -> np.ndarray:
    """Slab edges (B + 1,) in cm above the bottom: SLAB_RADII mean radii high, up to TOP_MARGIN layer heights.

    The same scene gives the same edges in both engines (they depend on the scene file only)."""
    a = scene["particles"]["mean"]
    width, n = scene["box"]["width"], scene["box"]["n"]
    layer = n * math.pi * a * a / (width * LAYER_FRACTION)
    height = SLAB_RADII * a
    return height * np.arange(math.ceil(TOP_MARGIN * layer / height) + 1)


def area_below(y: np.ndarray, radius: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Area (cm²) of each disc (centre height y, radius) below each height h: (..., N) × (H,) -> (..., N, H)."""
    u = np.clip((h - y[..., None]) / radius[:, None], -1.0, 1.0)  # signed distance of the line from the centre
    r2 = radius[:, None] ** 2
    return r2 * (np.pi - np.arccos(u) + u * np.sqrt(1.0 - u * u))


def packing_fractions(series: dict, edges: np.ndarray, width: float) -> np.ndarray:
    """Packing fraction per slab at every snapshot, (S, B), for slabs between ``edges`` (B + 1,) cm."""
    radius = np.asarray(series["radius"], float)
    y = np.asarray(series["snap_pos"], float)[:, :, 1] - bottom_at_snapshots(series)[:, None]
    below = area_below(y, radius, edges).sum(axis=1)      # (S, B + 1)
    return np.diff(below, axis=1) / (width * np.diff(edges))


def packing_profile(series: dict, scene: dict, start: int, end: int | None) -> Profile:
    """Time-averaged packing fraction per slab of :func:`slab_edges`, each bin with its blocking error."""
    edges = slab_edges(scene)
    phi = packing_fractions(series, edges, scene["box"]["width"])
    steps = np.asarray(series["snap_step"], float)
    per_bin = [average(steps, phi[:, k], start, end) for k in range(phi.shape[1])]
    return Profile(0.5 * (edges[1:] + edges[:-1]), np.array([e.mean for e in per_bin]),
                   np.array([e.se for e in per_bin]), min(e.n for e in per_bin),
                   all(e.reliable for e in per_bin))
