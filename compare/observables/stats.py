"""Time averages and seed averages with standard errors.

Every average is an :class:`Estimate`: the mean, its standard error, the number of independent samples the
error rests on (blocks of one series, or seeds) and the averaging window. Standard library and numpy (SciPy
for Student's t, imported when a quantile is asked for).

Time series. A series sampled every Δ is correlated over its integrated autocorrelation time τ_int (in
samples), so the naive error σ/√n is too small by √(2τ_int). :func:`time_average` uses Flyvbjerg–Petersen
blocking (H. Flyvbjerg and H. G. Petersen, J. Chem. Phys. 91, 461 (1989)): the series is repeatedly halved
by averaging neighbouring pairs; at each level j (n_j blocks of 2^j samples) the estimate of the standard
error is √(s_j² / (n_j − 1)). It grows with j until the blocks are longer than the correlation time and
then stays on a plateau. The level is chosen with a stated rule (the hypothesis test of M. Jonsson,
Phys. Rev. E 98, 043304 (2018), in our own form): the lag-one autocorrelation r_k of the block means of
level k is, for uncorrelated blocks, ≈ N(0, 1/n_k), so M_j = Σ_{k ≥ j} n_k r_k² is ≈ χ² with (L − j)
degrees of freedom (L levels in all); the chosen level is the first j with M_j below the 99 % quantile
and with blocks at least 10 τ_int long (τ_int by Sokal's windowing): the variance of the mean of a block of L
correlated samples falls short of its L → ∞ value by about τ_int/L (exactly 2φ(1−φ^L)/(L(1−φ)(1+φ)) for
AR(1)), so 10 τ_int leaves it ~5 % low. The error is the larger of that level's and the next one's (blocks twice
as long, when ``min_blocks`` of them are left): a τ̂ that came out low then does not leave the error short.

Reliability. The estimate τ̂ is noisy and biased low on short series, and accepting an error because τ̂ came out
small selects the underestimates: with the former rule (N ≥ 50 τ̂, the chosen level's error) the accepted
errors of AR(1) series of 54–100 τ had se² ≈ 0.5× the truth. An error is marked ``reliable`` only from a series
of at least :data:`TAU_SPAN` = 300 τ̂ samples with a level that passes the test and ``min_blocks`` blocks left.
Measured on AR(1) series (τ = 0.5–20 samples, N = 300–40 000 τ, 400 series each; tests/test_observables_stats.py),
the accepted errors have se² within 0.91–1.07× the exact variance of the mean and their 95 % t-intervals cover
93–97 %; at N = 300 τ about 60 % are accepted, below 200 τ few. A single run shorter than that is "unreliable",
and a comparison row resting on it stays undecided: the seeds' spread, not one run, then carries the error.
Seeds. Independent runs are independent samples: :func:`seed_mean` (the one seed mean of the project: the
comparisons, the studies and the sweeps call it, each with its stated options) takes the mean over seeds and
the standard error from the seed-to-seed spread, s/√K with s the (K − 1) standard deviation, on K − 1 degrees
of freedom; optionally floored by the seeds' own errors combined (:func:`own_se`). Error bars of ⟨θ⟩ come from
seeds, not from the samples of one run, because θ is not stationary at small v_s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

Z_99 = 2.3263478740408408  # standard normal quantile at 0.99
TAU_BLOCKS = 10.0  # blocks at least this many integrated autocorrelation times long
TAU_SPAN = 300.0  # a reliable error needs a series at least this many τ̂_int long (see Reliability)


@dataclass(frozen=True)
class Estimate:
    """A mean with its standard error.

    mean, se: in the units of the averaged quantity (floats; arrays (B,) for the bins of a profile, which
    :func:`seed_mean` combines bin by bin); n: number of independent samples behind ``se`` (blocks, cycles or
    seeds); window: (first, last) value of the time axis used, in its units (None for seeds whose windows
    differ); reliable: False when the error rests on too few independent samples; dof: the degrees of freedom
    of ``se`` where they are not n − 1 (None: n − 1, see :attr:`degrees`).
    """

    mean: float
    se: float
    n: int
    window: tuple[float, float] | None = None
    reliable: bool = True
    dof: float | None = None

    @property
    def degrees(self) -> float:
        """Degrees of freedom of ``se``: ``dof``, else n − 1 (blocks, cycles or seeds as independent samples)."""
        return float(self.n - 1) if self.dof is None else float(self.dof)


def t_quantile(p: float, dof: float) -> float:
    """The p-quantile of Student's t with ``dof`` degrees of freedom (the normal one for dof = inf)."""
    from scipy import stats as sps  # here, so that importing this module stays light
    return float(sps.norm.ppf(p) if math.isinf(dof) else sps.t.ppf(p, dof))


def t_sf(x: float, dof: float) -> float:
    """P(T > x) for Student's t with ``dof`` degrees of freedom (normal for dof = inf)."""
    from scipy import stats as sps
    return float(sps.norm.sf(x) if math.isinf(dof) else sps.t.sf(x, dof))


