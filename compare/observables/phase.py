"""Phase-resolved averages over the vibration cycle: c(φ) and f_s(φ) (Lee 1993, Fig. 2 insets).

φ = f t mod 1 (the ``phase`` series; the plate is at y_b = A sin 2πφ and moves with velocity ∝ cos 2πφ),
binned into ``n_bins`` = 20 bins with edges k/20. A sample belongs to cycle floor(f t). For each complete
cycle (one with samples in every bin) and each bin, the samples are averaged; the profile is the mean of
these per-cycle bin means over the chosen cycles, and its standard error comes from their cycle-to-cycle
spread (cycles as independent samples, (n − 1) standard deviation).

Summary numbers that test the paper's claims:
- :func:`half_contrast`: mean of c over the downward half of the cycle (0.25 < φ < 0.75, the plate moving
  down) and over the upward half, and their difference (the paper: c is smaller in the downward phase);
  per-cycle differences, so the error of the difference includes the correlation of the two halves.
- :func:`cycle_mean`: the cycle mean of f_s, the net shear of the right wall on the particles in dyn
  (negative = downward on the particles; the paper: net downward).
- :func:`velocity_coupling`: the first cosine coefficient of f_s, 2⟨f_s cos 2πφ⟩ in dyn (negative when f_s is
  opposite to the plate velocity, as in the paper), and the correlation coefficient of the mean profile with
  cos 2πφ.
Standard library and numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .stats import Estimate

N_BINS = 20
DOWNWARD = (0.25, 0.75)  # phases in which the plate moves down (velocity ∝ cos 2πφ < 0)
RIGHT, VERTICAL = 1, 1   # wall_force[:, RIGHT, VERTICAL]: vertical force of the right wall on the particles


@dataclass(frozen=True)
class PhaseProfile:
    """A phase-resolved average over cycles.

    centres (B,): bin centres in units of a cycle; mean, se (B,): the profile and its standard error in the
    units of the averaged series; per_cycle (C, B): the bin means of each cycle used; cycles (C,): their
    indices floor(f t).
    """

    centres: np.ndarray
    mean: np.ndarray
    se: np.ndarray
    per_cycle: np.ndarray
    cycles: np.ndarray

    @property
    def window(self) -> tuple[float, float]:
        """(first, last) cycle index used."""
        return float(self.cycles[0]), float(self.cycles[-1])


@dataclass(frozen=True)
class HalfContrast:
    """Means over the downward half (0.25 < φ < 0.75) and the upward half of the cycle, and down − up."""

    down: Estimate
    up: Estimate
    difference: Estimate


def bin_centres(n_bins: int = N_BINS) -> np.ndarray:
    """Centres (B,) of the phase bins with edges k / n_bins."""
    return (np.arange(n_bins) + 0.5) / n_bins


def bins_and_cycles(t: np.ndarray, phase: np.ndarray, frequency: float,
                    n_bins: int = N_BINS) -> tuple[np.ndarray, np.ndarray]:
    """Phase bin (T,) and cycle index floor(f t) (T,) of each sample; t (T,) s, phase (T,), frequency Hz.

    The cycle index is taken as round(f t − φ), so it always agrees with the phase series given. A phase
    within 1e-6 of a bin edge (round-off of f t) goes to the upper bin; φ → 1 wraps to bin 0 of the next cycle.
    """
    t, phase = np.asarray(t, float), np.asarray(phase, float)
    if not np.all(np.isfinite(phase)):
        raise ValueError("phase series holds NaN: the run has no vibrating wall")
    cycle = np.rint(frequency * t - phase).astype(np.int64)
    b = np.floor(phase * n_bins + 1e-6).astype(np.int64)
    wrap = b >= n_bins
    b[wrap] = 0
    cycle[wrap] += 1
    return b, cycle


def complete_cycles(bins: np.ndarray, cycle: np.ndarray, n_bins: int = N_BINS) -> np.ndarray:
    """Sorted indices of the cycles that have at least one sample in every phase bin."""
    ids = np.unique(cycle)
    filled = np.zeros((len(ids), n_bins), bool)
    filled[np.searchsorted(ids, cycle), bins] = True
    return ids[filled.all(axis=1)]


def choose_cycles(complete: np.ndarray, n_last: int | None = None, first: int | None = None) -> np.ndarray:
    """The cycles to average: the complete cycles from index ``first`` on, then the last ``n_last`` of them."""
    chosen = complete if first is None else complete[complete >= first]
    if n_last is not None:
        chosen = chosen[-n_last:]
    if len(chosen) == 0:
        raise ValueError("no complete cycle in the chosen window")
    return chosen


def per_cycle_bin_means(values: np.ndarray, bins: np.ndarray, cycle: np.ndarray, cycles: np.ndarray,
                        n_bins: int = N_BINS) -> np.ndarray:
    """Mean of values (T,) per (cycle in ``cycles``, bin): (C, B); NaN where a cycle has no sample in a bin."""
    use = np.isin(cycle, cycles)
    row = np.searchsorted(cycles, cycle[use])
    total = np.zeros((len(cycles), n_bins))
    count = np.zeros((len(cycles), n_bins))
    np.add.at(total, (row, bins[use]), np.asarray(values, float)[use])
    np.add.at(count, (row, bins[use]), 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return total / count


def mean_and_se(samples: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error s/√n ((n − 1) standard deviation) of independent samples along ``axis``."""
    n = samples.shape[axis]
    se = np.std(samples, axis=axis, ddof=1) / math.sqrt(n) if n > 1 else np.full_like(samples.mean(axis), np.nan)
    return samples.mean(axis=axis), se


