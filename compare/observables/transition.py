"""Tests for the order of a transition in a control parameter x (the sidewall friction μ_pw): the width of the
order parameter's rise (a jump is a rise narrower than the grid), bimodal values at one x, a hysteresis loop, and the build-up (relaxation) time.

Pure functions of numbers already measured (per-seed values, per-point means with errors, θ and x along one
run). Conventions: means and errors in the order parameter's unit (degrees for ⟨θ⟩); x in its own unit
(dimensionless friction); random draws only from an explicit seed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import stats

# -- bimodality -------------------------------------------------------------------------------------------
EM_ITERATIONS = 300  # per start; log L within 1e-4 of 2000 iterations on 40-sample bimodal sets
EM_STARTS = (0.2, 0.35, 0.5, 0.65, 0.8)  # starting splits of the sorted samples (quantiles)
MIN_SHARE = 0.2  # the smaller component of a bimodal sample holds at least this share (2 of 8 seeds)
BOOTSTRAP_DRAWS = 199  # p-values in steps of 1/200: enough to tell p < 0.05 from p > 0.1


@dataclass(frozen=True)
class Bimodality:
    """Likelihood-ratio test of two equal-variance Gaussian components against one.

    statistic: 2 (log L₂ − log L₁); p_value from a parametric bootstrap of the one-Gaussian fit; means (2,),
    weight of the first component, sigma (common), separation |m₁ − m₂|/σ (a mixture of two equal halves is
    bimodal only beyond 2); n samples.
    """

    statistic: float
    p_value: float
    means: tuple[float, float]
    weight: float
    sigma: float
    separation: float
    n: int

    @property
    def bimodal(self) -> bool:
        """Two components at 5 %, separated enough that the density has two maxima, each holding at least
        :data:`MIN_SHARE` of the samples (one seed in eight far from the rest is an outlier, not a state)."""
        return self.p_value < 0.05 and self.separation > 2.0 and min(self.weight, 1 - self.weight) >= MIN_SHARE


def two_gaussians(xs: np.ndarray) -> tuple[np.ndarray, ...]:
    """EM fits of two Gaussians with one common variance to each row of xs (B, n): (log L, m₁, m₂, weight of
    component 1, σ), each (B,).

    Started from splits of the sorted samples into a lower and an upper group at the quantiles
    :data:`EM_STARTS` (deterministic), :data:`EM_ITERATIONS` iterations each; the best likelihood is kept.
    The common variance keeps the likelihood bounded (no component can collapse on one sample).
    """
    xs = np.sort(np.atleast_2d(np.asarray(xs, float)), axis=1)
    b, n = xs.shape
    floor = 1e-12 * np.maximum(xs.var(axis=1), 1e-300)[:, None]
    best = None
    for split in sorted({min(max(int(round(q * n)), 1), n - 1) for q in EM_STARTS}):
        lower = np.arange(n) < split
        m = np.stack((xs[:, lower].mean(axis=1), xs[:, ~lower].mean(axis=1)), axis=1)[:, None, :]  # (B, 1, 2)
        w = np.array([split / n, 1 - split / n])[None, None, :]
        var = np.maximum(np.mean((xs - np.where(lower, m[:, 0, :1], m[:, 0, 1:])) ** 2, axis=1), floor[:, 0])
        var = var[:, None, None]
        for _ in range(EM_ITERATIONS):
            dens = w * np.exp(-0.5 * (xs[:, :, None] - m) ** 2 / var) / np.sqrt(2 * np.pi * var)  # (B, n, 2)
            r = dens / np.maximum(dens.sum(axis=2, keepdims=True), 1e-300)
            nk = np.maximum(r.sum(axis=1, keepdims=True), 1e-12)                                  # (B, 1, 2)
            w, m = nk / n, (r * xs[:, :, None]).sum(axis=1, keepdims=True) / nk
            var = np.maximum((r * (xs[:, :, None] - m) ** 2).sum(axis=(1, 2)) / n, floor[:, 0])[:, None, None]
        dens = w * np.exp(-0.5 * (xs[:, :, None] - m) ** 2 / var) / np.sqrt(2 * np.pi * var)
        loglik = np.log(np.maximum(dens.sum(axis=2), 1e-300)).sum(axis=1)
        fit = (loglik, m[:, 0, 0], m[:, 0, 1], w[:, 0, 0] if w.shape[0] == b else np.full(b, w[0, 0, 0]),
               np.sqrt(var[:, 0, 0]))
        if best is None:
            best = fit
        else:
            better = fit[0] > best[0]
            best = tuple(np.where(better, f, g) for f, g in zip(fit, best))
    return best


def gaussian_logliks(xs: np.ndarray) -> np.ndarray:
    """Maximum log-likelihood of one Gaussian for each row of xs (B, n): (B,)."""
    var = np.maximum(xs.var(axis=1), 1e-300)
    return -0.5 * xs.shape[1] * (np.log(2 * np.pi * var) + 1.0)


def bimodality(samples, seed: int = 0, draws: int = BOOTSTRAP_DRAWS) -> Bimodality:
    """:class:`Bimodality` of samples (n,), n ≥ 4; the bootstrap draws ``draws`` samples of size n from the
    fitted single Gaussian with ``numpy.random.default_rng(seed)``."""
    x = np.asarray(samples, float)
    if len(x) < 4:
        raise ValueError(f"a bimodality test needs at least 4 samples (got {len(x)})")
    (loglik,), (m1,), (m2,), (w,), (sigma,) = two_gaussians(x[None, :])
    stat = max(2.0 * float(loglik - gaussian_logliks(x[None, :])[0]), 0.0)
    null = np.random.default_rng(seed).normal(np.mean(x), np.std(x), (draws, len(x)))
    null_stat = 2.0 * (two_gaussians(null)[0] - gaussian_logliks(null))
    p = (1 + int(np.sum(null_stat >= stat - 1e-9))) / (draws + 1)
    return Bimodality(stat, p, (float(m1), float(m2)), float(w), float(sigma),
                      abs(m1 - m2) / sigma if sigma > 0 else math.inf, len(x))


# -- bistability: block means within runs and run means across them -----------------------------------------
BISTABLE_DRAWS = 3999  # null draws: p in steps of 1/4000, below Holm's smallest threshold over 16 points (0.01/16)
MIN_GROUP = 2  # a state holds at least two samples: a single value far from the rest is an outlier


def block_means(x, min_blocks: int = 4) -> np.ndarray:
    """Means (m,) of consecutive blocks of a series x (n,) sampled evenly, each block ``stats.TAU_BLOCKS`` × τ̂_int
    samples long (τ̂_int: :func:`compare.observables.stats.integrated_autocorr_time` of x itself), so that the
    block means are close to independent; the first n mod L samples are dropped. Empty when fewer than
    ``min_blocks`` blocks fit (too short a series to read states within it)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return np.empty(0)
    length = max(int(math.ceil(stats.TAU_BLOCKS * stats.integrated_autocorr_time(x))), 1)
    m = len(x) // length
    if m < min_blocks:
        return np.empty(0)
    return x[len(x) - m * length:].reshape(m, length).mean(axis=1)