def chi2_quantile_99(dof: int) -> float:
    """99 % quantile of χ² with ``dof`` degrees of freedom (Wilson–Hilferty; within 1 % for dof ≥ 1)."""
    h = 2.0 / (9.0 * dof)
    return dof * (1.0 - h + Z_99 * math.sqrt(h)) ** 3


def halve(x: np.ndarray) -> np.ndarray:
    """One blocking step: means of neighbouring pairs, (n,) -> (n // 2,); an odd first sample is dropped."""
    x = x[len(x) % 2:]
    return 0.5 * (x[0::2] + x[1::2])


def blocking_levels(x: np.ndarray) -> list[tuple[int, float, float]]:
    """Per blocking level j = 0, 1, ... (while at least 2 blocks): (n_j, variance s_j², lag-1 autocovariance).

    x (n,) finite; s_j² and the autocovariance are the biased (1/n_j) estimates over the n_j block means.
    """
    levels = []
    y = np.asarray(x, float)
    while len(y) >= 2:
        d = y - y.mean()
        n = len(y)
        levels.append((n, float(d @ d) / n, float(d[:-1] @ d[1:]) / n))
        y = halve(y)
    return levels


def chosen_level(levels: Sequence[tuple[int, float, float]]) -> int | None:
    """The first level j whose blocks look uncorrelated (M_j below the χ² 99 % quantile), or None."""
    terms = np.array([n * (g / v) ** 2 if v > 0 else 0.0 for n, v, g in levels])
    tail_sums = np.cumsum(terms[::-1])[::-1]  # M_j = sum over k >= j
    for j, m in enumerate(tail_sums):
        if m < chi2_quantile_99(len(levels) - j):
            return j
    return None


def blocked_se(x: np.ndarray, min_blocks: int = 8) -> tuple[float, int, bool]:
    """Standard error of the mean of a correlated series x (n,) by blocking: (se, n_blocks, reliable).

    The first level that passes the test of :func:`chosen_level` and whose blocks are at least ``TAU_BLOCKS``
    × τ̂_int long (τ̂_int from :func:`integrated_autocorr_time`) is chosen; the error is the larger of its own
    and the next level's, when that keeps at least ``min_blocks`` blocks. ``reliable`` requires such a level
    and a series of at least ``TAU_SPAN`` × τ̂_int samples (module docstring). Where no level passes, the largest
    error over the levels with at least ``min_blocks`` blocks (a lower bound on the true error) is returned,
    marked unreliable.
    """
    levels = blocking_levels(x)
    if not levels:
        return math.nan, len(x), False
    ses = [math.sqrt(v / (n - 1)) if n > 1 else math.nan for n, v, _ in levels]
    usable = [k for k, (n, _, _) in enumerate(levels) if n >= min_blocks] or [0]
    tau = integrated_autocorr_time(x)
    j = chosen_level(levels)
    if j is None:
        k = max(usable, key=lambda i: ses[i])
        return ses[k], levels[k][0], False
    j = max(j, min(len(levels) - 1, math.ceil(math.log2(max(TAU_BLOCKS * tau, 1.0)))))
    if j > usable[-1]:
        return ses[j], levels[j][0], False
    k = max(range(j, min(j + 1, usable[-1]) + 1), key=lambda i: ses[i])
    return ses[k], levels[k][0], len(x) >= TAU_SPAN * tau


def window_mask(t: np.ndarray, start: float | None = None, end: float | None = None) -> np.ndarray:
    """Boolean mask (T,) of the samples with start <= t <= end (either bound may be None)."""
    t = np.asarray(t, float)
    mask = np.ones(t.shape, bool)
    if start is not None:
        mask &= t >= start
    if end is not None:
        mask &= t <= end
    return mask


def time_average(t: np.ndarray, x: np.ndarray, start: float | None = None, end: float | None = None,
                 min_blocks: int = 8) -> Estimate:
    """Mean of x (T,) over the samples with start <= t <= end, with a block-averaged standard error.

    t (T,) is the time axis in any unit (s or steps); ``window`` is reported in that unit. Samples where x
    is not finite (e.g. a heap angle with too few columns) are dropped. n = number of blocks.
    """
    t, x = np.asarray(t, float), np.asarray(x, float)
    keep = window_mask(t, start, end) & np.isfinite(x)
    if not keep.any():
        return Estimate(math.nan, math.nan, 0, None, False)
    used, tt = x[keep], t[keep]
    se, n_blocks, reliable = blocked_se(used, min_blocks)
    return Estimate(float(used.mean()), se, n_blocks, (float(tt[0]), float(tt[-1])), reliable)


