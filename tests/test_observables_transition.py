"""The order-of-transition tests (compare/observables/transition.py) on synthetic data of known answer."""
import math

import numpy as np
import pytest

from compare.observables.transition import bimodality, build_up_time, hysteresis_loop, rise_fit

DRAWS = 99  # bootstrap draws in these tests: p in steps of 0.01


def test_bimodal_and_unimodal_samples_are_told_apart():
    # 30 samples each: two equal modes 5 sigma apart against one Gaussian. At the 5 % level a unimodal set is
    # flagged with probability <= 0.05 (lower still with the separation > 2 sigma condition): of 10 sets,
    # 3 or more flagged has binomial probability 1.2 %, so at most 2 are allowed.
    rng = np.random.default_rng(11)
    bimodal = [bimodality(np.concatenate((rng.normal(0, 1, 15), rng.normal(5, 1, 15))), s, DRAWS) for s in range(10)]
    unimodal = [bimodality(rng.normal(0, 1, 30), s, DRAWS) for s in range(10)]
    assert all(b.bimodal for b in bimodal)
    assert sum(u.bimodal for u in unimodal) <= 2
    assert all(abs(sorted(b.means)[1] - sorted(b.means)[0] - 5) < 1.5 for b in bimodal)


def test_eight_seeds_split_between_two_states_are_bimodal_and_close_values_are_not():
    # the sweep's case: 8 seeds at one mu_pw, either flat (theta ~ 0) or heaped (theta ~ 15), 1-degree noise
    rng = np.random.default_rng(3)
    split = np.concatenate((rng.normal(0.0, 1.0, 4), rng.normal(15.0, 1.0, 4)))
    assert bimodality(split, 0, DRAWS).bimodal
    assert not bimodality(rng.normal(8.0, 1.0, 8), 0, DRAWS).bimodal


def test_too_few_samples_are_refused():
    with pytest.raises(ValueError, match="at least 4"):
        bimodality([1.0, 2.0, 3.0])


MU = np.round(np.arange(1.0, 2.55, 0.1), 2)
SE = np.full(len(MU), 0.7)


def test_a_planted_jump_is_a_rise_narrower_than_the_grid():
    # a jump of 12 degrees between 1.6 and 1.7 on a slight slope: the best rise is narrower than the grid step,
    # so a jump is not excluded (the width interval reaches below h)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        theta = np.where(MU > 1.65, 12.0 + 4.0 * (MU - 1.65), 0.3) + rng.normal(0, 0.7, len(MU))
        fit = rise_fit(MU, theta, SE)
        assert not fit.jump_excluded and fit.width_low <= fit.spacing, seed
        assert 1.55 <= fit.x0 <= 1.7 and abs(fit.height - 12.0) < 3.0, seed


def test_a_rise_over_half_a_unit_excludes_a_jump_and_finds_its_width():
    # a linear rise of 15 degrees from 1.2 to 1.7 (between grid points), then a plateau: every one of 5 noise
    # draws excludes a jump at 3 sigma, and the 95 % width interval holds the planted 0.5
    for seed in range(5):
        rng = np.random.default_rng(seed)
        theta = 15.0 * np.clip((MU - 1.23) / 0.5, 0.0, 1.0) + rng.normal(0, 0.7, len(MU))
        fit = rise_fit(MU, theta, SE)
        assert fit.jump_excluded, seed
        assert fit.width_low <= 0.5 <= fit.width_high, (seed, fit)


def ramp(mu_up_at, mu_down_at, height=10.0, n=301):
    """theta along a ramp 1 -> 2.5 -> 1 that switches on at mu_up_at going up and off at mu_down_at going down."""
    up = np.linspace(1.0, 2.5, n)
    down = up[::-1]
    x = np.concatenate((up, down[1:]))
    y = np.concatenate((np.where(up >= mu_up_at, height, 0.0), np.where(down >= mu_down_at, height, 0.0)[1:]))
    return x, y, n - 1


def test_a_loop_has_the_area_between_its_branches():
    edges = np.round(np.arange(1.0, 2.51, 0.1), 2)
    x, y, turn = ramp(1.8, 1.4)
    loop = hysteresis_loop(x, y, turn, edges)
    assert loop.area == pytest.approx(10.0 * 0.4, rel=0.05)  # the branches differ by 10 over 0.4 in mu
    x, y, turn = ramp(1.6, 1.6)
    assert abs(hysteresis_loop(x, y, turn, edges).area) < 0.2  # reversible: only the bin holding the switch


def test_build_up_time_of_an_exponential_approach():
    t = np.linspace(0, 10, 1001)
    theta = 20.0 * (1 - np.exp(-t / 2.5))
    assert build_up_time(t, theta, 20.0) == pytest.approx(2.5, abs=0.02)
    assert math.isnan(build_up_time(t, theta, 0.0))
    assert math.isnan(build_up_time(t, 0.1 * theta, 20.0))


def test_the_rise_curve_is_the_fit_that_was_found():
    # the fitted curve's χ² is the fit's own, and it is flat at the level before x0 and level + height at the
    # end of the rise: the parameters a figure draws are the ones the fit chose
    rng = np.random.default_rng(4)
    theta = 2.0 + 15.0 * np.clip((MU - 1.23) / 0.5, 0.0, 1.0) + 3.0 * np.maximum(MU - 1.73, 0) \
        + rng.normal(0, 0.7, len(MU))
    fit = rise_fit(MU, theta, SE)
    assert np.sum(((fit.curve(MU) - theta) / SE) ** 2) == pytest.approx(fit.chi2, rel=1e-9)
    assert fit.curve([fit.x0 - 0.1, fit.x0])[0] == pytest.approx(fit.level)
    assert fit.curve([fit.x0 + fit.width])[0] == pytest.approx(fit.level + fit.height)
    assert abs(fit.level - 2.0) < 1.0 and abs(fit.slope - 3.0) < 3.0
