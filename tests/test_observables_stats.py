"""Time and seed averages (compare.observables.stats) on series with known statistics."""
import math

import numpy as np
import pytest

from compare.observables import stats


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


def test_combined_se_and_z_score():
    assert stats.combined_se(3.0, 4.0) == pytest.approx(5.0)
    assert np.allclose(stats.combined_se(np.array([3.0, 5.0]), np.array([4.0, 12.0])), [5.0, 13.0])
    a, b = stats.Estimate(10.0, 3.0, 5), stats.Estimate(0.0, 4.0, 5)
    assert stats.z_score(a, b) == pytest.approx(2.0)


def test_chi2_quantile_close_to_tabulated():
    for dof, q in [(1, 6.635), (5, 15.086), (10, 23.209), (16, 32.000)]:
        assert stats.chi2_quantile_99(dof) == pytest.approx(q, rel=0.01)
