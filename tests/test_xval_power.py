"""Verdicts with power, through the comparison's own code: A/A false-alarm rates of rows and tables (paired and
unpaired), "agree" at a true difference of one floor, detectable differences, inconclusive rows.

A/A trials compare two estimates of the *same* quantity, so every "disagree" is a false alarm. The rule
(compare/crossval/decision.py) promises at most :data:`~compare.crossval.decision.ALPHA_FAMILY` = 1 % per table
(and so per row of a one-row table) and at most ALPHA_EQUIVALENCE = 5 % "agree" at |Δ| = floor. Each test counts
events over n independent trials against the binomial 99 % quantile of n trials at the nominal rate
(deterministic seeds: the bound is the statement "a rule at that rate exceeds this count in only 1 % of such
experiments", not a flaky threshold), with n large enough that a rule at twice the rate exceeds it in 99 % of such
experiments (:func:`catches_twice`); the same trials
run with a rule known to be wrong (naive white-noise errors, the normal quantile with few dof, the old "agree")
exceed the bound, which shows each test able to fail.

Series are AR(1), x_t = φ x_{t−1} + σ sqrt(1 − φ²) ε_t around a known mean (stationary variance σ²); AR(1) is the
simplest correlated noise with a known integrated autocorrelation time τ_int = (1 + φ)/(2(1 − φ)).
"""
import dataclasses
import math

import numpy as np
import pytest
from scipy import stats as sps

from compare.crossval import comparison
from compare.crossval import decision as dc
from compare.crossval import tolerances as tol
from compare.crossval.comparison import Value
from compare.observables import stats
from compare.observables.runs import load_runs
from reference.outputs import Recorder
from reference.scenes import load_scene

FLOOR = tol.HEAP_ANGLE.floor  # 2°: the rows below are heap angles


def binomial_bound(trials: int, p: float, level: float = 0.99) -> int:
    """The largest count of events a rule at rate p shows in ``trials`` trials, at the given level."""
    return int(sps.binom.ppf(level, trials, p))


def catches_twice(trials: int, p: float) -> bool:
    """Whether a rule at twice the rate p exceeds the bound with probability >= 99 %."""
    return sps.binom.cdf(binomial_bound(trials, p), trials, 2 * p) <= 0.01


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


def run_value(rng, n=4096, phi=0.9, sigma=40.0, mean=20.0, naive=False) -> Value:
    """One run's ⟨θ⟩ with its blocking error (or the white-noise error σ̂/√n when ``naive``); σ = 40° puts the
    run's error (~5°) far above the 2° floor, so that the significance test alone decides "disagree"."""
    x = ar1_fast(rng, n, phi, sigma, mean)
    if naive:
        return Value(float(x.mean()), float(x.std(ddof=1) / math.sqrt(n)), n, unit="deg")
    e = stats.time_average(np.arange(n), x)
    return Value(e.mean, e.se, e.n, reliable=e.reliable, unit="deg")


def one_row_verdicts(pairs, dof=None):
    """The verdict of each (A, B) pair of Values as a table of one heap-angle row; ``dof`` overrides both
    sides' degrees of freedom."""
    out = []
    for a, b in pairs:
        if dof is not None:
            a, b = (dataclasses.replace(v, dof=dof) for v in (a, b))
        out.append(comparison.compare_values("heap_angle", a, b, 1.0).verdict)
    return out


SINGLE_TRIALS = 4000


def single_run_pairs(rng, naive=False):
    return [(run_value(rng, naive=naive), run_value(rng, naive=naive)) for _ in range(SINGLE_TRIALS)]


def test_single_run_aa_false_alarms_within_the_family_rate():
    """4000 A/A pairs of single runs (4096 samples, φ = 0.9: τ_int = 9.5, 430 τ: long enough for a reliable
    error, compare/observables/stats.py) with blocking errors and their dof; most of them decide."""
    assert catches_twice(SINGLE_TRIALS, dc.ALPHA_FAMILY)
    pairs = single_run_pairs(np.random.default_rng(5))
    assert sum(a.reliable and b.reliable for a, b in pairs) >= 0.8 * SINGLE_TRIALS  # the rows could disagree
    v = one_row_verdicts(pairs)
    assert v.count("disagree") <= binomial_bound(SINGLE_TRIALS, dc.ALPHA_FAMILY), v.count("disagree")


