"""The order rule (compare/studies/shared/order.py) and its parts on synthetic transitions of known order.

Design (the study's, compare/studies/mu_pw_transition.py): μ_pw = 0.5 … 2.0 in steps of 0.1 (16 points), 8 seeds
per point, seed spread of ⟨θ⟩ 2.3° (the fine sweep's far from the onset); at the 5 points 0.7 … 1.1 long runs
whose windows hold 12 blocks of ≥ 10 τ_θ, block means scattered by 1.5° about the run's level; ramps at
1/32, 1/8 and 1/2 per cm of travel (factor 4 apart), 12 seeds each, loop area (above the static onset) scattered
by 4 deg per seed about a0 + 24 · rate; W = 3, 6, 12 with ln w known to 0.2 per box (the fine sweep's
0.28–0.66 interval of w).

Models. *Continuous*: ⟨θ⟩ = 17° clip((μ_pw − 0.65)/0.6, 0, 1) at every seed, a0 = 0, w ∝ 1/W (ν = 1).
*Bistable* (weakly first order): a flat state (0°) and a heap state (8° at μ_pw = 0.7 rising 7.5° per unit to
17°) coexisting over 0.7 … 1.1, the heap's share rising linearly over it; a run's blocks switch state as a
two-state Markov chain with the share as its stationary weight and one switch per run on average at share ½
(or never: ``switching=False``, each run in one state); the loop keeps a0 = LOOP_FLOOR = 4 deg (10° × 0.4).

Rates: TRIALS = 150 trials per model, seeds explicit; a rate's binomial standard error is ≤ √(0.25/150) = 0.041,
0.017 at the measured 0.95 and 0.015 at 0.03 (stated at each test). The three rate tests share one simulation
(about 1.5 min on a loaded 2-core machine: one rise fit per trial dominates), hence ``slow``.
"""
import math

import numpy as np
import pytest

from compare.observables import transition as tr
from compare.studies import mu_pw_transition as study
from compare.studies.shared import order

MU = np.round(np.arange(0.5, 2.001, 0.1), 2)
SEEDS, SPREAD = 8, 2.3
LONG = (MU >= 0.65) & (MU <= 1.15)           # points with long runs (0.7 … 1.1)
BLOCKS, BLOCK_SPREAD = 12, 1.5
RATES, RAMP_SEEDS, AREA_SPREAD, LAG = (1 / 32, 1 / 8, 1 / 2), 12, 4.0, 24.0
WIDTHS, LOG_WIDTH_SE = (3.0, 6.0, 12.0), 0.2
TRIALS = 150


def continuous_levels(rng):
    """Seeds' states (16, 8, BLOCKS): the continuous model's ⟨θ⟩ everywhere."""
    theta = 17.0 * np.clip((MU - 0.65) / 0.6, 0.0, 1.0)
    return np.broadcast_to(theta[:, None, None], (len(MU), SEEDS, BLOCKS))


def heap_share(mu):
    return np.clip((mu - 0.7) / 0.4, 0.0, 1.0)


def bistable_levels(rng, switching=True):
    """Seeds' states (16, 8, BLOCKS): flat (0°) or heap, per block a two-state Markov chain (stationary share q,
    switching rate 1/BLOCKS at q = ½) when ``switching``, else one state per run."""
    q = heap_share(MU)[:, None]
    heap = np.minimum(8.0 + 7.5 * (MU - 0.7), 17.0)[:, None, None]
    state = rng.random((len(MU), SEEDS)) < q
    states = [state]
    for _ in range(BLOCKS - 1):
        if switching:
            u = rng.random(state.shape)
            state = np.where(state, u >= 2 * (1 - q) / BLOCKS, u < 2 * q / BLOCKS)
        states.append(state)
    return np.where(np.stack(states, axis=2), heap, 0.0)


def sweep(rng, levels):
    """(per-point run values (16, 8), block means (16, 8, BLOCKS)) of one trial."""
    blocks = levels + rng.normal(0, SPREAD, levels.shape[:2])[:, :, None] + rng.normal(0, BLOCK_SPREAD, levels.shape)
    return blocks.mean(axis=2), blocks