def split_statistic(xs) -> np.ndarray:
    """2 log of the likelihood ratio of two Gaussian groups with one common variance against one Gaussian, for
    each row of xs (B, n), n ≥ 2 MIN_GROUP: n ln(S / min_k S_k), S the sum of squares about the mean and S_k
    the within-group sum of squares of the sorted samples split after the k-th (each group ≥ MIN_GROUP).

    The groups are fitted by their best split (the classification likelihood of the two-component mixture: in
    one dimension the optimal partition is a split of the sorted values), exact and O(n) per row, where the
    EM fit of :func:`two_gaussians` is iterative. Location- and scale-free: its null distribution is that of
    standard normal samples of the same size. (B,)."""
    xs = np.sort(np.atleast_2d(np.asarray(xs, float)), axis=1)
    xs = xs - xs.mean(axis=1, keepdims=True)
    n = xs.shape[1]
    k = np.arange(MIN_GROUP, n - MIN_GROUP + 1)
    s1, s2 = np.cumsum(xs, axis=1)[:, k - 1], np.cumsum(xs ** 2, axis=1)[:, k - 1]
    total = np.sum(xs ** 2, axis=1)
    within = (s2 - s1 ** 2 / k) + (total[:, None] - s2) - s1 ** 2 / (n - k)   # the total sum is 0 after centring
    return n * np.log(np.maximum(total, 1e-300) / np.maximum(within.min(axis=1), 1e-300 * np.maximum(total, 1e-300)))


