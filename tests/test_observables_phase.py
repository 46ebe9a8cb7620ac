"""Phase-resolved averages (compare.observables.phase) on constructed signals with known shapes."""
import math

import numpy as np
import pytest

from compare.observables import phase

F = 20.0       # Hz
DT = 5e-5      # s; one cycle = 1000 steps


def sampled(n_cycles, sample_every, extra=0):
    """t (T,) s and φ (T,) as a run writes them: t = step·dt, φ = f t mod 1 (plus ``extra`` samples)."""
    step = np.arange(0, n_cycles * 1000 + extra, sample_every)
    t = step * DT
    return t, (F * t) % 1.0


def series_of(t, phi, coordination=None, fs=None, decoy=1000.0):
    """A series dict; the other walls' forces and the right wall's horizontal force are decoys."""
    wall_force = np.full((len(t), 3, 2), decoy)
    if fs is not None:
        wall_force[:, 1, 1] = fs
    return {"t": t, "phase": phi, "coordination": coordination if coordination is not None else np.zeros(len(t)),
            "wall_force": wall_force}


def test_bins_and_cycles_follow_ft():
    t, phi = sampled(3, 25)
    bins, cycle = phase.bins_and_cycles(t, phi, F)
    assert np.array_equal(cycle, (np.arange(len(t)) * 25) // 1000)
    assert np.array_equal(bins, ((np.arange(len(t)) * 25) % 1000) // 50)  # 50 steps per bin


def test_phase_at_one_wraps_to_next_cycle():
    bins, cycle = phase.bins_and_cycles(np.array([0.0499999999999]), np.array([0.9999999999998]), F)
    assert bins[0] == 0 and cycle[0] == 1


def test_nan_phase_is_an_error():
    with pytest.raises(ValueError, match="vibrating"):
        phase.bins_and_cycles(np.zeros(3), np.full(3, np.nan), F)


def test_coordination_profile_recovers_shape_and_errors():
    t, phi = sampled(30, 5)  # 200 samples per cycle, 10 per bin
    rng = np.random.default_rng(11)
    sigma = 0.2
    c = 4.0 + 0.5 * np.cos(2 * np.pi * phi) + rng.normal(0, sigma, len(t))
    prof = phase.coordination_profile(series_of(t, phi, c), F, n_last=20)
    assert len(prof.cycles) == 20 and prof.cycles[-1] == 29
    assert np.allclose(prof.centres, (np.arange(20) + 0.5) / 20)
    # bin means of the noiseless signal over each bin's samples
    exact = np.array([np.mean(4.0 + 0.5 * np.cos(2 * np.pi * (k / 20 + np.arange(10) / 200))) for k in range(20)])
    assert np.all(np.abs(prof.mean - exact) < 4 * prof.se)
    assert np.allclose(prof.se, sigma / math.sqrt(10 * 20), rtol=0.4)
    contrast = phase.half_contrast(prof)
    # ⟨0.5 cos 2πφ⟩ over 0.25 < φ < 0.75 is −1/π, over the rest +1/π
    assert contrast.difference.mean == pytest.approx(-2 / math.pi, abs=4 * contrast.difference.se + 0.01)
    assert contrast.down.mean < contrast.up.mean
    assert contrast.down.mean == pytest.approx(4 - 1 / math.pi, abs=0.02)
    assert contrast.difference.n == 20 and contrast.difference.window == (10.0, 29.0)


def test_half_difference_error_uses_per_cycle_pairs():
    """A common offset per cycle moves both halves together: it widens their errors, not the difference's."""
    t, phi = sampled(20, 25)
    rng = np.random.default_rng(3)
    cycle = (np.arange(len(t)) * 25) // 1000
    offset = rng.normal(0, 0.5, 20)[cycle]
    c = 4.0 + 0.2 * (np.abs(phi - 0.5) < 0.25) * -1 + offset + rng.normal(0, 0.05, len(t))
    contrast = phase.half_contrast(phase.coordination_profile(series_of(t, phi, c), F))
    assert contrast.down.se > 0.05
    assert contrast.difference.se < 0.2 * contrast.down.se
    assert contrast.difference.mean == pytest.approx(-0.2, abs=4 * contrast.difference.se)


def test_window_of_cycles_drops_transient_and_partial_cycle():
    t, phi = sampled(30, 25, extra=500)  # half a cycle more at the end
    c = np.where(t < 10 / F, 100.0, 4.0) + 0.5 * np.cos(2 * np.pi * phi)
    prof = phase.coordination_profile(series_of(t, phi, c), F, n_last=None, first=10)
    assert prof.cycles[0] == 10 and prof.cycles[-1] == 29  # cycle 30 is incomplete
    assert phase.cycle_mean(prof).mean == pytest.approx(4.0, abs=1e-3)
    last5 = phase.coordination_profile(series_of(t, phi, c), F, n_last=5)
    assert list(last5.cycles) == [25, 26, 27, 28, 29]
    with pytest.raises(ValueError):
        phase.coordination_profile(series_of(t, phi, c), F, first=40)


@pytest.mark.parametrize("eps,net_sign", [(0.5, -1), (-0.5, 1)])
def test_shear_force_summary_signs(eps, net_sign):
    """f_s = −F0 cos 2πφ (1 + ε cos 2πφ): opposite to the plate velocity; cycle mean −F0 ε / 2."""
    t, phi = sampled(25, 25)
    rng = np.random.default_rng(5)
    f0 = 30.0
    cos = np.cos(2 * np.pi * phi)
    fs = -f0 * cos * (1 + eps * cos) + rng.normal(0, 2.0, len(t))
    series = series_of(t, phi, fs=fs)
    prof = phase.shear_force_profile(series, F)
    net = phase.cycle_mean(prof)
    assert np.sign(net.mean) == net_sign and abs(net.mean) > 4 * net.se
    assert net.mean == pytest.approx(-f0 * eps / 2, abs=4 * net.se + 0.3)
    coef, corr = phase.velocity_coupling(prof)
    assert coef.mean == pytest.approx(-f0, rel=0.05)
    assert corr < -0.9
    summary = phase.vibration_summary(series, F)
    assert summary["fs_net"].mean == net.mean and summary["fs_corr"] == corr
    assert np.array_equal(phase.shear_force(series), fs)


def test_shear_force_in_phase_with_plate_velocity_gives_positive_coupling():
    t, phi = sampled(20, 25)
    prof = phase.shear_force_profile(series_of(t, phi, fs=10 * np.cos(2 * np.pi * phi)), F)
    coef, corr = phase.velocity_coupling(prof)
    assert coef.mean > 9 and corr > 0.99