def bistability_p(blocks):
    """{μ_pw: p} of a trial: block means at the long points, run means elsewhere."""
    return {float(m): tr.bistability(list(b) if LONG[k] else [[v] for v in b.mean(axis=1)]).p_value
            for k, (m, b) in enumerate(zip(MU, blocks))}


def rise_of(values):
    return tr.rise_fit(MU, values.mean(axis=1), values.std(axis=1, ddof=1) / math.sqrt(SEEDS))


def loop_areas(rng, a0, rates=RATES, seeds=RAMP_SEEDS):
    return {r: a0 + LAG * r + rng.normal(0, AREA_SPREAD, seeds) for r in rates}


def size_rises(rng, width_at_3):
    """{W: Rise} whose widths scatter by LOG_WIDTH_SE in ln w about width_at_3 · 3/W (onset and plateau with
    errors of their own: the finite-size fit needs them)."""
    out = {}
    for w in WIDTHS:
        width = width_at_3 * 3.0 / w * math.exp(rng.normal(0, LOG_WIDTH_SE))
        out[w] = tr.Rise(0.65, width, 17.0, 0.0, width * math.exp(-2 * LOG_WIDTH_SE),
                         width * math.exp(2 * LOG_WIDTH_SE), 20.0, 0.1, 0.6, 0.7, 17.0, 0.5)
    return out


def new_answer(rng, model):
    levels = continuous_levels(rng) if model == "continuous" else bistable_levels(rng, model == "bistable")
    values, blocks = sweep(rng, levels)
    a0 = 0.0 if model == "continuous" else order.LOOP_FLOOR
    trend = tr.loop_trend(loop_areas(rng, a0))
    return order.order_answer(rise_of(values), bistability_p(blocks), trend,
                              tr.size_fits(size_rises(rng, 0.6 if model == "continuous" else 0.4)))


@pytest.fixture(scope="module")
def answers():
    """{model: [OrderAnswer per trial]}; trial t of model m draws from default_rng((model index, t))."""
    models = ("continuous", "bistable", "bistable-frozen")
    return {m: [new_answer(np.random.default_rng((i, t)), m) for t in range(TRIALS)] for i, m in enumerate(models)}


def rate(items, word):
    return sum(a.word == word for a in items) / len(items)


@pytest.mark.slow
def test_a_continuous_transition_is_called_continuous(answers):
    # measured 0.95 (143 of 150, binomial se 0.017: the bound 0.8 is 8 se below); first order measured 0.033
    # (5 of 150, se 0.015, all from a false persisting loop), bounded by design at 1 % (Holm) + 2.5 % (the loop)
    assert rate(answers["continuous"], order.CONTINUOUS) >= 0.8
    assert rate(answers["continuous"], order.FIRST) <= 0.05


@pytest.mark.slow
def test_a_bistable_transition_is_called_first_order(answers):
    # switching runs: measured 1.00 (150 of 150; 142 with a bistable point); "continuous" measured 0: it needs the
    # loop shown below the model's own a0 (≤ 2.5 % by design)
    assert rate(answers["bistable"], order.FIRST) >= 0.8
    assert rate(answers["bistable"], order.CONTINUOUS) <= 0.05


@pytest.mark.slow
def test_frozen_bistable_runs_leave_the_loop_to_decide(answers):
    # no run switches state within its window: the across-run term alone finds a bistable point in 5 of 150,
    # the loop (a0 = 4 ± 1.0) carries "first order": measured 0.98 (147 of 150, se 0.011); "continuous" 0,
    # ≤ 2.5 % by design
    assert rate(answers["bistable-frozen"], order.FIRST) >= 0.8
    assert rate(answers["bistable-frozen"], order.CONTINUOUS) <= 0.05


