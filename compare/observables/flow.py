"""Granular flow from snapshots: displacements, wall and centre velocities, convection (Fig. 2).

Displacements are taken between two snapshots a whole number of cycles apart, so the oscillation with the
plate cancels and what is left is the drift (the paper shows displacements over 15 cycles). Discs are
assigned to a band by their position at the start of the window (Lagrangian): the left band holds the
centres with x − x_left < band, the right band x_right − x < band, the centre band |x − (x_left+x_right)/2|
< band/2; the default band is two mean diameters. A band's mean vertical velocity is ⟨Δy⟩/Δt; its flux
J = Σ v_y / band (s⁻¹) is the vertical particle current of the band per unit band width, integrated over
height (J · band / H discs per second cross a horizontal line of a band of height H).

Convection direction: 'down-at-walls' (down along both sidewalls, up in the centre: the paper's rolls),
'up-at-walls' (the reverse), or 'none'. Standard library and numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .heap import snapshot_walls

DOWN_AT_WALLS, UP_AT_WALLS, NONE = "down-at-walls", "up-at-walls", "none"


@dataclass(frozen=True)
class BandFlow:
    """Mean vertical velocities (cm/s) of the discs in the left, centre and right bands, their naive standard
    errors (cm/s; discs taken as independent), numbers of discs, fluxes Σv_y/band (s⁻¹), the band width (cm),
    the elapsed time (s) and the convection direction."""

    v_left: float
    v_centre: float
    v_right: float
    se_left: float
    se_centre: float
    se_right: float
    n_left: int
    n_centre: int
    n_right: int
    flux_left: float
    flux_centre: float
    flux_right: float
    band: float
    elapsed: float
    direction: str


def snapshot_pair(snap_step: np.ndarray, steps_apart: int, end: int = -1) -> tuple[int, int]:
    """Indices (i, j) of two snapshots ``steps_apart`` steps apart, j = ``end`` (default the last).

    snap_step (S,) the snapshot steps. Raises ValueError when no snapshot lies exactly that far back.
    """
    snap_step = np.asarray(snap_step)
    j = int(np.arange(len(snap_step))[end])
    hits = np.flatnonzero(snap_step == snap_step[j] - steps_apart)
    if len(hits) == 0:
        raise ValueError(f"no snapshot at step {snap_step[j] - steps_apart} ({steps_apart} steps before "
                         f"step {snap_step[j]})")
    return int(hits[0]), j


def steps_per_cycle(frequency: float, dt: float) -> int:
    """Number of steps in one cycle, 1/(f dt), which must be an integer (within 1e-6)."""
    n = 1.0 / (frequency * dt)
    if abs(n - round(n)) > 1e-6 * n:
        raise ValueError(f"a cycle is {n} steps, not a whole number")
    return int(round(n))


def displacements(pos_start: np.ndarray, pos_end: np.ndarray) -> np.ndarray:
    """Displacement vectors (N, 2) in cm from positions pos_start (N, 2) to pos_end (N, 2)."""
    return np.asarray(pos_end, float) - np.asarray(pos_start, float)


def band_masks(x: np.ndarray, x_left: float, x_right: float, band: float) -> dict:
    """Boolean masks (N,) of the discs with centre x (N,) in the 'left', 'centre' and 'right' bands (cm)."""
    x = np.asarray(x, float)
    middle = 0.5 * (x_left + x_right)
    return {"left": x - x_left < band, "centre": np.abs(x - middle) < 0.5 * band, "right": x_right - x < band}


def convection_direction(v_left: float, v_centre: float, v_right: float, se_left: float = 0.0,
                         se_centre: float = 0.0, se_right: float = 0.0, min_z: float = 2.0) -> str:
    """'down-at-walls', 'up-at-walls' or 'none' from the band velocities (cm/s).

    Each velocity must have the required sign by at least ``min_z`` of its standard error.
    """
    def sign(v, se):
        return 0 if not math.isfinite(v) or abs(v) <= min_z * (se if math.isfinite(se) else math.inf) \
            else (1 if v > 0 else -1)
    signs = (sign(v_left, se_left), sign(v_centre, se_centre), sign(v_right, se_right))
    if signs == (-1, 1, -1):
        return DOWN_AT_WALLS
    if signs == (1, -1, 1):
        return UP_AT_WALLS
    return NONE


def band_stats(vy: np.ndarray, mask: np.ndarray) -> tuple[float, float, int, float]:
    """(mean, naive standard error, count, sum) of vy (N,) over mask (N,)."""
    v = vy[mask]
    n = len(v)
    mean = float(v.mean()) if n else math.nan
    se = float(v.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return mean, se, n, float(v.sum())


def band_flow(pos_start: np.ndarray, pos_end: np.ndarray, elapsed: float, x_left: float, x_right: float,
              band: float, min_z: float = 2.0) -> BandFlow:
    """Mean vertical velocities and fluxes near each sidewall and in the centre over ``elapsed`` seconds.

    pos_start, pos_end (N, 2) cm; x_left, x_right: the sidewall planes (cm); band in cm.
    """
    pos_start = np.asarray(pos_start, float)
    vy = displacements(pos_start, pos_end)[:, 1] / elapsed
    masks = band_masks(pos_start[:, 0], x_left, x_right, band)
    (vl, sl, nl, tl), (vc, sc, nc, tc), (vr, sr, nr, tr) = (band_stats(vy, masks[k])
                                                              for k in ("left", "centre", "right"))
    return BandFlow(vl, vc, vr, sl, sc, sr, nl, nc, nr, tl / band, tc / band, tr / band, band, elapsed,
                    convection_direction(vl, vc, vr, sl, sc, sr, min_z))


def snapshot_flow(series: dict, dt: float, frequency: float, k_cycles: int = 15, end: int = -1,
                  band: float | None = None, min_z: float = 2.0) -> BandFlow:
    """:func:`band_flow` between the snapshot ``end`` and the one ``k_cycles`` cycles earlier.

    series: a run's arrays (``snap_step`` (S,), ``snap_pos`` (S, N, 2), ``radius`` (N,), ``wall_pos`` (T, 3, 2));
    dt in s, frequency in Hz; band defaults to two mean diameters (4 ⟨a⟩). Sidewall x from the first sample.
    """
    i, j = snapshot_pair(series["snap_step"], k_cycles * steps_per_cycle(frequency, dt), end)
    elapsed = (int(series["snap_step"][j]) - int(series["snap_step"][i])) * dt
    band = 4.0 * float(np.mean(series["radius"])) if band is None else band
    wall_pos = np.asarray(series["wall_pos"], float)
    return band_flow(series["snap_pos"][i], series["snap_pos"][j], elapsed, wall_pos[0, 0, 0], wall_pos[0, 1, 0],
                     band, min_z)


def wall_band_velocity(series: dict, wall_index: int, band: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Mean vertical velocity (cm/s) of the discs whose centres lie within ``band`` cm of a sidewall, at each
    snapshot: (snap_step (S,), v (S,), NaN where the band is empty). Eulerian: the band is taken at each
    snapshot from that snapshot's sidewall position. wall_index 0 (left) or 1 (right); band defaults to two
    mean diameters (4 ⟨a⟩)."""
    band = 4.0 * float(np.mean(series["radius"])) if band is None else band
    x = series["snap_pos"][:, :, 0]
    wall_x = snapshot_walls(series)[:, wall_index, 0][:, None]
    inside = np.abs(x - wall_x) < band
    vy = series["snap_vel"][:, :, 1]
    count = inside.sum(axis=1)
    with np.errstate(invalid="ignore"):
        v = np.where(count > 0, (vy * inside).sum(axis=1) / np.maximum(count, 1), np.nan)
    return series["snap_step"], v
