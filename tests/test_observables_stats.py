"""Time and seed averages (compare.observables.stats) on series with known statistics."""
import math

import numpy as np
import pytest

from compare.observables import diagnostics, stats


def ar1(phi, n, seed, sigma=1.0):
    """Stationary AR(1) series x_k = φ x_{k-1} + e_k, e ~ N(0, σ²); var(mean) → σ² / ((1−φ)² n)."""
    rng = np.random.default_rng(seed)
    e = rng.normal(0.0, sigma, n)
    x = np.empty(n)
    x[0] = e[0] / math.sqrt(1 - phi**2)
    for k in range(1, n):
        x[k] = phi * x[k - 1] + e[k]
    return x


@pytest.mark.parametrize("phi,seed", [(0.9, 1), (0.5, 2)])
def test_block_se_of_ar1_matches_theory(phi, seed):
    n = 2**16
    x = ar1(phi, n, seed)
    est = stats.time_average(np.arange(n), x)
    theory = 1.0 / ((1 - phi) * math.sqrt(n))
    assert est.se == pytest.approx(theory, rel=0.2)
    assert est.reliable and est.n >= 8
    assert abs(est.mean) < 4 * theory
    # the naive error is far too small: blocking must have done something
    assert x.std() / math.sqrt(n) < 0.7 * est.se


def test_block_se_of_white_noise_is_naive_se():
    x = np.random.default_rng(5).normal(3.0, 2.0, 20000)
    est = stats.time_average(np.arange(len(x)), x)
    assert est.se == pytest.approx(2.0 / math.sqrt(len(x)), rel=0.1)
    assert est.mean == pytest.approx(3.0, abs=4 * est.se)


def test_integrated_autocorr_time_of_ar1():
    phi = 0.9
    x = ar1(phi, 2**16, 7)
    assert stats.integrated_autocorr_time(x) == pytest.approx((1 + phi) / (2 * (1 - phi)), rel=0.2)
    white = np.random.default_rng(8).normal(size=10000)
    assert stats.integrated_autocorr_time(white) == pytest.approx(0.5, abs=0.1)


def test_time_average_window_excludes_transient_and_reports_it():
    t = np.arange(10000) * 100.0  # steps
    x = np.random.default_rng(9).normal(1.0, 0.1, len(t))
    x[t < 200000] = 1000.0  # transient
    est = stats.time_average(t, x, start=200000)
    assert est.mean == pytest.approx(1.0, abs=0.01)
    assert est.window == (200000.0, float(t[-1]))
    est2 = stats.time_average(t, x, start=200000, end=500000)
    assert est2.window == (200000.0, 500000.0)


def test_time_average_drops_nan_samples():
    x = np.random.default_rng(1).normal(2.0, 0.1, 4000)
    x[::7] = np.nan
    est = stats.time_average(np.arange(4000), x)
    assert math.isfinite(est.mean) and math.isfinite(est.se)
    assert est.mean == pytest.approx(np.nanmean(x))


def test_series_shorter_than_its_correlation_is_flagged_unreliable():
    walk = np.cumsum(np.random.default_rng(4).normal(size=4096))
    assert not stats.time_average(np.arange(4096), walk).reliable
    slow = ar1(0.999, 4096, 3)  # τ_int ≈ 1000 samples: a few independent samples only
    assert not stats.time_average(np.arange(4096), slow).reliable
    assert stats.time_average(np.arange(4096), ar1(0.9, 4096, 3)).reliable


def test_time_average_uses_steps_after_transient():
    step = np.arange(0, 1_000_000, 100)
    theta = np.where(step < 150_000, 0.0, 20.0) + np.random.default_rng(2).normal(0, 1, len(step))
    est = stats.time_average(step, theta, 150_000)
    assert est.mean == pytest.approx(20.0, abs=0.1)
    assert est.window[0] == 150_000


def test_seed_mean_uses_seed_spread():
    est = stats.seed_mean([1.0, 2.0, 3.0, 6.0])
    assert est.mean == pytest.approx(3.0)
    assert est.se == pytest.approx(np.std([1, 2, 3, 6], ddof=1) / 2.0)
    assert est.n == 4
    per_seed = [stats.Estimate(m, 0.001, 10, (0.0, 1.0)) for m in (10.0, 14.0)]
    est2 = stats.seed_mean(per_seed)
    assert est2.se == pytest.approx(2.0)  # spread, not the tiny per-run errors
    assert est2.window == (0.0, 1.0)
    assert math.isnan(stats.seed_mean([5.0]).se)


def test_chi2_quantile_close_to_tabulated():
    for dof, q in [(1, 6.635), (5, 15.086), (10, 23.209), (16, 32.000)]:
        assert stats.chi2_quantile_99(dof) == pytest.approx(q, rel=0.01)


# -- operating characteristics: blocked errors that are accepted, and the drift test ----------------------------
def ar1_unit(rng, n, tau):
    """An AR(1) series (n,) of unit variance with integrated autocorrelation time ``tau`` samples."""
    from scipy.signal import lfilter
    phi = (2 * tau - 1) / (2 * tau + 1)
    eps = rng.normal(0.0, np.sqrt(1 - phi * phi), n)
    eps[0] = rng.normal()
    return lfilter([1.0], [1.0, -phi], eps), phi


def exact_var_of_mean(phi: float, n: int) -> float:
    k = np.arange(1, n)
    return float((1 + 2 * np.sum((1 - k / n) * phi ** k)) / n)