@dataclass(frozen=True)
class Bistability:
    """Two states against one at one control value, from runs' block means and their run means.

    statistic: the sum of :func:`split_statistic` over the run means (across runs, when at least 2 MIN_GROUP
    runs) and over each run's block means (within runs, for runs with at least 2 MIN_GROUP blocks); p_value:
    its upper tail under the one-state null, from a parametric bootstrap; sizes: the sample sizes of the terms
    (run means first when they count, then the runs' block counts).
    """

    statistic: float
    p_value: float
    sizes: tuple[int, ...]


@lru_cache(maxsize=32)
def null_statistics(sizes: tuple[int, ...], seed: int, draws: int) -> np.ndarray:
    """``draws`` values (draws,) of the :class:`Bistability` statistic of independent one-Gaussian samples of the
    given sizes. The bootstrap of the fitted one-state null: each term is free of its sample's mean and
    variance, so a standard normal draw stands for any fitted Gaussian, and the terms are independent under the
    null (a Gaussian sample's standardised values are independent of its mean and spread). Cached per design."""
    rng = np.random.default_rng(seed)
    total = np.zeros(draws)
    for n in sizes:
        total += split_statistic(rng.standard_normal((draws, n)))
    return total


def bistability(run_blocks, seed: int = 0, draws: int = BISTABLE_DRAWS) -> Bistability:
    """:class:`Bistability` of the runs at one control value; run_blocks: one array of block means per run
    (:func:`block_means`; a run without blocks, or with fewer than 2 MIN_GROUP, gives its mean only, a
    one-element array). The run means are the means of the block means (the run's window mean). Raises
    ValueError when no term has enough samples."""
    runs = [np.asarray(b, float) for b in run_blocks if len(b)]
    means = np.array([b.mean() for b in runs])
    samples = ([means] if len(means) >= 2 * MIN_GROUP else []) + [b for b in runs if len(b) >= 2 * MIN_GROUP]
    if not samples:
        raise ValueError(f"a bistability test needs {2 * MIN_GROUP} runs or a run of {2 * MIN_GROUP} blocks")
    sizes = tuple(len(v) for v in samples)
    stat = float(sum(split_statistic(v)[0] for v in samples))
    null = null_statistics(sizes, seed, draws)
    return Bistability(stat, (1 + int(np.sum(null >= stat - 1e-9))) / (draws + 1), sizes)


# -- a jump of the mean: the width of the rise ---------------------------------------------------------------
@dataclass(frozen=True)
class Rise:
    """The best fit of means y(x) by a flat level b, a linear rise of height R over a width w starting at x₀,
    and a linear slope s after it (a plateau when s ≈ 0): y = b + R clip((x − x₀)/w, 0, 1) + s max(x − x₀ − w, 0).

    On a grid of spacing h a rise narrower than h cannot be told from a jump; so the order test is the width:
    ``jump_delta_chi2`` = min χ² over w ≤ h minus the best χ² (0 when the best fit is a jump). A jump is
    excluded at 3σ when it exceeds 9 (w is one extra parameter); ``width_low``..``width_high``: the widths with
    χ² within 4 of the best (95 %). x0, width, height: the best fit; chi2: its χ²; spacing: h.
    ``x0_low``..``x0_high``: the onsets with χ² (minimised over the width) within 1 of the best (68 %);
    ``plateau`` ± ``plateau_se``: b + R, the level at the end of the rise, its error from the weighted fit at the
    best (x₀, w) (conditional on them, so a little short); ``level``, ``slope``: b and s of that fit (what
    :meth:`curve` draws).
    """

    x0: float
    width: float
    height: float
    chi2: float
    width_low: float
    width_high: float
    jump_delta_chi2: float
    spacing: float
    x0_low: float = math.nan
    x0_high: float = math.nan
    plateau: float = math.nan
    plateau_se: float = math.nan
    level: float = math.nan
    slope: float = math.nan

    @property
    def jump_excluded(self) -> bool:
        return self.jump_delta_chi2 > 9.0

    def estimates(self) -> dict[str, tuple[float, float]]:
        """What the finite-size fits read of the rise, each (value, standard error): 'onset' x₀ (half the 68 %
        interval, not below h/20, the resolution of the scan), 'log_width' ln w (a quarter of the 95 % interval
        of ln w: the width's error is close to proportional to it) and 'plateau' b + R."""
        return {"onset": (self.x0, max(0.5 * (self.x0_high - self.x0_low), self.spacing / 20)),
                "log_width": (math.log(self.width), 0.25 * math.log(self.width_high / self.width_low)),
                "plateau": (self.plateau, self.plateau_se)}

    def curve(self, x) -> np.ndarray:
        """The best fit y(x) at x (n,), in y's unit."""
        x = np.asarray(x, float)
        return rise_design(x, self.x0, self.width) @ np.array([self.level, self.height, self.slope])