def former_bimodal(values):
    """The former rule's bimodal flags (T, 16) of seed values (T, 16, 8), as ``transition.bimodality(v, 0,
    BIMODAL_DRAWS).bimodal`` computes them, all at once: its null draws are ``default_rng(0).normal(mean, sd)``,
    i.e. mean + sd × the same standard normals for every sample, and the mixture statistic is free of the mean
    and the scale, so one null table serves every point (checked against the function on one point)."""
    x = values.reshape(-1, SEEDS)
    loglik, m1, m2, w, sigma = tr.two_gaussians(x)
    stat = np.maximum(2.0 * (loglik - tr.gaussian_logliks(x)), 0.0)
    z = np.random.default_rng(0).normal(0.0, 1.0, (study.BIMODAL_DRAWS, SEEDS))
    null = 2.0 * (tr.two_gaussians(z)[0] - tr.gaussian_logliks(z))
    p = (1 + np.sum(null[None, :] >= stat[:, None] - 1e-9, axis=1)) / (study.BIMODAL_DRAWS + 1)
    direct = tr.bimodality(x[0], 0, study.BIMODAL_DRAWS)
    assert direct.p_value == pytest.approx(p[0]) and direct.statistic == pytest.approx(stat[0], rel=1e-6)
    flags = (p < 0.05) & (np.abs(m1 - m2) / sigma > 2.0) & (np.minimum(w, 1 - w) >= tr.MIN_SHARE)
    return flags.reshape(values.shape[:2])


def former_words(model, trials):
    """The study's former rule (``former_answer``, as the study called it) at the former design (two ramps, 1/8
    and 1/4 per cm, 4 seeds each) on ``trials`` trials of a model; trial t draws from default_rng((7, t))."""
    runs = []
    for t in range(trials):
        rng = np.random.default_rng((7, t))
        levels = continuous_levels(rng) if model == "continuous" else bistable_levels(rng)
        values, _ = sweep(rng, levels)
        a0 = 0.0 if model == "continuous" else order.LOOP_FLOOR
        areas = {f"ramp={r}/cm": study.over_seeds(list(a)) for r, a in
                 zip(("0.125", "0.25"), loop_areas(rng, a0, (0.125, 0.25), 4).values())}
        runs.append((values, study.loop_call(areas)))
    flags = former_bimodal(np.stack([v for v, _ in runs]))
    return [study.former_answer(rise_of(v), [m for m, f in zip(MU, fl) if f], loop)
            for (v, loop), fl in zip(runs, flags)]


@pytest.mark.slow
def test_the_former_rule_fails_the_rates():
    # 40 trials per model. Measured: P(continuous | continuous) = 0.35 (14 of 40: false bimodal points, 5 %
    # per point over 16), P(first order | bistable) = 0.58 (23 of 40: only where the rise happens to look like
    # a jump); were either ≥ 0.8, 40 trials would show 25 or fewer with probability 0.006 (binomial), so the
    # former rule fails the rates the new one passes for a reason, not by the noise of the trials
    continuous, bistable = former_words("continuous", 40), former_words("bistable", 40)
    assert sum(w.startswith("**continuous**") for w in continuous) < 26
    assert sum(w.startswith("**first order**") for w in bistable) < 26


def test_the_bistability_test_holds_its_level_and_finds_two_states():
    # one Gaussian state: p uniform, so at 5 % about 5 % of 400 tests (binomial se 1.1 %) reject: at most 9 %;
    # two states 4σ apart split 4:4 in 8 runs of 12 blocks, runs switching: found at 1 % in ≥ 95 of 100
    rng = np.random.default_rng(5)
    null = [tr.bistability(rng.normal(3.0, 2.0, (8, 12))).p_value for _ in range(400)]
    assert np.mean(np.array(null) <= 0.05) <= 0.09
    found = 0
    for _ in range(100):
        state = np.sort(rng.random((8, 12)), axis=1) < 0.5
        found += tr.bistability(np.where(state, 0.0, 6.0) + rng.normal(0, 1.5, (8, 12))).p_value <= 0.01
    assert found >= 95


def test_holm_keeps_false_flags_across_sixteen_points_at_one_percent():
    # 16 one-state points (8 run means each): P(any flag) ≤ 1 % by Holm; of 300 sweeps ≤ 3 % flagged (the
    # binomial upper 99.9 % point at 1 %); the uncorrected 5 % rule flags far more (1 − 0.95^16 = 56 %)
    rng = np.random.default_rng(8)
    flagged = uncorrected = 0
    for _ in range(300):
        ps = {k: tr.bistability([[v] for v in rng.normal(0, SPREAD, SEEDS)]).p_value for k in range(16)}
        flagged += bool(order.bistable_points(ps))
        uncorrected += min(ps.values()) <= 0.05
    assert flagged / 300 <= 0.03
    assert uncorrected / 300 >= 0.3


