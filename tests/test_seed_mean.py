"""The one seed mean (compare.observables.stats.seed_mean) with the options its three callers use, and the one
per-run vibration summary (compare.observables.summary.vibration_cycles) that every caller reads."""
import math

import numpy as np
import pytest

from compare.crossval import comparison
from compare.observables import phase, stats, summary
from compare.studies.shared.common import over_seeds


def estimates(means, ses, window=(0.0, 1.0)):
    return [stats.Estimate(m, s, 10, window) for m, s in zip(means, ses)]


def test_spread_alone_with_k_minus_one_degrees_of_freedom():
    est = stats.seed_mean(estimates([10.0, 14.0, 12.0], [0.01, 0.01, 0.01]))
    assert est.mean == pytest.approx(12.0) and est.se == pytest.approx(2.0 / math.sqrt(3))
    assert est.n == 3 and est.dof == 2 and est.degrees == 2.0 and est.reliable and est.window == (0.0, 1.0)
    assert stats.seed_mean(estimates([1.0, 2.0], [0.1, 0.1], None) + estimates([3.0], [0.1])).window is None


def test_one_seed_has_no_spread_unless_it_keeps_its_own_error():
    one = estimates([5.0], [0.3])
    plain = stats.seed_mean(one)
    assert plain.mean == 5.0 and math.isnan(plain.se) and plain.n == 1 and not plain.reliable
    assert stats.seed_mean(one, keep_single=True) is one[0]
    kept = stats.seed_mean([5.0], keep_single=True)
    assert kept.mean == 5.0 and math.isnan(kept.se) and kept.n == 1
    empty = stats.seed_mean([])
    assert empty.n == 0 and math.isnan(empty.mean) and not empty.reliable


def test_missing_seeds_are_left_out_only_when_asked():
    values = [None, math.nan, 3.0, stats.Estimate(5.0, 0.2, 4)]
    est = stats.seed_mean(values, skip_missing=True)
    assert est.mean == 4.0 and est.n == 2
    assert math.isnan(stats.seed_mean([math.nan, 1.0]).mean)
    assert over_seeds([None, math.nan]) is None
    assert over_seeds([None, 7.0]).mean == 7.0


def test_own_errors_floor_the_spread():
    close = estimates([10.0, 10.001], [1.0, 1.0])
    assert stats.seed_mean(close).se == pytest.approx(0.0005)
    floored = stats.seed_mean(close, own_floor=True)
    assert floored.se == pytest.approx(math.sqrt(2.0) / 2) == stats.own_se(close)
    far = estimates([0.0, 10.0], [0.1, 0.1])
    assert stats.seed_mean(far, own_floor=True).se == pytest.approx(5.0)  # the spread when it is larger
    unknown = estimates([10.0, 10.001], [1.0, math.nan])
    assert stats.seed_mean(unknown, own_floor=True).se == pytest.approx(0.5)  # the unknown error floors nothing
    assert math.isnan(stats.own_se(unknown)) and stats.own_se(unknown, skip_unknown=True) == pytest.approx(0.5)
    assert math.isnan(stats.own_se([]))


def test_profiles_are_combined_bin_by_bin():
    means = [np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.0, 3.001])]
    ses = [np.array([0.1, 0.1, 1.0]), np.array([0.1, 0.1, math.nan])]
    est = stats.seed_mean([stats.Estimate(m, s, 5) for m, s in zip(means, ses)], own_floor=True)
    assert np.allclose(est.mean, [2.0, 2.0, 3.0005])
    assert np.allclose(est.se, [1.0, math.sqrt(0.02) / 2, 0.5])  # spread; own floor; own floor of the known one
    assert est.n == 2 and est.dof == 1


def test_a_comparison_value_is_an_estimate_and_its_set_mean_is_the_seed_mean():
    runs = [comparison.Value(m, s, 100, (0, 10), True, unit="deg", window_text="steps 0-10")
            for m, s in ((20.0, 0.5), (21.0, 0.5), (20.2, 0.5))]
    assert isinstance(runs[0], stats.Estimate)
    combined = comparison.combine(runs)
    expected = stats.seed_mean(runs, own_floor=True)
    assert (combined.mean, combined.se, combined.n, combined.dof) == (expected.mean, expected.se, 3, 2)
    assert combined.window_text == "steps 0-10, 3 seeds" and combined.per_run == [20.0, 21.0, 20.2]
    single = comparison.combine(runs[:1])
    assert (single.se, single.n, single.degrees, single.window_text) == (0.5, 100, 99.0, "steps 0-10")


def vibrated_series(cycles=6, f=20.0, dt=5e-4, seed=0):
    """Samples of a run with a vibrating plate: c(φ) and f_s(φ) with noise, a steps axis and a phase series."""
    rng = np.random.default_rng(seed)
    step = np.arange(0, int(cycles / (f * dt)) + 1)
    t = step * dt
    phi = (f * t) % 1.0
    force = np.zeros((len(t), 3, 2))
    force[:, 1, 1] = -20 - 30 * np.cos(2 * np.pi * phi) + rng.normal(0, 2, len(t))
    return {"step": step, "t": t, "phase": phi, "wall_force": force,
            "coordination": 3 + 0.2 * np.cos(2 * np.pi * phi) + rng.normal(0, 0.05, len(t))}


def test_vibration_cycles_are_the_summary_over_the_analysis_window():
    series = vibrated_series()
    scene = {"run": {"dt": 5e-4}, "walls": {"bottom": {"motion": "sine", "frequency": 20.0}},
             "observables": {"transient_steps": 150, "window_steps": 0}}
    f, first, window = summary.analysis_cycles(series, scene)
    assert (f, first) == (20.0, 2)  # step 150 = 1.5 cycles: the first complete cycle is cycle 2
    assert len(window["step"]) == len(series["step"])  # the window runs to the end
    cycles = summary.vibration_cycles(series, scene)
    direct = phase.vibration_summary(series, 20.0, n_last=None, first=2)
    for key in ("c_down_minus_up", "fs_net", "fs_cos"):
        assert cycles[key] == direct[key]
    assert list(cycles["fs_profile"].cycles) == [2, 3, 4, 5]
    assert np.array_equal(cycles["c_profile"].mean, phase.coordination_profile(series, 20.0, None, 2).mean)


def test_phase_averages_stop_where_the_window_does():
    """A window of 2 cycles after the transient: its phase averages hold cycles 2 and 3, not the run's 4 and 5."""
    series = vibrated_series()
    scene = {"run": {"dt": 5e-4}, "walls": {"bottom": {"motion": "sine", "frequency": 20.0}},
             "observables": {"transient_steps": 150, "window_steps": 250}}  # to step 400: cycles 2 and 3 complete
    cycles = summary.vibration_cycles(series, scene)
    assert list(cycles["fs_profile"].cycles) == [2, 3] and list(cycles["c_profile"].cycles) == [2, 3]
