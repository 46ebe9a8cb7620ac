"""Pure helpers of the studies beyond the paper: jammed/moving episodes, block means, the heaping map's labels."""
import numpy as np
import pytest

from compare.observables.transition import binned_means
from compare.studies.shear_drift import episodes
from compare.studies.vibrated_map import parse


def test_episodes_are_the_run_lengths_of_each_state():
    jammed = np.array([1, 1, 0, 0, 0, 1, 0, 1, 1, 1], bool)
    j, m = episodes(jammed)
    assert j.tolist() == [2, 1, 3] and m.tolist() == [3, 1]
    assert sum(j) + sum(m) == len(jammed)
    j, m = episodes(np.zeros(4, bool))
    assert j.tolist() == [] and m.tolist() == [4]


def test_block_means_skip_empty_blocks_and_nan_values():
    x = np.array([0.1, 0.2, 0.6, 2.5, 2.6])
    v = np.array([1.0, 3.0, np.nan, 5.0, 7.0])
    out = binned_means(x, v, np.array([0.0, 1.0, 2.0, 3.0]))
    assert out[0] == 2.0 and np.isnan(out[1]) and out[2] == 6.0


def test_map_labels_give_gamma_and_frequency():
    assert parse("Gamma=3,f=20") == (3.0, 20.0)


def fake_sweep(rng, mus, box_width, blocks=0, width=0.6):
    """{μ_pw: [run observables]} of a synthetic sweep: 8 seeds of a ramp of ⟨θ⟩ (17° over ``width`` from 0.65)
    with 2.3° seed spread, and ``blocks`` block means per run (1.5° about the run's level)."""
    from compare.observables.stats import Estimate
    out = {}
    for mu in mus:
        level = 17.0 * min(max((mu - 0.65) / width, 0.0), 1.0) + rng.normal(0, 2.3, 8)
        out[mu] = [{"theta": Estimate(float(v), 0.5, 10), "box_width": box_width,
                    "blocks": v + rng.normal(0, 1.5, blocks)} for v in level]
    return out


def test_the_study_answers_undetermined_on_its_present_design_and_decides_on_the_full_one():
    from compare.observables.transition import Loop
    from compare.studies import mu_pw_transition as st
    from compare.studies.shared import order
    rng = np.random.default_rng(1)
    mus = [round(m, 2) for m in np.arange(0.5, 2.001, 0.1)]
    fine, wide = fake_sweep(rng, mus, 3.0), fake_sweep(rng, [0.7, 1.0, 1.5], 6.0)
    centres = st.LOOP_EDGES[:-1] + 0.05

    def loops(rates, seeds):
        # a lag: the falling branch 24·rate/1.25 above the rising one over the 1.25 of μ_pw above the onset
        return {f"ramp={r:g}/cm": [Loop(centres, np.zeros(len(centres)),
                                        np.where(centres >= st.STATIC_ONSET, 24 * r / 1.25 + rng.normal(0, 3), 15.0),
                                        0.0) for _ in range(seeds)] for r in rates}

    now = loops((0.125, 0.25), 4)
    trend, why = st.loop_trend_of(now)
    fits, no_fits = st.size_fits_of({st.box_width(d): st.rise_of(d) for d in (fine, wide) if st.rise_of(d)})
    assert trend is None and "3 rates" in why and fits is None and "2 box widths" in no_fits
    got = order.order_answer(st.rise_of(fine), {m: b.p_value for m, b in st.bistability_of(fine).items()}, trend, fits)
    assert got.word == order.UNDETERMINED
    assert "undetermined" in st.answer_text(got, 16, trend, why) and "none (a loop extrapolation" in \
        st.answer_text(got, 16, trend, why)
    # the full design: long runs near the onset, three ramps of 12 seeds, three boxes
    full = {**fine, **fake_sweep(rng, [0.7, 0.8, 0.9, 1.0, 1.1], 3.0, blocks=12)}
    trend, _ = st.loop_trend_of(loops((1 / 32, 1 / 8, 1 / 2), 12))
    assert trend.a0 == pytest.approx(0.0, abs=3 * trend.se)  # the frozen 15° below the onset is left out
    # wider boxes: the rise narrows as 3/W, each sampled by 16 points in steps of a fifth of its width
    narrow = {w: fake_sweep(rng, [round(m, 3) for m in 0.65 + (np.arange(16) - 4) * 0.6 * 3 / w / 5], w,
                            width=0.6 * 3 / w) for w in (6.0, 12.0)}
    fits, _ = st.size_fits_of({3.0: st.rise_of(full), **{w: st.rise_of(d) for w, d in narrow.items()}})
    assert fits["log_width"].slope == pytest.approx(-1.0, abs=3 * fits["log_width"].slope_se)
    bistable = st.bistability_of(full)
    assert all(len(b.sizes) == 9 for m, b in bistable.items() if 0.65 < m < 1.15)
    assert "Finite-size fits" in st.size_text(fits, "")