def autocorrelation(x: np.ndarray) -> np.ndarray:
    """Normalised autocorrelation ρ(k), k = 0 .. n-1, of x (n,) (biased estimator, via FFT); ρ(0) = 1."""
    d = np.asarray(x, float) - np.mean(x)
    n = len(d)
    spec = np.fft.rfft(d, 2 * n)
    acov = np.fft.irfft(spec * np.conj(spec), 2 * n)[:n]
    return acov / acov[0] if acov[0] > 0 else np.zeros(n)


def integrated_autocorr_time(x: np.ndarray, c: float = 5.0) -> float:
    """τ_int = 1/2 + Σ_{k=1}^{M} ρ(k) of x (n,), in samples, with Sokal's window: the first M >= c τ_int(M).

    Convention: var(mean) = 2 τ_int σ²/n (τ_int = 1/2 for white noise; (1+φ)/(2(1−φ)) for AR(1) with
    coefficient φ). Multiply by the sample spacing (e.g. ``sample_every`` steps) for a time.
    """
    rho = autocorrelation(x)
    tau = 0.5 + np.cumsum(rho[1:])  # tau[M-1] = τ_int(M)
    m = np.arange(1, len(rho))
    ok = m >= c * tau
    return float(tau[np.argmax(ok)] if ok.any() else tau[-1])


def mean_of(value: float | Estimate) -> float:
    """The mean of an :class:`Estimate`, or the number itself."""
    return value.mean if isinstance(value, Estimate) else value


def own_se(values: Sequence[Estimate], skip_unknown: bool = False):
    """The seeds' own (block or cycle) errors combined into an error of their mean: √(Σ se_i²)/K, K = len(values).

    se: floats, or arrays (B,) combined bin by bin. skip_unknown: a seed whose se is not finite adds nothing
    (what a floor needs: an unknown error floors nothing); otherwise it makes the result NaN (an error that is
    not known). NaN for K = 0.
    """
    k = len(values)
    if k == 0:
        return math.nan
    squares = [v.se ** 2 for v in values]
    if skip_unknown:
        squares = [np.where(np.isfinite(v.se), sq, 0.0) for v, sq in zip(values, squares)]
    total = np.sqrt(sum(squares)) / k
    return float(total) if np.ndim(total) == 0 else total


def seed_mean(values: Iterable[float | Estimate | None], own_floor: bool = False, keep_single: bool = False,
              skip_missing: bool = False) -> Estimate:
    """Mean over seeds (independent runs) with the standard error from the seed-to-seed spread: s/√K with s the
    (K − 1) standard deviation of the K seeds' values, on K − 1 degrees of freedom.

    values: one number or :class:`Estimate` per seed, in any unit (the result's); an Estimate's mean and se may
    be arrays (B,), the bins of a profile, each bin then combined on its own. The options, each a rule one
    caller needs:

    * ``skip_missing`` (the studies): None and non-finite means are left out first (a seed in which the
      observable could not be measured); scalars only.
    * ``keep_single`` (the studies, the comparisons): one seed keeps its own (block or cycle) error, n and dof:
      the Estimate itself (a plain number: ``Estimate(x, nan, 1)``). Otherwise one seed has no error (se NaN,
      unreliable): the sweeps' tables, which give the within-run error in a column of its own.
    * ``own_floor`` (the comparisons): with K >= 2 the error is never less than the seeds' own errors combined,
      :func:`own_se` (not finite ones left out), since with 2–3 seeds the spread alone can come out
      accidentally small; where the spread is not finite (a seed's value is not) the error stays NaN.

    Result: n = K, dof = K − 1 (K >= 2), window: the common window of the Estimates (None where they differ or
    for plain numbers), reliable when K >= 2 whatever the seeds' own errors (independent seeds give
    independent means). K = 0: ``Estimate(nan, nan, 0, None, False)``.
    """
    items = list(values)
    if skip_missing:
        items = [v for v in items if v is not None and math.isfinite(mean_of(v))]
    if keep_single and len(items) == 1:
        one = items[0]
        return one if isinstance(one, Estimate) else Estimate(float(one), math.nan, 1)
    means = np.array([mean_of(v) for v in items], float)
    k = len(means)
    windows = {v.window if isinstance(v, Estimate) else None for v in items}
    window = windows.pop() if len(windows) == 1 else None
    if k == 0:
        return Estimate(math.nan, math.nan, 0, window, False)
    mean = means.mean(axis=0)
    if k == 1:
        return Estimate(scalar(mean), scalar(np.full_like(mean, math.nan)), 1, window, False)
    se = np.std(means, axis=0, ddof=1) / math.sqrt(k)
    if own_floor:
        floor = own_se([v if isinstance(v, Estimate) else Estimate(v, math.nan, 1) for v in items], True)
        se = np.where(floor > se, floor, se)
    return Estimate(scalar(mean), scalar(se), k, window, True, k - 1)


def scalar(x):
    """A 0-d result as a float, an array (a profile's bins) as it is."""
    return float(x) if np.ndim(x) == 0 else x
