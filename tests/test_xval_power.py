"""Verdicts with power: A/A false-alarm rates measured over many trials, detectable differences, inconclusive rows.

A/A trials compare two estimates of the *same* quantity (same mean), so every "disagree" is a false alarm. The
rule of compare.crossval.tolerances.decide promises at most the normal rate of k = 3, 2·Φ(−3) = 0.27 % per row. Each test
counts false alarms over n independent trials and asserts the count is at most the binomial 99.9 % quantile of
n trials at p = 0.27 % (deterministic seeds: the bound is the statement "a rule at 0.27 % exceeds this count in
only 0.1 % of such experiments", not a flaky threshold). The same trials run with a rule known to be wrong
(normal k with few dof; naive white-noise errors) exceed the bound, which shows each test able to fail.

Series are AR(1), x_t = φ x_{t−1} + σ sqrt(1 − φ²) ε_t around a known mean (stationary variance σ²); AR(1) is the
simplest correlated noise with a known integrated autocorrelation time τ_int = (1 + φ)/(2(1 − φ)).
"""
import math

import numpy as np
import pytest
from scipy import stats as sps

from compare.crossval import comparison
from compare.crossval import tolerances as tol
from compare.crossval.comparison import Value
from compare.observables import stats
from reference.outputs import Recorder
from reference.scenes import load_scene

P_FALSE = 2 * sps.norm.sf(3.0)  # 0.27 %: the per-row false-alarm rate that k = 3 promises


def binomial_bound(trials: int, p: float = P_FALSE, level: float = 0.999) -> int:
    """The largest count of false alarms a rule at rate p shows in ``trials`` trials, at the given level."""
    return int(sps.binom.ppf(level, trials, p))


def ar1(rng, n, phi, sigma, mean=0.0):
    """An AR(1) series (n,) with stationary mean and standard deviation sigma, started in equilibrium."""
    eps = rng.normal(0.0, sigma * math.sqrt(1 - phi * phi), n)
    x = np.empty(n)
    x[0] = rng.normal(0.0, sigma)
    for k in range(1, n):
        x[k] = phi * x[k - 1] + eps[k]
    return mean + x


def ar1_fast(rng, n, phi, sigma, mean=0.0):
    """The same AR(1) process through scipy's linear filter (same law, vectorised)."""
    from scipy.signal import lfilter
    eps = rng.normal(0.0, sigma * math.sqrt(1 - phi * phi), n)
    eps[0] = rng.normal(0.0, sigma)
    return mean + lfilter([1.0], [1.0, -phi], eps)


def run_value(rng, n=1024, phi=0.9, sigma=4.0, mean=20.0, naive=False) -> Value:
    """One run's ⟨x⟩ with its blocking error (or the white-noise error σ̂/√n when ``naive``)."""
    x = ar1_fast(rng, n, phi, sigma, mean)
    if naive:
        return Value(float(x.mean()), float(x.std(ddof=1) / math.sqrt(n)), n, unit="deg")
    e = stats.time_average(np.arange(n), x)
    return Value(e.mean, e.se, e.n, reliable=e.reliable, unit="deg")


NO_FLOOR = tol.Tolerance("k-sigma rule alone", "deg", tol.K_SIGMA, 0.0)  # a floor only lowers the alarm rate


def verdicts(pairs, dof=None):
    """Verdict of each (A, B) pair of Values under the k·se rule without a floor (the floor can only hide false
    alarms, so the rule is tested where it alone decides); ``dof`` overrides both sides' degrees of freedom."""
    out = []
    for a, b in pairs:
        da, db = (a.degrees, b.degrees) if dof is None else (dof, dof)
        out.append(comparison.compare_scalar("x", a.mean, a.se, b.mean, b.se, NO_FLOOR, 1.0, "deg", da, db,
                                             a.reliable and b.reliable).verdict)
    return out


SINGLE_TRIALS = 3000


def single_run_pairs(rng, naive=False):
    return [(run_value(rng, naive=naive), run_value(rng, naive=naive)) for _ in range(SINGLE_TRIALS)]


def test_single_run_aa_false_alarms_within_the_k3_rate():
    """3000 A/A pairs of single runs (1024 samples, φ = 0.9: τ_int = 9.5) with blocking errors and their dof.

    Measured: 14 false alarms (bound 18). With blocks of 4 τ_int the blocked error was 10–17 % low (for AR(1)
    the variance of a block mean of L samples falls short by about τ_int/L) and gave 24; stats.TAU_BLOCKS = 10.
    """
    v = verdicts(single_run_pairs(np.random.default_rng(5)))
    assert v.count("disagree") <= binomial_bound(SINGLE_TRIALS), v.count("disagree")


def test_single_run_aa_check_can_fail():
    """The same trials with naive white-noise errors (too small by sqrt(2 τ_int) ≈ 4.4) alarm far beyond it."""
    naive = verdicts(single_run_pairs(np.random.default_rng(6), naive=True))
    assert naive.count("disagree") > binomial_bound(SINGLE_TRIALS)