def test_single_run_aa_check_can_fail():
    """The same trials with naive white-noise errors (too small by sqrt(2 τ_int) ≈ 4.4) alarm far beyond it."""
    naive = one_row_verdicts(single_run_pairs(np.random.default_rng(6), naive=True))
    assert naive.count("disagree") > binomial_bound(SINGLE_TRIALS, dc.ALPHA_FAMILY)


RUN_SPREAD = 10.0  # deg: the spread of a run's ⟨θ⟩ over packings and over its own noise together
OWN_SE = 1.0       # deg: a run's own (block) error (8 blocks), below the seed spread as in the runs


def seed_sets(rng, trials, k=3, shared=0.0):
    """``trials`` A/A pairs of k-run sets (lists of per-run Values with their own errors); run i of A and of B
    start from the same packing, whose part of the run means correlates them at r = ``shared`` (0: independent)."""
    out = []
    for _ in range(trials):
        packing = rng.normal(0.0, RUN_SPREAD * math.sqrt(shared), k)
        own = RUN_SPREAD * math.sqrt(1 - shared)
        a, b = ([Value(20.0 + c + rng.normal(0.0, own), OWN_SE, 8, unit="deg") for c in packing] for _ in "ab")
        out.append((a, b))
    return out


def table_verdict(a_runs: list[list[Value]], b_runs: list[list[Value]], paired: bool) -> str:
    """The verdict of a table of heap-angle rows, row i from runs a_runs[i] vs b_runs[i], through the
    comparison's row and table code (what :func:`compare.crossval.comparison.compare_sets` does once observed)."""
    tests = []
    for a, b in zip(a_runs, b_runs):
        va, vb = comparison.combine(a), comparison.combine(b)
        tests.append(comparison.row_test("heap_angle", va, vb, 1.0, a if paired else None, b if paired else None))
    return dc.table_verdict(dc.table_verdicts(tests))


TABLE_TRIALS = 4000
TABLE_ROWS = 10


@pytest.mark.parametrize("paired, shared", [(False, 0.0), (True, 0.5)])
def test_aa_tables_disagree_within_the_family_rate(paired, shared):
    """4000 A/A tables of 10 rows, 4 runs a side: unpaired, or paired with half the variance shared by the
    two runs of a packing; at most 1 % of the tables may say DISAGREE. Without Holm (each row at 1 %) the same
    tables alarm ~10 %."""
    assert catches_twice(TABLE_TRIALS, dc.ALPHA_FAMILY)
    rng = np.random.default_rng(21 + paired)
    count = 0
    for _ in range(TABLE_TRIALS):
        rows = seed_sets(rng, TABLE_ROWS, k=4, shared=shared)
        count += table_verdict([a for a, _ in rows], [b for _, b in rows], paired) == "disagree"
    assert count <= binomial_bound(TABLE_TRIALS, dc.ALPHA_FAMILY), count


def test_the_table_check_catches_rows_without_family_wise_control(monkeypatch):
    monkeypatch.setattr(dc, "holm", lambda p, alpha=dc.ALPHA_FAMILY: [x <= alpha for x in p])
    rng = np.random.default_rng(23)
    count = sum(table_verdict(*zip(*seed_sets(rng, TABLE_ROWS, k=4)), False) == "disagree"
                for _ in range(600))
    assert count > binomial_bound(600, dc.ALPHA_FAMILY)


def test_seed_set_aa_false_alarms_and_the_normal_quantile_is_caught():
    """4000 A/A one-row comparisons of 3 vs 3 seeds (the demo's set size), unpaired: spread errors with 2 dof a
    side. With the normal quantile (dof taken as infinite) the t tail puts the rate far above 1 %: caught."""
    rng = np.random.default_rng(7)
    pairs = [(comparison.combine(a), comparison.combine(b)) for a, b in seed_sets(rng, 4000)]
    bound = binomial_bound(4000, dc.ALPHA_FAMILY)
    assert one_row_verdicts(pairs).count("disagree") <= bound
    spread_only = [tuple(dataclasses.replace(v, se=stats.seed_mean(v.per_run).se) for v in pair) for pair in pairs]
    assert one_row_verdicts(spread_only, dof=math.inf).count("disagree") > bound