def phase_profile(t: np.ndarray, phase: np.ndarray, values: np.ndarray, frequency: float,
                  n_last: int | None = None, first: int | None = None, n_bins: int = N_BINS) -> PhaseProfile:
    """Phase-resolved mean of values (T,) over complete cycles (the last ``n_last`` from cycle ``first`` on).

    t (T,) s, phase (T,) in cycles, frequency in Hz; the result is in the units of ``values``.
    """
    bins, cycle = bins_and_cycles(t, phase, frequency, n_bins)
    cycles = choose_cycles(complete_cycles(bins, cycle, n_bins), n_last, first)
    per_cycle = per_cycle_bin_means(values, bins, cycle, cycles, n_bins)
    mean, se = mean_and_se(per_cycle)
    return PhaseProfile(bin_centres(n_bins), mean, se, per_cycle, cycles)


def coordination_profile(series: dict, frequency: float, n_last: int | None = 20,
                         first: int | None = None, n_bins: int = N_BINS) -> PhaseProfile:
    """c(φ): particle–particle contacts per particle (series ``coordination``), per phase bin."""
    return phase_profile(series["t"], series["phase"], series["coordination"], frequency, n_last, first, n_bins)


def shear_force(series: dict) -> np.ndarray:
    """f_s (T,) in dyn: vertical force of the right wall on the particles, ``wall_force[:, 1, 1]``."""
    return np.asarray(series["wall_force"], float)[:, RIGHT, VERTICAL]


def shear_force_profile(series: dict, frequency: float, n_last: int | None = 20,
                        first: int | None = None, n_bins: int = N_BINS) -> PhaseProfile:
    """f_s(φ) in dyn: vertical force of the right wall on the particles, per phase bin (positive = up)."""
    return phase_profile(series["t"], series["phase"], shear_force(series), frequency, n_last, first, n_bins)


def estimate(samples: np.ndarray, profile: PhaseProfile) -> Estimate:
    """An :class:`Estimate` from one number per cycle (C,), with the profile's cycle window."""
    mean, se = mean_and_se(np.asarray(samples, float))
    return Estimate(float(mean), float(se), len(samples), profile.window, len(samples) > 1)


def half_contrast(profile: PhaseProfile, downward: tuple[float, float] = DOWNWARD) -> HalfContrast:
    """Mean over the downward half (bin centres in ``downward``) and the upward half, and down − up.

    Each half is averaged per cycle first; the errors come from the cycle-to-cycle spread (for the
    difference, of the per-cycle differences).
    """
    down = (profile.centres > downward[0]) & (profile.centres < downward[1])
    c_down = profile.per_cycle[:, down].mean(axis=1)
    c_up = profile.per_cycle[:, ~down].mean(axis=1)
    return HalfContrast(estimate(c_down, profile), estimate(c_up, profile), estimate(c_down - c_up, profile))


def cycle_mean(profile: PhaseProfile) -> Estimate:
    """Mean over the cycle (bins weighted equally) with its cycle-to-cycle error; for f_s the net shear in dyn."""
    return estimate(profile.per_cycle.mean(axis=1), profile)


def cosine_coefficient(profile: PhaseProfile) -> Estimate:
    """First cosine coefficient 2⟨g(φ) cos 2πφ⟩ of the profile (per cycle, then over cycles).

    For f_s: negative when the force is opposite to the plate velocity (∝ cos 2πφ for y_b = A sin 2πφ, A > 0).
    """
    weights = 2.0 * np.cos(2 * np.pi * profile.centres) / len(profile.centres)
    return estimate(profile.per_cycle @ weights, profile)


def profile_correlation(profile: PhaseProfile) -> float:
    """Pearson correlation coefficient of the mean profile (B,) with cos 2πφ (plate velocity), in [−1, 1]."""
    return float(np.corrcoef(profile.mean, np.cos(2 * np.pi * profile.centres))[0, 1])


def velocity_coupling(profile: PhaseProfile) -> tuple[Estimate, float]:
    """(cosine coefficient with its error, correlation of the mean profile with the plate velocity)."""
    return cosine_coefficient(profile), profile_correlation(profile)


def vibration_summary(series: dict, frequency: float, n_last: int | None = 20,
                      first: int | None = None) -> dict:
    """The numbers behind the paper's vibration claims, each an :class:`Estimate` or a float, and the profiles
    they rest on.

    c_down, c_up, c_down_minus_up (contacts per particle; paper: c_down < c_up); fs_net (dyn; paper: < 0,
    net downward shear); fs_cos (dyn; paper: < 0, f_s opposite to the plate velocity) and fs_corr (−1..1);
    c_profile, fs_profile: c(φ) and f_s(φ) (:class:`PhaseProfile`) over the same cycles.
    """
    c_profile = coordination_profile(series, frequency, n_last, first)
    c = half_contrast(c_profile)
    fs = shear_force_profile(series, frequency, n_last, first)
    fs_cos, fs_corr = velocity_coupling(fs)
    return {"c_down": c.down, "c_up": c.up, "c_down_minus_up": c.difference,
            "fs_net": cycle_mean(fs), "fs_cos": fs_cos, "fs_corr": fs_corr, "c_profile": c_profile, "fs_profile": fs}