def weighted_fit(design: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[np.ndarray, float]:
    """Weighted least squares y ≈ design @ p: (p, χ²); design (n, k), y and se (n,)."""
    w = 1.0 / se
    a, b = design * w[:, None], y * w
    p, *_ = np.linalg.lstsq(a, b, rcond=None)
    return p, float(np.sum((a @ p - b) ** 2))


def rise_design(x: np.ndarray, x0, width) -> np.ndarray:
    """Columns (1, clip((x − x0)/width, 0, 1), max(x − x0 − width, 0)) of the rise model: (n, 3) for scalar x0 and
    width, (..., n, 3) for arrays of them (broadcast together)."""
    x0, width = np.asarray(x0, float)[..., None], np.asarray(width, float)[..., None]
    ramp = np.clip((x - x0) / width, 0.0, 1.0)
    return np.stack((np.ones_like(ramp), ramp, np.maximum(x - x0 - width, 0.0)), axis=-1)


def grid_chi2(x: np.ndarray, y: np.ndarray, se: np.ndarray, x0: np.ndarray, width: np.ndarray) -> np.ndarray:
    """χ² of the weighted least-squares rise fit at every (x0, width) of two broadcast grids, all at once: the
    normal equations with a ridge of 1e-12 × their trace (a design whose ramp misses every point is
    rank-deficient; the ridge then picks the minimum-norm solution, whose χ² is that of any other, and moves a
    well-posed one by ~1e-12 relative). x, y, se (n,); result of the grids' shape."""
    a = rise_design(x, x0, width) / se[:, None]           # (..., n, 3)
    b = y / se
    at = np.swapaxes(a, -1, -2)
    normal = at @ a
    ridge = 1e-12 * np.trace(normal, axis1=-2, axis2=-1)[..., None, None] * np.eye(3)
    p = np.linalg.solve(normal + ridge, (at @ b)[..., None])
    return np.sum(((a @ p)[..., 0] - b) ** 2, axis=-1)


def rise_fit(x, y, se, starts: int = 300, widths: int = 120) -> Rise:
    """:class:`Rise` for means y ± se (n,) at increasing, evenly spaced x (n,), n ≥ 5: x₀ scanned on ``starts``
    points across the range, the width on ``widths`` points from h/20 to the range."""
    x, y, se = (np.asarray(v, float) for v in (x, y, se))
    h = float(np.min(np.diff(x)))
    span = float(x[-1] - x[0])
    width_grid = np.geomspace(h / 20, span, widths)
    start_grid = np.linspace(x[0] - h, x[-1], starts)
    chi2 = grid_chi2(x, y, se, start_grid[None, :], width_grid[:, None])   # (widths, starts)
    k, j = np.unravel_index(np.argmin(chi2), chi2.shape)
    best, x0, w = float(chi2[k, j]), float(start_grid[j]), float(width_grid[k])
    by_width, by_start = chi2.min(axis=1), chi2.min(axis=0)
    inside, onsets = width_grid[by_width <= best + 4.0], start_grid[by_start <= best + 1.0]
    jump = float(by_width[width_grid <= h].min() - best)
    design = rise_design(x, x0, w)
    p, _ = weighted_fit(design, y, se)
    cov = np.linalg.pinv((design / se[:, None]).T @ (design / se[:, None]))
    return Rise(x0, w, float(p[1]), best, float(inside.min()), float(inside.max()), max(jump, 0.0), h,
                float(onsets.min()), float(onsets.max()), float(p[0] + p[1]),
                float(math.sqrt(max(cov[0, 0] + cov[1, 1] + 2 * cov[0, 1], 0.0))), float(p[0]), float(p[2]))


# -- hysteresis --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Loop:
    """A ramp up and down of x within one run: θ binned in x on each branch and the loop area.

    centres (K,) of the x bins; up, down (K,) the branch means (NaN where a branch has no sample); area =
    Σ (down − up) Δx over the bins both branches cover (positive: the order parameter stays higher on the way
    down, the signature of a first-order loop), in (order-parameter unit) × (x unit).
    """

    centres: np.ndarray
    up: np.ndarray
    down: np.ndarray
    area: float

    def area_from(self, low: float) -> float:
        """The area over the bins (of one width) whose centres are at or above ``low`` (both branches covered):
        the part of the loop where the order parameter can still relax, when below ``low`` a built state is
        frozen (x's unit × the order parameter's)."""
        keep = (self.centres >= low) & np.isfinite(self.up) & np.isfinite(self.down)
        widths = np.diff(self.centres).mean() if len(self.centres) > 1 else 0.0
        return float(np.sum((self.down - self.up)[keep]) * widths)


def binned_means(x: np.ndarray, y: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Mean of the finite y (n,) in each bin of x (n,) between ``edges`` (K+1,), NaN for an empty bin."""
    k = np.digitize(x, edges) - 1
    inside = (k >= 0) & (k < len(edges) - 1) & np.isfinite(y)
    total = np.bincount(k[inside], y[inside], len(edges) - 1)
    count = np.bincount(k[inside], minlength=len(edges) - 1)
    with np.errstate(invalid="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def hysteresis_loop(x, y, turn: int, edges) -> Loop:
    """:class:`Loop` of a run whose control x (n,) rises up to sample ``turn`` and falls after it; y (n,)."""
    x, y, edges = (np.asarray(v, float) for v in (x, y, edges))
    up, down = binned_means(x[:turn + 1], y[:turn + 1], edges), binned_means(x[turn:], y[turn:], edges)
    both = np.isfinite(up) & np.isfinite(down)
    area = float(np.sum((down - up)[both] * np.diff(edges)[both]))
    return Loop(0.5 * (edges[1:] + edges[:-1]), up, down, area)


MIN_RATES, MIN_RATE_SPAN, MIN_RAMP_SEEDS = 3, 4.0, 8  # what a loop extrapolation needs (see loop_trend)


@dataclass(frozen=True)
class LoopTrend:
    """The loop area against the ramp rate, area = a0 + b · rate^power, least squares over every seed's loop.

    a0 ± se (dof = seeds − 2): the area left as the rate goes to 0 (0 for the lag of a continuous transition, the
    coexistence loop of a first-order one), in the area's unit; slope b per rate^power; rates (R,) and seeds per
    rate (R,).
    """

    a0: float
    se: float
    dof: float
    slope: float
    power: float
    rates: tuple[float, ...]
    seeds: tuple[int, ...]


def loop_trend(areas: dict, power: float = 1.0) -> LoopTrend:
    """:class:`LoopTrend` of {ramp rate (x per unit of travel): per-seed loop areas}. Needs MIN_RATES rates, the
    fastest at least MIN_RATE_SPAN times the slowest and MIN_RAMP_SEEDS seeds each (ValueError otherwise): two
    rates or a narrow span cannot tell an intercept from a curvature. ``power`` 1: a lag proportional to the rate
    (a slow ramp); a lag of a continuous transition grows more slowly (rate^κ, κ < 1, near a critical point),
    which a linear fit extrapolates to a negative a0, so power 1 does not invent a persisting loop. The scatter
    is pooled over the rates (one residual variance)."""
    rates = sorted(r for r in areas)
    counts = [sum(math.isfinite(a) for a in areas[r]) for r in rates]
    if len(rates) < MIN_RATES or rates[0] <= 0 or rates[-1] < MIN_RATE_SPAN * rates[0] or min(counts) < MIN_RAMP_SEEDS:
        raise ValueError(f"a loop extrapolation needs {MIN_RATES} rates spanning a factor {MIN_RATE_SPAN:g} with "
                         f"{MIN_RAMP_SEEDS} seeds each (got rates {rates}, seeds {counts})")
    x = np.concatenate([np.full(c, r ** power) for r, c in zip(rates, counts)])
    y = np.concatenate([np.asarray(areas[r], float)[np.isfinite(areas[r])] for r in rates])
    design = np.column_stack((np.ones_like(x), x))
    p, *_ = np.linalg.lstsq(design, y, rcond=None)
    dof = len(y) - 2
    s2 = float(np.sum((y - design @ p) ** 2)) / dof
    cov = s2 * np.linalg.inv(design.T @ design)
    return LoopTrend(float(p[0]), float(math.sqrt(cov[0, 0])), float(dof), float(p[1]), power, tuple(rates),
                     tuple(counts))


# -- finite size -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SizeFit:
    """One quantity q of the rise against the box width W: q = c + d · g(W), weighted by q's errors (known, so
    normal quantiles), g = 1/W for the onset and the plateau (c: the wide-box limit), g = ln W for ln w (d: the
    exponent λ of w ∝ W^λ; a sharp transition in the limit has λ < 0). Values at each W: (W,), errors (W,);
    c, d with their errors; chi2 of the fit (W − 2 dof; 0 with two widths)."""

    name: str
    widths: tuple[float, ...]
    values: tuple[float, ...]
    errors: tuple[float, ...]
    intercept: float
    intercept_se: float
    slope: float
    slope_se: float
    chi2: float


SIZE_AXES = {"onset": lambda w: 1.0 / w, "log_width": np.log, "plateau": lambda w: 1.0 / w}


def size_fits(rises: dict) -> dict[str, SizeFit]:
    """{'onset' | 'log_width' | 'plateau': :class:`SizeFit`} from {box width W (cm): :class:`Rise` of that box's
    sweep} (:meth:`Rise.estimates`); needs two widths or more with finite errors (ValueError otherwise)."""
    ws = sorted(rises)
    if len(ws) < 2:
        raise ValueError(f"a finite-size fit needs at least 2 box widths (got {len(ws)})")
    out = {}
    for name, axis in SIZE_AXES.items():
        value, error = (np.array([rises[w].estimates()[name][i] for w in ws]) for i in (0, 1))
        if not (np.all(np.isfinite(error)) and np.all(error > 0)):
            raise ValueError(f"the {name} of a box's rise has no finite error")
        design = np.column_stack((np.ones(len(ws)), axis(np.array(ws, float)))) / error[:, None]
        p, *_ = np.linalg.lstsq(design, value / error, rcond=None)
        cov = np.linalg.inv(design.T @ design)
        out[name] = SizeFit(name, tuple(ws), tuple(value), tuple(error), float(p[0]), float(math.sqrt(cov[0, 0])),
                            float(p[1]), float(math.sqrt(cov[1, 1])), float(np.sum((design @ p - value / error) ** 2)))
    return out


# -- relaxation --------------------------------------------------------------------------------------------
def build_up_time(t, theta, plateau: float, smooth: int = 1) -> float:
    """Time (t's unit) at which θ, averaged over ``smooth`` consecutive samples, first reaches (1 − 1/e) of
    ``plateau`` (> 0), starting from the first sample; NaN when it never does or the plateau is not positive.
    t, theta (n,)."""
    t, theta = np.asarray(t, float), np.asarray(theta, float)
    if not plateau > 0 or len(theta) < smooth:
        return math.nan
    kernel = np.ones(smooth) / smooth
    level = np.convolve(theta, kernel, mode="valid")
    hit = np.flatnonzero(level >= (1 - math.exp(-1)) * plateau)
    return float(t[hit[0] + smooth - 1]) if len(hit) else math.nan