EQ_TRIALS = 3000


def agree_at_one_floor(rng, trials, rule) -> int:
    """How many paired 16-seed heap-angle rows with a true difference of exactly one floor (2°) ``rule`` calls
    "agree"; per-packing values spread 2° with a shared part (r ≈ 0.5), as measured on asym-shear."""
    count = 0
    for _ in range(trials):
        common = rng.normal(0.0, 2.0 * math.sqrt(0.5), 16)
        a = [Value(20.0 + FLOOR + c + rng.normal(0.0, 2.0 * math.sqrt(0.5)), 0.3, 30, unit="deg") for c in common]
        b = [Value(20.0 + c + rng.normal(0.0, 2.0 * math.sqrt(0.5)), 0.3, 30, unit="deg") for c in common]
        count += rule(a, b)
    return count


def agree_now(a, b) -> bool:
    test = comparison.row_test("heap_angle", comparison.combine(a), comparison.combine(b), 1.0, a, b)
    return dc.table_verdicts([test])[0] == "agree"


def agree_before(a, b) -> bool:
    """The rule this replaced: |d| <= max(k se, floor) and (k + t_0.8) se <= floor, k = 3 normal se t-scaled."""
    d = dc.paired([v.mean for v in a], [v.mean for v in b])
    k = dc.t_quantile(1 - sps.norm.sf(3.0), d.dof)
    return abs(d.value) <= max(k * d.se, FLOOR) and (k + dc.t_quantile(0.8, d.dof)) * d.se <= FLOOR


def test_agree_at_a_true_difference_of_one_floor_is_rare():
    assert catches_twice(EQ_TRIALS, dc.ALPHA_EQUIVALENCE)
    count = agree_at_one_floor(np.random.default_rng(31), EQ_TRIALS, agree_now)
    assert count <= binomial_bound(EQ_TRIALS, dc.ALPHA_EQUIVALENCE), count


def test_the_equivalence_check_catches_the_old_agree_rule():
    count = agree_at_one_floor(np.random.default_rng(33), 1000, agree_before)
    assert count > binomial_bound(1000, dc.ALPHA_EQUIVALENCE)


def test_power_detectable_difference_is_flagged_with_80_percent():
    """A true difference equal to a one-row table's detectable difference is flagged in ~80 % of trials
    (1000 trials: 80 % ± 4 % at 3 binomial standard errors); half of it much less often."""
    rng = np.random.default_rng(11)
    se = 1.0
    detectable = dc.detectable(math.hypot(se, se), dc.welch_dof(se, se, 30, 30), dc.ALPHA_FAMILY)
    flagged = {}
    for shift in (detectable, 0.5 * detectable):
        hits = 0
        for _ in range(1000):
            sa = se * math.sqrt(rng.chisquare(30) / 30)  # estimated errors with 30 dof
            sb = se * math.sqrt(rng.chisquare(30) / 30)
            d = dc.unpaired(shift + rng.normal(0.0, math.hypot(se, se)), sa, 30, 0.0, sb, 30)
            hits += dc.table_verdicts([dc.RowTest((d,), 0.0)])[0] == "disagree"
        flagged[shift] = hits / 1000
    assert flagged[detectable] == pytest.approx(dc.POWER, abs=3 * math.sqrt(0.8 * 0.2 / 1000))
    assert flagged[0.5 * detectable] < 0.3


def one_row(diff, se, dof=30, reliable=True, floor=FLOOR):
    return dc.table_verdicts([dc.RowTest((dc.unpaired(diff, se, dof, 0.0, se, dof),), floor, reliable)])[0]