def test_seed_set_aa_false_alarms_within_the_k3_rate():
    """1500 A/A comparisons of 3 vs 3 seeds (the demo's set size): spread errors with 2 dof per side.

    With the normal k (dof taken as infinite) the t-tail with ~4 dof puts the rate near 4 %: caught."""
    rng = np.random.default_rng(7)
    trials = 1500

    def seed_set():
        return comparison.combine([run_value(rng, n=256) for _ in range(3)])
    pairs = [(seed_set(), seed_set()) for _ in range(trials)]
    bound = binomial_bound(trials)
    v = verdicts(pairs)
    assert v.count("disagree") <= bound, (v.count("disagree"), bound)
    # the check can fail: the seed spread alone (no floor from the runs' own errors) with the normal k
    spread_only = [tuple(Value(v.mean, stats.seed_mean(v.per_run).se, 3, unit="deg") for v in pair) for pair in pairs]
    assert verdicts(spread_only, dof=math.inf).count("disagree") > bound


def test_power_detectable_difference_is_flagged_with_80_percent():
    """A true difference equal to the detectable difference (k_ν + t_0.8,ν) se_c is flagged in ~80 % of trials
    (1000 trials: 80 % ± 4 % at 3 binomial standard errors); half of it much less often."""
    rng = np.random.default_rng(11)
    se = 1.0
    t = tol.Tolerance("test", "1", tol.K_SIGMA, 0.0)  # no floor: the k·se rule alone
    detectable = tol.decide(0.0, se, se, 30, 30, t).detectable
    flagged = {}
    for shift in (detectable, 0.5 * detectable):
        hits = 0
        for _ in range(1000):
            sa = se * math.sqrt(rng.chisquare(30) / 30)  # estimated errors with 30 dof
            sb = se * math.sqrt(rng.chisquare(30) / 30)
            d = shift + rng.normal(0.0, math.hypot(se, se))
            hits += tol.decide(d, sa, sb, 30, 30, t).verdict == "disagree"
        flagged[shift] = hits / 1000
    assert flagged[detectable] == pytest.approx(tol.POWER, abs=3 * math.sqrt(0.8 * 0.2 / 1000))
    assert flagged[0.5 * detectable] < 0.3


def test_verdict_rules():
    t = tol.HEAP_ANGLE  # floor 2°
    agree = tol.decide(0.5, 0.2, 0.2, 30, 30, t)
    assert agree.verdict == "agree" and agree.detectable < 2.0
    assert tol.decide(5.0, 0.2, 0.2, 30, 30, t).verdict == "disagree"
    assert tol.decide(1.5, 0.2, 0.2, 30, 30, t).verdict == "agree"          # significant but below the floor
    wide = tol.decide(0.5, 0.6, 0.6, 30, 30, t)
    assert wide.verdict == "inconclusive" and wide.detectable > 2.0
    assert tol.decide(10.0, 0.6, 0.6, 30, 30, t).verdict == "disagree"     # large errors, larger difference
    assert tol.decide(50.0, 0.2, 0.2, 30, 30, t, reliable=False).verdict == "inconclusive"  # never disagree
    assert tol.decide(5.0, math.nan, 0.2, 30, 30, t).verdict == "inconclusive"
    assert tol.decide(5.0, 0.2, 0.2, 0, 30, t).verdict == "inconclusive"   # one seed without its own error
    # the t threshold reduces to k for many dof and grows for few
    assert tol.t_threshold(3.0, 1e9) == pytest.approx(3.0, abs=1e-6)
    assert tol.t_threshold(3.0, 4) > 6.0
    assert tol.welch_dof(1.0, 1.0, 2, 2) == pytest.approx(4.0)


# -- A/A trials through the real writer and loader (reference.outputs.Recorder -> load_runs -> bulk rows) ------
N = 30
RADIUS = np.full(N, 0.05)
BULK_ROWS = ("kinetic_energy", "com_height", "packing(y)")


def write_ar1_run(path, seed, samples=800, every=100, phi=0.8):
    """A complete synthetic run of 30 discs whose kinetic energy and layer height are AR(1) around fixed means;
    the snapshots (every sample) hold one layer lifted as a whole by the height noise. 800 samples are 180 τ_int
    (φ = 0.8: τ_int = 4.5), enough for 8 blocks of 10 τ_int (stats.TAU_BLOCKS), so the errors are reliable."""
    scene = load_scene("asym-shear", {"box.n": N, "run.snapshot_every": every, "run.steps": samples * every,
                                      "observables.transient_steps": 0})
    rng = np.random.default_rng(seed)
    ke = ar1(rng, samples + 1, phi, 2e-3, 1e-2)
    lift = ar1(rng, samples + 1, phi, 0.03)
    rec = Recorder(path, {"engine": "synthetic", "engine_version": "0", "law": "lee1993", "options": scene["options"],
                          "integrator": {"name": "leapfrog"}, "scene": scene, "seed": seed,
                          "steps": samples * every, "dt": 5e-5}, RADIUS)
    rec.start()
    x = 0.05 + 0.1 * np.arange(N)
    for k in range(samples + 1):
        step = k * every
        walls = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 0.0]])
        rec.sample(step, step * 5e-5, math.nan, walls, np.zeros((3, 2)), 40, N * ke[k])
        rec.snapshot(step, np.column_stack((x, np.full(N, 0.3 + lift[k]))), np.zeros((N, 2)))
    rec.finish(samples * every)
    return path


