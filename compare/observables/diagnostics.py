"""Stationarity and mechanism diagnostics that go with every ⟨θ⟩ of a sheared pile.

* Drift: the slope of θ against time over the averaging window, with its standard error. θ is correlated
  over 10⁴–10⁵ steps, so the slope is fitted to ``DRIFT_BLOCKS`` = 8 block means, each block at least
  ``stats.TAU_BLOCKS`` integrated autocorrelation times long (τ̂ of the detrended series, so that a drift does
  not lengthen its own blocks): such block means are nearly independent. Its error is the ordinary
  least-squares error of that fit, with 6 degrees of freedom. A window too short for 8 such blocks gets no
  verdict (fitting fewer would happen only where τ̂ came out low, and those fits alarm too often). A drift is
  significant when |slope| exceeds the Student-t quantile at two-sided :data:`DRIFT_ALPHA` = 5 % times se:
  the mean over such a window is labelled "drifting", not a stationary value. Measured false-"drifting" rate on
  stationary AR(1) series (τ = 2–50 samples, windows of 40–1000 τ; tests/test_observables_stats.py): 2.6–6.3 %
  per configuration, 5 % pooled; the former rule (8 blocks whatever τ, 2 se) called 8–14 % of them drifting.
* Wall columns: between consecutive snapshots, the discs touching a moving sidewall (centre within
  a (1 + ``TOUCH_MARGIN``) of its plane) move vertically by dy; the carried ratio of the interval is
  median(dy) / (the wall's own displacement). Per wall: the carried fraction (median of the ratios over the
  window's intervals) and the jam fraction (share of intervals with ratio below ``JAM_RATIO``: the wall slides
  past a column that does not follow it). Units: the ratios are dimensionless.
Numpy; Student's t through :mod:`.stats`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import stats
from .heap import snapshot_walls

DRIFT_BLOCKS = 8
DRIFT_MIN_BLOCKS = 8  # blocks of 10 τ̂: fewer fit only where τ̂ came out low, and those alarm too often
DRIFT_ALPHA = 0.05   # two-sided false-"drifting" rate on a stationary series
TOUCH_MARGIN = 0.05  # a disc touches a wall when its centre is within 1.05 radii of the plane
JAM_RATIO = 0.1      # an interval in which the touching discs move less than 10 % of the wall is jammed


@dataclass(frozen=True)
class Drift:
    """slope, se in (units of x) per (unit of t); n_blocks: points of the fit (0: too short to tell);
    significant: |slope| > t_{1−α/2, n_blocks−2} se at α = :data:`DRIFT_ALPHA`."""

    slope: float
    se: float
    n_blocks: int

    @property
    def significant(self) -> bool:
        if not (math.isfinite(self.se) and self.n_blocks >= DRIFT_MIN_BLOCKS):
            return False
        return bool(abs(self.slope) > stats.t_quantile(1 - DRIFT_ALPHA / 2, self.n_blocks - 2) * self.se)


def drift(t, x, n_blocks=DRIFT_BLOCKS):
    """Slope of x (T,) against t (T,) from a least-squares fit to block means, with its error.

    Non-finite x are dropped. ``n_blocks`` blocks, each at least ``stats.TAU_BLOCKS`` τ̂_int of the detrended
    series long; a series too short for :data:`DRIFT_MIN_BLOCKS` of them gives NaN (n_blocks 0).
    """
    t, x = np.asarray(t, float), np.asarray(x, float)
    keep = np.isfinite(x)
    t, x = t[keep], x[keep]
    if len(x) < 2 * DRIFT_MIN_BLOCKS or np.ptp(t) == 0:
        return Drift(math.nan, math.nan, 0)
    detrended = x - np.polyval(np.polyfit(t, x, 1), t)
    block = stats.TAU_BLOCKS * stats.integrated_autocorr_time(detrended)
    n_blocks = min(n_blocks, int(len(x) // max(block, 2.0)))
    if n_blocks < DRIFT_MIN_BLOCKS:
        return Drift(math.nan, math.nan, 0)
    blocks = np.array_split(np.arange(len(x)), n_blocks)
    tb = np.array([t[b].mean() for b in blocks])
    xb = np.array([x[b].mean() for b in blocks])
    dt = tb - tb.mean()
    sxx = float(np.sum(dt * dt))
    slope = float(np.sum(dt * (xb - xb.mean())) / sxx)
    resid = xb - xb.mean() - slope * dt
    se = math.sqrt(float(np.sum(resid * resid)) / (n_blocks - 2) / sxx)
    return Drift(slope, se, n_blocks)


@dataclass(frozen=True)
class WallColumn:
    """Carried and jam fractions of the discs at one moving sidewall over ``n_intervals`` snapshot intervals.

    ratios (M,): median vertical displacement of the touching discs over the wall's own, per interval (NaN
    when no disc touched).
    """

    wall: str
    carried_fraction: float
    jam_fraction: float
    n_intervals: int
    ratios: np.ndarray


def carried_ratios(series, wall_index, first_step=0, last_step=None):
    """Per snapshot interval inside [first_step, last_step]: median dy of the touching discs / the wall's dy.

    wall_index: 0 (left) or 1 (right). Returns ratios (M,), NaN where no disc touched or the wall did not move.
    """
    steps = series["snap_step"]
    last = steps[-1] if last_step is None else last_step
    walls, pos, radius = snapshot_walls(series), series["snap_pos"], series["radius"]
    ratios = []
    for s in range(len(steps) - 1):
        if steps[s] < first_step or steps[s + 1] > last:
            continue
        wall_dy = walls[s + 1, wall_index, 1] - walls[s, wall_index, 1]
        gap = np.abs(pos[s, :, 0] - walls[s, wall_index, 0])
        touching = gap <= radius * (1.0 + TOUCH_MARGIN)
        if not touching.any() or wall_dy == 0:
            ratios.append(math.nan)
            continue
        dy = pos[s + 1, touching, 1] - pos[s, touching, 1]
        ratios.append(float(np.median(dy)) / wall_dy)
    return np.array(ratios)


def wall_columns(series, scene, first_step=0, last_step=None):
    """A :class:`WallColumn` for each sidewall that moves at constant velocity (dict wall name -> column)."""
    out = {}
    for index, name in enumerate(("left", "right")):
        wall = scene["walls"][name]
        if wall["motion"] != "velocity" or wall["velocity"][1] == 0:
            continue
        r = carried_ratios(series, index, first_step, last_step)
        finite = r[np.isfinite(r)]
        carried = float(np.median(finite)) if len(finite) else math.nan
        jam = float(np.mean(finite < JAM_RATIO)) if len(finite) else math.nan
        out[name] = WallColumn(name, carried, jam, len(finite), r)
    return out