def test_verdict_rules():
    assert one_row(0.5, 0.2) == "agree"                  # 0.5 + t_0.95 · 0.28 < 2
    assert one_row(5.0, 0.2) == "disagree"
    assert one_row(1.7, 0.2) == "inconclusive"           # significant, below the floor, but not shown below it
    assert one_row(1.5, 0.2) == "agree"                  # 1.5 + 1.69 · 0.28 < 2: shown below the floor
    assert one_row(1.0, 0.2) == "agree"
    assert one_row(0.5, 0.9) == "inconclusive"           # errors too large to decide
    assert one_row(10.0, 0.9) == "disagree"              # large errors, larger difference
    assert one_row(50.0, 0.2, reliable=False) == "inconclusive"  # never decided
    assert dc.table_verdicts([dc.RowTest((dc.unpaired(5.0, math.nan, 30, 0.0, 0.2, 30),), FLOOR)]) == ["inconclusive"]
    assert one_row(5.0, 0.2, dof=0) == "inconclusive"    # one seed without its own error
    assert dc.welch_dof(1.0, 1.0, 2, 2) == pytest.approx(4.0)


# -- A/A trials through the real writer and loader (reference.outputs.Recorder -> load_runs -> bulk rows) ------
N = 30
RADIUS = np.full(N, 0.05)
BULK_ROWS = ("kinetic_energy", "com_height", "packing(y)")


def write_ar1_run(path, seed, samples=2400, every=100, phi=0.8):
    """A complete synthetic run of 30 discs whose kinetic energy and layer height are AR(1) around fixed means;
    the snapshots (every sample) hold one layer lifted as a whole by the height noise. 2400 samples are 530 τ_int
    (φ = 0.8: τ_int = 4.5), beyond the 300 τ̂ a reliable error needs (stats.TAU_SPAN)."""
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
    return [comparison.observe_bulk(r) for r in load_runs(paths)]


def test_writer_aa_trials_single_runs_and_seed_sets(ar1_runs):
    """48 written runs: 12 disjoint single-run pairs and 4 disjoint 3-vs-3 sets, 3 bulk rows each (48 row
    trials; at 1 % the binomial 99.9 % bound is 3). No row may disagree beyond the bound, and the values are
    what was written (KE per disc 1e-2 erg, centre of mass 0.3 cm)."""
    values = ar1_runs
    trials = []
    for a, b in zip(values[0:24:2], values[1:24:2]):
        trials += [comparison.compare_values(k, a[k], b[k], 1.0).verdict for k in BULK_ROWS]
    for k0 in range(24, 48, 6):
        a = {k: comparison.combine([v[k] for v in values[k0:k0 + 3]]) for k in BULK_ROWS}
        b = {k: comparison.combine([v[k] for v in values[k0 + 3:k0 + 6]]) for k in BULK_ROWS}
        trials += [comparison.compare_values(k, a[k], b[k], 1.0).verdict for k in BULK_ROWS]
    assert trials.count("disagree") <= binomial_bound(len(trials), dc.ALPHA_FAMILY)
    live = [v[k].reliable for v in values for k in BULK_ROWS]
    assert sum(live) >= 0.9 * len(live)  # the rows could have disagreed (an unreliable one never does)
    ke = np.mean([v["kinetic_energy"].mean for v in values])
    com = np.mean([v["com_height"].mean for v in values])
    assert ke == pytest.approx(1e-2, rel=0.05) and com == pytest.approx(0.3, abs=0.01)


def test_writer_rows_detect_a_planted_shift(ar1_runs, tmp_path):
    """The same rows flag a written difference: the layer lifted by 0.1 cm (5× the 0.02 cm floor)."""
    a = ar1_runs[0]
    shifted = load_runs([write_ar1_run(tmp_path / "up", seed=100)])[0]
    shifted.series["snap_pos"][:, :, 1] += 0.1
    b = comparison.observe_bulk(shifted)
    assert comparison.compare_values("com_height", a["com_height"], b["com_height"], 1.0).verdict == "disagree"
    assert comparison.compare_values("packing(y)", a["packing(y)"], b["packing(y)"], 1.0).verdict == "disagree"