@pytest.fixture(scope="module")
def ar1_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("aa")
    paths = [write_ar1_run(base / f"r{s}", seed=100 + s) for s in range(48)]
    return [comparison.observe_bulk(r) for r in comparison.load_runs(paths)]


def test_writer_aa_trials_single_runs_and_seed_sets(ar1_runs):
    """48 written runs: 12 disjoint single-run pairs and 4 disjoint 3-vs-3 sets, 3 bulk rows each (48 row
    trials; at 0.27 % the binomial 99.9 % bound is 2). No row may disagree beyond the bound, and the values are
    what was written (KE per disc 1e-2 erg, centre of mass 0.3 cm)."""
    values = ar1_runs
    trials = []
    for a, b in zip(values[0:24:2], values[1:24:2]):
        trials += [comparison.compare_values(k, a[k], b[k], 1.0).verdict for k in BULK_ROWS]
    for k0 in range(24, 48, 6):
        a = {k: comparison.combine([v[k] for v in values[k0:k0 + 3]]) for k in BULK_ROWS}
        b = {k: comparison.combine([v[k] for v in values[k0 + 3:k0 + 6]]) for k in BULK_ROWS}
        trials += [comparison.compare_values(k, a[k], b[k], 1.0).verdict for k in BULK_ROWS]
    assert trials.count("disagree") <= binomial_bound(len(trials))
    live = [v[k].reliable for v in values for k in BULK_ROWS]
    assert sum(live) >= 0.9 * len(live)  # the rows could have disagreed (an unreliable one never does)
    ke = np.mean([v["kinetic_energy"].mean for v in values])
    com = np.mean([v["com_height"].mean for v in values])
    assert ke == pytest.approx(1e-2, rel=0.05) and com == pytest.approx(0.3, abs=0.01)


def test_writer_rows_detect_a_planted_shift(ar1_runs, tmp_path):
    """The same rows flag a written difference: the layer lifted by 0.1 cm (5× the 0.02 cm floor)."""
    a = ar1_runs[0]
    shifted = comparison.load_runs([write_ar1_run(tmp_path / "up", seed=100)])[0]
    shifted.series["snap_pos"][:, :, 1] += 0.1
    b = comparison.observe_bulk(shifted)
    assert comparison.compare_values("com_height", a["com_height"], b["com_height"], 1.0).verdict == "disagree"
    assert comparison.compare_values("packing(y)", a["packing(y)"], b["packing(y)"], 1.0).verdict == "disagree"


# -- seeds chosen by power (compare xval --power), with the runs replaced by tables of known verdicts ----------
def table(verdict):
    row = comparison.Row("heap_angle", 20.0, 1.0, 20.0, 1.0, 0.0, 1.4, 4.0, verdict == "agree", "deg", "",
                         verdict, 5.0, 2.0)
    return comparison.Comparison("A", "B", [row], "", [])


def fake_runs(decided_at):
    """A stand-in for xval.run_and_compare whose rows are decided once ``decided_at`` seeds are reached."""
    calls = []

    def run_and_compare(scene, law, seeds, over, root, skip, parallel, engine_table=True):
        calls.append(list(seeds))
        c = table("agree" if len(seeds) >= decided_at else "inconclusive")
        return {}, {"ref-c2c": [None], "yade": [None]}, c, c, 0.0
    return run_and_compare, calls


@pytest.mark.parametrize("decided_at, max_seeds, seeds_run", [(7, 16, [3, 6, 9]), (30, 10, [3, 6, 9]),
                                                               (2, 16, [3])])
def test_power_adds_batches_until_decided_or_budget(monkeypatch, tmp_path, decided_at, max_seeds, seeds_run):
    from compare.crossval import report, xval
    run_and_compare, calls = fake_runs(decided_at)
    monkeypatch.setattr(xval, "run_and_compare", run_and_compare)
    monkeypatch.setattr(comparison, "compare_trajectories", lambda a, b: None)
    monkeypatch.setattr(report, "write_report", lambda result, out: out / "report.md")
    r = xval.cross_validate("asym-shear", tmp_path / "x", "lee1993", seeds=3, quick=True,
                            power={"max_seeds": max_seeds, "minutes": 60.0})
    assert [len(c) for c in calls] == seeds_run and calls[-1] == list(range(1, seeds_run[-1] + 1))
    assert r.settings.seeds == calls[-1] and [h.seeds for h in r.power] == seeds_run
    assert r.power[-1].undecided == ([] if decided_at <= seeds_run[-1] else ["heap_angle"])