def accepted_errors(rng, tau, span, trials, blocked=stats.blocked_se):
    """(fraction accepted, mean se²/true var among the accepted, coverage of their 95 % t-intervals)."""
    n = int(span * tau)
    ratios, covered = [], 0
    for _ in range(trials):
        x, phi = ar1_unit(rng, n, tau)
        se, n_blocks, reliable = blocked(x)
        if reliable:
            ratios.append(se ** 2 / exact_var_of_mean(phi, n))
            covered += abs(x.mean()) <= stats.t_quantile(0.975, n_blocks - 1) * se
    return len(ratios) / trials, float(np.mean(ratios)) if ratios else float("nan"), covered / max(len(ratios), 1)


def former_blocked_se(x, min_blocks=8):
    """The rule this replaced: the chosen level's error, reliable from 50 τ̂ on."""
    levels = stats.blocking_levels(x)
    ses = [np.sqrt(v / (n - 1)) for n, v, _ in levels]
    tau = stats.integrated_autocorr_time(x)
    j = stats.chosen_level(levels)
    if j is None:
        return float("nan"), 0, False
    j = max(j, min(len(levels) - 1, int(np.ceil(np.log2(max(stats.TAU_BLOCKS * tau, 1.0))))))
    return ses[j], levels[j][0], levels[j][0] >= min_blocks and len(x) >= 50 * tau


@pytest.mark.parametrize("tau", [2.0, 5.0, 20.0])
def test_accepted_blocked_errors_are_unbiased(tau):
    """AR(1) series of 100–3000 τ, 400 each: from 300 τ on most are accepted, their se² average 0.85–1.15× the
    exact variance of the mean and their 95 % t-intervals cover 91–98 %; at 100 τ few are accepted. (se² of 8–16
    blocks scatters by ~50 % a series: 400 trials bound the mean ratio to ~±4 %.)"""
    rng = np.random.default_rng(int(tau))
    for span in (100, 300, 800, 3000):
        accepted, ratio, coverage = accepted_errors(rng, tau, span, 400)
        if span >= 300:
            assert accepted > 0.5 and 0.85 <= ratio <= 1.15 and 0.91 <= coverage <= 0.98, (span, accepted, ratio)
        else:
            assert accepted < 0.1, (span, accepted)


def test_the_coverage_check_catches_the_former_reliability_gate():
    """At 100 τ the former gate accepted ~15 % of the series, the underestimates: se² ≈ 0.5× the truth."""
    accepted, ratio, _ = accepted_errors(np.random.default_rng(9), 5.0, 100, 400, former_blocked_se)
    assert accepted > 0.05 and ratio < 0.9


DRIFT_CONFIGS = [(tau, span) for tau in (2.0, 10.0, 50.0) for span in (100, 300, 1000)]
DRIFT_TRIALS = 500  # per configuration: 4500 in all


def drifting_count(rule) -> int:
    """How many of the stationary AR(1) series (every configuration, DRIFT_TRIALS each) ``rule`` calls drifting."""
    rng = np.random.default_rng(41)
    count = 0
    for tau, span in DRIFT_CONFIGS:
        n = int(span * tau)
        t = np.arange(n, dtype=float)
        for _ in range(DRIFT_TRIALS):
            count += rule(t, ar1_unit(rng, n, tau)[0])
    return count


def former_drift_rule(t, x) -> bool:
    """The rule this replaced: 8 blocks whatever τ, significant beyond 2 se."""
    blocks = np.array_split(np.arange(len(x)), 8)
    tb = np.array([t[b].mean() for b in blocks])
    xb = np.array([x[b].mean() for b in blocks])
    dt = tb - tb.mean()
    slope = np.sum(dt * (xb - xb.mean())) / np.sum(dt * dt)
    resid = xb - xb.mean() - slope * dt
    return abs(slope) > 2 * np.sqrt(np.sum(resid * resid) / 6 / np.sum(dt * dt))


def drift_bound(trials: int, rate: float) -> int:
    from scipy import stats as sps
    return int(sps.binom.ppf(0.99, trials, rate))


def test_drift_false_rate_on_stationary_series_is_the_stated_one():
    """4500 stationary AR(1) series (τ = 2, 10, 50 samples; 100, 300, 1000 τ long): "drifting" at most at
    DRIFT_ALPHA = 5 % (binomial 99 % bound); the bound fails a rule at twice the rate and the former rule."""
    from scipy import stats as sps
    trials = len(DRIFT_CONFIGS) * DRIFT_TRIALS
    bound = drift_bound(trials, diagnostics.DRIFT_ALPHA)
    assert sps.binom.cdf(bound, trials, 2 * diagnostics.DRIFT_ALPHA) < 0.01
    assert drifting_count(lambda t, x: diagnostics.drift(t, x).significant) <= bound
    assert drifting_count(former_drift_rule) > bound


def test_drift_finds_a_real_drift_and_refuses_a_short_window():
    rng = np.random.default_rng(4)
    x = ar1_unit(rng, 20000, 5.0)[0]
    t = np.arange(20000, dtype=float)
    d = diagnostics.drift(t, x + 1e-4 * t)  # 2 σ over the window
    assert d.significant and d.slope == pytest.approx(1e-4, rel=0.3) and d.n_blocks == 8
    short = diagnostics.drift(t[:200], x[:200])  # 40 τ: too short for 8 blocks of 10 τ
    assert short.n_blocks == 0 and not short.significant