def test_block_means_are_about_ten_correlation_times_long():
    # AR(1) with φ = 0.9: τ_int = 9.5 samples, so blocks of ≥ 95; their lag-one correlation is then small
    # (exactly φ^L-ish terms: ≤ 0.1 expected, 0.25 allowed for the noise of ~100 blocks: 2.5 se)
    rng = np.random.default_rng(2)
    x = np.zeros(20000)
    for i in range(1, len(x)):
        x[i] = 0.9 * x[i - 1] + rng.normal()
    b = tr.block_means(x)
    assert 20000 // len(b) >= 80
    d = b - b.mean()
    assert abs(d[:-1] @ d[1:] / (d @ d)) < 0.25
    assert len(tr.block_means(x[:300])) == 0  # 3 blocks of ~95: too few to read states within a run


def test_split_statistic_is_the_best_split():
    # two clusters {0, 0.1, 0.2} and {5, 5.1}: the best split is between them; n ln(S / S_within)
    x = np.array([5.0, 0.0, 0.1, 5.1, 0.2])
    d = x - x.mean()
    low, high = np.array([0.0, 0.1, 0.2]), np.array([5.0, 5.1])
    within = np.sum((low - low.mean()) ** 2) + np.sum((high - high.mean()) ** 2)
    assert tr.split_statistic(x)[0] == pytest.approx(5 * math.log(d @ d / within))


def test_the_loop_extrapolation_tells_a_lag_from_a_persisting_loop():
    rng = np.random.default_rng(4)
    lag = tr.loop_trend(loop_areas(rng, 0.0, seeds=40))
    assert abs(lag.a0) < 3 * lag.se and lag.slope == pytest.approx(LAG, abs=4 * lag.se / 0.2)
    assert order.loop_reading(lag) == "vanishes"
    assert order.loop_reading(tr.loop_trend(loop_areas(rng, 8.0, seeds=40))) == "persists"
    with pytest.raises(ValueError, match="3 rates spanning a factor 4"):
        tr.loop_trend(loop_areas(rng, 0.0, (0.125, 0.25)))   # the former design: two rates
    with pytest.raises(ValueError, match="8 seeds each"):
        tr.loop_trend(loop_areas(rng, 0.0, seeds=4))   # the former design: 4 seeds


def test_the_finite_size_reading():
    rng = np.random.default_rng(6)
    sharp = tr.size_fits(size_rises(rng, 0.6))
    assert sharp["log_width"].slope == pytest.approx(-1.0, abs=3 * sharp["log_width"].slope_se)
    assert order.size_reading(sharp) == "sharpens"
    same = {w: r for w, r in size_rises(np.random.default_rng(0), 0.6).items()}
    constant = tr.size_fits({w: tr.Rise(0.65, 0.5, 17, 0, 0.5 * math.exp(-0.1), 0.5 * math.exp(0.1), 20, 0.1,
                                        0.6, 0.7, 17, 0.5) for w in same})
    assert order.size_reading(constant) == "keeps its width"
    assert constant["onset"].intercept == pytest.approx(0.65)
    with pytest.raises(ValueError, match="at least 2 box widths"):
        tr.size_fits({3.0: same[3.0]})


def test_a_crossover_is_called_a_crossover():
    rise = tr.Rise(0.65, 0.5, 17, 0, 0.4, 0.6, 20, 0.1, 0.6, 0.7, 17, 0.5)
    constant = tr.size_fits({w: rise for w in WIDTHS})
    trend = tr.loop_trend(loop_areas(np.random.default_rng(1), 0.0))
    assert order.order_answer(rise, {}, trend, constant).word == order.CROSSOVER
    assert order.order_answer(rise, {}, None, None).word == order.UNDETERMINED
