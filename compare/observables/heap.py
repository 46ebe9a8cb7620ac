"""Heap angle of a configuration and of a run, from a surface profile.

Columns of width ``bin_width`` span the box from the left to the right wall; the first and the last column
(within one column of a wall) are dropped. Two estimators of the surface height h_k of column k:

* ``highest``: h_k = max(y + a) over the discs whose centres fall in the column (the paper's reading). A
  single disc thrown above a fluidised bed moves it by its whole flight height.
* ``material``: h_k = y_floor + A_k / (bin_width · φ), A_k the disc area inside the column (each disc's area
  split exactly between the columns it spans, so a lattice does not alias with the columns) and φ the bulk
  packing fraction (``observables.packing_fraction``): the height the column's material would fill at the bulk
  density. A saltating disc moves it by only its own area / (bin_width · φ), whatever its height.

A tilted pile (asymmetric shear) has one slope, θ = atan(dh/dx), signed so that θ > 0 when the surface rises
towards the upward-moving wall; a peaked pile has θ = (atan s_left − atan s_right)/2 from separate fits of the
two halves, θ > 0 for a heap. The centre-minus-wall height (mean h of the middle third of the columns minus the
mean of the two outermost kept columns) is a second, fit-free measure of a peaked heap. Angles in degrees,
lengths in cm.

Run level: :func:`theta_series` is θ of every snapshot; :func:`stroboscopic` averages the material profile
at one drive phase over the cycles of a window (a vibrated bed is a gas at some phases and packed at others).
Standard library and numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reference.scenes.drive import drive_frequency

ESTIMATORS = ("highest", "material")


# -- one configuration ------------------------------------------------------------------------------------
def column_index(x, x_left, x_right, bin_width):
    """Column index (N,) of each x (N,) and the number of columns K; columns k < 1 or k > K − 2 are edge ones."""
    n_bins = int(math.floor((x_right - x_left) / bin_width + 1e-9))
    return np.floor((np.asarray(x) - x_left) / bin_width + 1e-12).astype(int), n_bins


def column_centres(x_left, n_bins, bin_width):
    """Centres (K,) of the K columns starting at x_left."""
    return x_left + bin_width * (np.arange(n_bins) + 0.5)


def highest_profile(pos, radius, x_left, x_right, bin_width=0.3):
    """Column centres and surface heights, each (K',), for pos (N, 2) and radius (N,) in cm: h = max(y + a).

    Empty columns and the two columns next to the walls are left out.
    """
    k, n_bins = column_index(pos[:, 0], x_left, x_right, bin_width)
    inside = (k >= 1) & (k <= n_bins - 2)
    top = np.full(n_bins, -np.inf)
    np.maximum.at(top, k[inside], pos[inside, 1] + radius[inside])
    keep = np.isfinite(top)
    return column_centres(x_left, n_bins, bin_width)[keep], top[keep]


def area_left_of(u, a):
    """Area of a disc of radius a (N,) on the side x < x_centre + u of a vertical line, u (N,) cm; cm²."""
    c = np.clip(u / a, -1.0, 1.0)
    return a * a * (0.5 * math.pi + np.arcsin(c) + c * np.sqrt(1.0 - c * c))


def column_areas(x, radius, x_left, n_bins, bin_width):
    """Disc area (K,) in cm² inside each of the K columns, for centres x (N,) and radii (N,) <= bin_width.

    A disc spans at most its own column and its two neighbours; area outside [x_left, x_left + K·bin_width]
    is dropped.
    """
    k, _ = column_index(x, x_left, x_left + n_bins * bin_width, bin_width)
    area = np.zeros(n_bins)
    for shift in (-1, 0, 1):
        col = k + shift
        left_edge = x_left + bin_width * col
        part = area_left_of(left_edge + bin_width - x, radius) - area_left_of(left_edge - x, radius)
        ok = (col >= 0) & (col < n_bins)
        np.add.at(area, col[ok], part[ok])
    return area


def material_profile(pos, radius, x_left, x_right, y_floor, bin_width=0.3, packing_fraction=0.82):
    """Column centres and material-equivalent heights, each (K',): h = y_floor + A_k / (bin_width · φ).

    pos (N, 2), radius (N,) cm (radii at most bin_width); y_floor: height of the bottom wall (cm). Empty
    columns stay in (h = y_floor); the two columns next to the walls are left out.
    """
    n_bins = column_index(pos[:1, 0], x_left, x_right, bin_width)[1]
    area = column_areas(pos[:, 0], radius, x_left, n_bins, bin_width)
    interior = slice(1, n_bins - 1)
    return (column_centres(x_left, n_bins, bin_width)[interior],
            y_floor + area[interior] / (bin_width * packing_fraction))


def fitted_slope(x, h):
    """Least-squares slope dh/dx of h (K,) against x (K,); NaN with fewer than two columns."""
    if len(x) < 2:
        return math.nan
    dx = x - x.mean()  # closed-form least squares: deterministic, unlike a LAPACK call
    return float(np.sum(dx * (h - h.mean())) / np.sum(dx * dx))


def tilted_angle_of(x, h, rising="right"):
    """θ = atan(slope) of a profile x, h (K,), degrees, positive when it rises towards the ``rising`` wall."""
    theta = math.degrees(math.atan(fitted_slope(x, h)))
    return theta if rising == "right" else -theta


def peaked_angle_of(x, h, middle):
    """θ = (atan s_left − atan s_right)/2 in degrees from fits of the halves x < middle and x > middle."""
    left, right = x < middle, x > middle
    s_left, s_right = fitted_slope(x[left], h[left]), fitted_slope(x[right], h[right])
    return math.degrees(0.5 * (math.atan(s_left) - math.atan(s_right)))


def centre_minus_wall(x, h):
    """Mean height of the middle third of the columns minus the mean of the two outermost ones (cm)."""
    if len(x) < 3:
        return math.nan
    third = (x.max() - x.min()) / 3.0
    centre = (x > x.min() + third) & (x < x.max() - third)
    return float(h[centre].mean() - 0.5 * (h[0] + h[-1])) if centre.any() else math.nan


def rising_wall(scene):
    """The sidewall that moves up relative to the other ('right' when neither does)."""
    v = {name: scene["walls"][name]["velocity"][1] if scene["walls"][name]["motion"] == "velocity" else 0.0
         for name in ("left", "right")}
    return "left" if v["left"] > v["right"] else "right"


def profile_of(pos, radius, wall_pos, scene, estimator=None):
    """The surface profile (x, h) of one configuration with the scene's (or the given) estimator.

    pos (N, 2), radius (N,), wall_pos (3, 2) as in the run outputs (left, right, bottom reference points).
    """
    obs = scene["observables"]
    estimator = estimator or obs["surface"]
    x_left, x_right = float(wall_pos[0][0]), float(wall_pos[1][0])
    if estimator == "highest":
        return highest_profile(pos, radius, x_left, x_right, obs["bin_width"])
    if estimator == "material":
        return material_profile(pos, radius, x_left, x_right, float(wall_pos[2][1]), obs["bin_width"],
                                obs["packing_fraction"])
    raise ValueError(f"unknown surface estimator '{estimator}' (choose from {', '.join(ESTIMATORS)})")


def angle_of_profile(x, h, wall_pos, scene):
    """The scene's heap angle (tilted or peaked, per ``observables.heap``) of a profile x, h (K,), degrees."""
    if scene["observables"]["heap"] == "peaked":
        return peaked_angle_of(x, h, 0.5 * (float(wall_pos[0][0]) + float(wall_pos[1][0])))
    return tilted_angle_of(x, h, rising_wall(scene))


def heap_angle(pos, radius, wall_pos, scene, estimator=None):
    """The scene's heap angle of one configuration (degrees); pos (N, 2), radius (N,), wall_pos (3, 2)."""
    x, h = profile_of(pos, radius, wall_pos, scene, estimator)
    return angle_of_profile(x, h, wall_pos, scene)


# -- a run ------------------------------------------------------------------------------------------------
def snapshot_walls(series):
    """Wall reference points at each snapshot, (S, 3, 2): the samples taken at the snapshot steps."""
    idx = np.searchsorted(series["step"], series["snap_step"])
    idx = np.clip(idx, 0, len(series["step"]) - 1)
    if not np.array_equal(series["step"][idx], series["snap_step"]):
        raise ValueError("snapshots are not taken at sample steps (run.snapshot_every must be a multiple of "
                         "run.sample_every)")
    return series["wall_pos"][idx]


def theta_series(series, scene, estimator=None):
    """(snap_step (S,), θ (S,) degrees): the heap angle of every snapshot of a run."""
    walls, radius = snapshot_walls(series), series["radius"]
    theta = np.array([heap_angle(p, radius, w, scene, estimator) for p, w in zip(series["snap_pos"], walls)])
    return series["snap_step"], theta


@dataclass(frozen=True)
class Stroboscopic:
    """Surface at one drive phase over the cycles of a window.

    cycles (C,): cycle index floor(f t) of each snapshot used; theta (C,): θ of each (degrees);
    height (C,): centre-minus-wall height of each (cm); x, h (K,): the cycle-averaged profile;
    theta_of_mean: θ of that averaged profile (degrees).
    """

    cycles: np.ndarray
    theta: np.ndarray
    height: np.ndarray
    x: np.ndarray
    h: np.ndarray
    theta_of_mean: float


def strobe_snapshots(series, scene, first_step=0, last_step=None):
    """Indices of the snapshots within [first_step, last_step] taken at ``observables.strobe_phase``.

    A snapshot counts when its phase is within half a sample interval of the strobe phase. Raises ValueError
    without vibration or when no snapshot falls on that phase (snapshot_every must resolve it).
    """
    f = drive_frequency(scene)
    if f is None:
        raise ValueError("the stroboscopic surface needs a vibrating wall")
    dt, target = scene["run"]["dt"], scene["observables"]["strobe_phase"]
    steps = series["snap_step"]
    last = steps[-1] if last_step is None else last_step
    phase = (f * steps * dt) % 1.0
    distance = np.abs((phase - target + 0.5) % 1.0 - 0.5)
    tolerance = 0.5 * scene["run"]["sample_every"] * dt * f
    picked = np.nonzero((distance <= tolerance + 1e-9) & (steps >= first_step) & (steps <= last))[0]
    if len(picked) == 0:
        raise ValueError(f"no snapshot at drive phase {target} between steps {first_step} and {last}; "
                         f"choose run.snapshot_every to divide the {1 / (f * dt):g} steps of a cycle")
    return picked


def stroboscopic(series, scene, first_step=0, last_step=None, estimator="material"):
    """The :class:`Stroboscopic` surface of a run over the snapshots at the strobe phase in the window."""
    idx = strobe_snapshots(series, scene, first_step, last_step)
    walls, radius = snapshot_walls(series)[idx], series["radius"]
    profiles = [profile_of(series["snap_pos"][k], radius, w, scene, estimator) for k, w in zip(idx, walls)]
    theta = np.array([angle_of_profile(x, h, w, scene) for (x, h), w in zip(profiles, walls)])
    height = np.array([centre_minus_wall(x, h) for x, h in profiles])
    x = profiles[0][0]
    if not all(len(p[0]) == len(x) for p in profiles):  # highest-disc profiles may lack empty columns
        raise ValueError("profiles differ in their columns; use the material estimator")
    h = np.mean([p[1] for p in profiles], axis=0)
    f, dt = drive_frequency(scene), scene["run"]["dt"]
    cycles = np.floor(f * series["snap_step"][idx] * dt + 1e-9).astype(int)
    return Stroboscopic(cycles, theta, height, x, h, angle_of_profile(x, h, walls[0], scene))
