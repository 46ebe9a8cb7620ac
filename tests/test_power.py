"""Seeds sized by power (compare/crossval/power.py) and the rounds that spend them (compare/crossval/questions.py).

The sizing is checked the way it is used: a row's seeds are estimated from a pilot whose difference and spread are
the truth, then rows of that many seeds are simulated through the real decision rule, and the share decided must be
the promised POWER (within a binomial bound that a sizing one z-quantile short — the planted error — fails).
"""
import math

import numpy as np
import pytest

from compare.crossval import comparison, power, questions
from compare.crossval import decision as dc
from compare.crossval.questions import Budget, Question, RunSet
from compare.execution.jobs import PACKING_KEYS, Job, pack_command
from reference.scenes import load_scene

TRIALS = 1500
# P(decided) of a correctly sized row is POWER = 0.8 (somewhat more: K' is rounded up, and a profile's bins
# must all pass); 1500 trials give a binomial sd of 0.010, so [0.74, 0.90] holds it at > 5 sd, and a sizing that
# forgets the TOST's second side (power 2Φ(z_0.8) − 1 ≈ 0.6) falls far below.
LOW, HIGH = 0.74, 0.90


def pilot(delta, sigma, seeds=8):
    """A pilot whose planned difference and spread are the truth: se = sigma/√seeds, and d one se beyond delta
    (the sizing plans for |d| − se, power.planned)."""
    se = sigma / math.sqrt(seeds)
    return dc.Difference(math.copysign(abs(delta) + se, delta or 1.0), se, seeds - 1, True, seeds)


def share_agreeing(delta, sigma, floor, k, rng):
    """Share of TRIALS rows of k pairs (true difference delta, per-pair sd sigma) that the TOST calls agree."""
    hits = 0
    for _ in range(TRIALS):
        d = rng.normal(delta, sigma, k)
        hits += dc.equivalence_p_value(dc.paired(d, np.zeros(k)), floor) <= dc.ALPHA_EQUIVALENCE
    return hits / TRIALS


@pytest.mark.parametrize("delta", [0.0, 0.8])
def test_a_row_sized_to_agree_agrees_at_the_promised_power(delta):
    rng = np.random.default_rng(11)
    sigma, floor = 4.0, 2.0
    k = int(power.seeds_to_decide(dc.RowTest((pilot(delta, sigma),), floor), 8, 12))
    assert 10 < k < 200
    assert LOW <= share_agreeing(delta, sigma, floor, k, rng) <= HIGH


def test_a_sizing_that_forgets_the_second_side_of_the_tost_is_caught():
    """The planted error: K' from (t_{1−α} + z_power)·se = floor, the one-sided formula, at Δ = 0."""
    rng = np.random.default_rng(12)
    sigma, floor, k = 4.0, 2.0, 8
    naive = k * (((dc.t_quantile(0.95, math.inf) + dc.t_quantile(dc.POWER, math.inf)) * sigma / math.sqrt(k)) / floor) ** 2
    assert share_agreeing(0.0, sigma, floor, math.ceil(naive), rng) < LOW


def test_a_row_sized_to_disagree_is_flagged_at_the_promised_power_within_its_table():
    """One row of 12 has Δ = 1.6 floors, the others none: at the row's K' seeds Holm flags it at POWER."""
    rng = np.random.default_rng(13)
    sigma, floor, rows, delta = 4.0, 2.0, 12, 3.2
    k = int(power.seeds_to_decide(dc.RowTest((pilot(delta, sigma),), floor), 8, rows))
    hits = 0
    for _ in range(TRIALS):
        tests = [dc.RowTest((dc.paired(rng.normal(delta if i == 0 else 0.0, sigma, k), np.zeros(k)),), floor)
                 for i in range(rows)]
        hits += dc.table_verdicts(tests)[0] == "disagree"
    assert LOW <= hits / TRIALS <= 0.95


def test_a_profile_needs_its_worst_bin_to_agree_and_one_bin_to_disagree():
    floor = 2.0
    near, far, beyond, way_beyond = pilot(0.0, 4.0), pilot(1.5, 4.0), pilot(2.5, 4.0), pilot(8.0, 4.0)
    one = lambda d: power.seeds_to_decide(dc.RowTest((d,), floor), 8, 1)
    assert power.seeds_to_decide(dc.RowTest((near, far), floor), 8, 1) == max(one(near), one(far)) == one(far)
    three = lambda *ds: power.seeds_to_decide(dc.RowTest(ds, floor), 8, 1)  # Holm's level shared by 3 bins
    assert three(near, beyond, way_beyond) == three(near, way_beyond, way_beyond) < three(near, beyond, beyond)


def test_an_observed_difference_within_its_error_is_planned_as_none():
    """|d| ≤ se plans for Δ = 0: the same seeds whether noise gave d = 0 or d = se."""
    se = 4.0 / math.sqrt(8)
    size = lambda d: power.seeds_to_decide(dc.RowTest((dc.Difference(d, se, 7, True, 8),), 2.0), 8, 1)
    assert size(0.0) == size(se) == size(-0.5 * se) < size(1.5 * se)


def test_rows_that_cannot_be_sized_say_so():
    floor = 2.0
    assert power.seeds_to_decide(dc.RowTest((pilot(2.0 - 1e-9, 4.0),), floor), 8, 1) == math.inf
    assert power.seeds_to_decide(dc.RowTest((pilot(0.0, 4.0),), floor, reliable=False), 8, 1) == math.inf
    assert power.seeds_to_decide(dc.RowTest((dc.Difference(0.0, math.nan, math.nan),), floor), 8, 1) == math.inf


@pytest.mark.parametrize("now, needed, most, expected", [
    (8, [30.0], 48, 16),          # at most doubling per round
    (8, [12.0, 30.0], 20, 12),    # the largest need the cap allows
    (8, [10.0, 500.0], 48, 10),   # a row needing more than allowed is not chased
    (8, [500.0], 48, 8),          # nothing reachable: stay
    (16, [9.0], 48, 16),          # never fewer
])
def test_next_seeds(now, needed, most, expected):
    assert power.next_seeds(now, needed, most) == expected


# -- the rounds' budget ----------------------------------------------------------------------------------------
def fake_table(heap_se):
    """A one-row table whose heap angle is undecided with the given paired error over 8 pairs."""
    diff = pilot(0.0, heap_se * math.sqrt(8))
    test = dc.RowTest((diff,), 2.0)
    row = comparison.Row("heap_angle", 20.0, 1.0, 20.0, 1.0, 0.0, heap_se, 9.9, False, "deg", "", "inconclusive",
                         9.9, 2.0, 7.0, True, 8, None, test)
    return comparison.Comparison("A", "B", [row], "", [])


def test_the_budget_serves_questions_in_order_and_says_why_one_stopped(monkeypatch):
    q1, q2 = Question("one", "", "a", "b"), Question("two", "", "a", "c")
    dirs = {"a": ["x"] * 8, "b": ["x"] * 8, "c": ["x"] * 8}
    monkeypatch.setattr(power, "core_minutes", lambda ds: 1.0 * len(ds))  # one core-minute per run
    tables = {"one": fake_table(1.4), "two": fake_table(1.4)}
    # 24 runs so far; 20 more core-minutes: q1 doubles a and b (16 runs), q2 then has 4 left for set c
    new, needs, stops = questions.plan((q1, q2), {"one": 8, "two": 8}, tables, Budget(44.0, 48), dirs, 24.0)
    assert new == {"one": 16, "two": 12}
    assert needs["one"]["heap_angle"] > 16 and stops["one"] == ""
    new, _, stops = questions.plan((q1, q2), {"one": 8, "two": 8}, tables, Budget(24.0, 48), dirs, 24.0)
    assert new == {"one": 8, "two": 8} and stops["two"] == "the budget of core-minutes is spent"
    new, _, stops = questions.plan((q1, q2), {"one": 8, "two": 8}, tables, Budget(1e9, 10), dirs, 24.0)
    assert new["one"] == 8 and "more than the 10 seeds allowed" in stops["one"]
    # at the most seeds with a row estimated to decide within them: the cap stopped it, not the core-minutes
    tables["one"] = fake_table(0.6)
    new, needs, stops = questions.plan((q1,), {"one": 8}, tables, Budget(1e9, 8), dirs, 24.0)
    assert new == {"one": 8} and needs["one"]["heap_angle"] <= 8
    assert stops["one"] == "it has the 8 seeds allowed, and its undecided rows were estimated to need no more"


# -- run sets at half the time step ----------------------------------------------------------------------------
def test_a_half_dt_set_keeps_the_times_and_shares_the_packing(tmp_path):
    over = {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0], "run.steps": 12000,
            "observables.transient_travel": 3.0}
    full = load_scene("asym-shear", over)
    half_set = RunSet("h", "reference", "lee1993", "leapfrog", 0.5)
    half = load_scene("asym-shear", questions.set_overrides(half_set, "asym-shear", over))
    assert half["run"]["dt"] == full["run"]["dt"] / 2
    for key in ("steps", "sample_every", "snapshot_every"):
        assert half["run"][key] == 2 * full["run"][key]
    assert half["observables"]["transient_steps"] == 2 * full["observables"]["transient_steps"]
    a = questions.set_jobs(RunSet("f", "reference", "lee1993"), "asym-shear", 2, over)
    b = questions.set_jobs(half_set, "asym-shear", 2, over)
    assert [j.packing_file(tmp_path) for j in a] == [j.packing_file(tmp_path) for j in b]
    # whichever job settles the shared file, it settles it at the scene's own dt (the overrides of PACKING_KEYS)
    assert pack_command(a[0], tmp_path) == pack_command(b[0], tmp_path)
    assert all(word.split("=")[0].split(".")[0] in PACKING_KEYS
               for word in pack_command(b[0], tmp_path) if "=" in word)


def test_a_changed_time_step_is_an_engine_difference_so_the_sets_pair():
    scene = {"run": {"dt": 5e-5, "steps": 12000, "sample_every": 100}, "observables": {"transient_steps": 6000}}
    half = {"run": {"dt": 2.5e-5, "steps": 24000, "sample_every": 200}, "observables": {"transient_steps": 12000}}
    kinds = {kind for kind, _ in comparison.differences({"scene": scene}, {"scene": half})}
    assert kinds == {"engine"}
    longer = {"run": {"dt": 5e-5, "steps": 24000, "sample_every": 100}, "observables": {"transient_steps": 6000}}
    assert ("scene", "run.steps: 12000 vs 24000") in comparison.differences({"scene": scene}, {"scene": longer})


def test_a_dt_factor_that_does_not_scale_the_steps_is_refused():
    with pytest.raises(ValueError, match="not 1/integer"):
        questions.set_overrides(RunSet("x", "reference", "lee1993", "leapfrog", 0.4), "asym-shear", {})


def test_jobs_of_a_set_are_labelled_by_its_key():
    jobs = questions.set_jobs(RunSet("yade-hm", "yade", "hertz-mindlin"), "asym-shear", 3, {})
    assert [j.seed for j in jobs] == [1, 2, 3] and {j.label for j in jobs} == {"yade-hm"}
    assert all(isinstance(j, Job) and j.integrator == "leapfrog" for j in jobs)


def test_ask_grows_the_seeds_in_rounds_until_the_rows_are_decided(monkeypatch, tmp_path):
    """The rounds of ask with the runs replaced: a table is decided once it has 20 seeds; the pilot has 6, so
    the seeds go 6 → 12 → at least 20 (doubling at most per round) and stop once it is decided."""
    from compare.execution.jobs import Report

    class FakeRun:
        def __init__(self, seed):
            self.meta = {"seed": seed}

    def table(q, runs, seeds, skip, observed):
        decided = seeds >= 20
        t = fake_table(0.3 if decided else 1.4 * math.sqrt(8 / seeds))
        t.rows[0].verdict = "agree" if decided else "inconclusive"
        return t

    monkeypatch.setattr(questions, "execute", lambda jobs, root, parallel, progress: Report())
    monkeypatch.setattr(comparison, "load_runs", lambda dirs: [FakeRun(int(str(d).split("-s")[-1].split("-")[0]))
                                                               for d in dirs])
    monkeypatch.setattr(questions, "question_table", table)
    monkeypatch.setattr(power, "core_minutes", lambda ds: 0.01 * len(ds))
    q = Question("engine", "", "ref-lf", "yade-hm")
    asked = questions.ask("asym-shear", questions.PRESET_SETS, (q,), {}, tmp_path, 6, budget=Budget(100.0, 48))
    grown = [r.seeds["engine"] for r in asked.rounds]
    assert grown[:2] == [6, 12] and 20 <= grown[-1] <= 24 and grown[-2] < 20
    assert all(b <= 2 * a for a, b in zip(grown, grown[1:]))
    assert asked.answer("engine").stop == "every row decided" and asked.rounds[-1].undecided == {"engine": []}
    assert len(asked.dirs["ref-lf"]) == len(asked.dirs["yade-hm"]) == grown[-1]


def test_runs_already_there_cost_nothing(monkeypatch):
    """Seeds an earlier invocation ran (ready) are reused even when no budget is left."""
    q1 = Question("one", "", "a", "b")
    dirs = {"a": ["x"] * 8, "b": ["x"] * 8}
    monkeypatch.setattr(power, "core_minutes", lambda ds: 1.0 * len(ds))
    tables = {"one": fake_table(1.4)}
    new, _, _ = questions.plan((q1,), {"one": 8}, tables, Budget(16.0, 48), dirs, 16.0, {"a": 16, "b": 12})
    assert new == {"one": 12}  # free up to the 12 both sets hold; a 13th would cost
    new, _, _ = questions.plan((q1,), {"one": 8}, tables, Budget(16.0, 48), dirs, 16.0, {"a": 16, "b": 16})
    assert new == {"one": 16}
    new, _, _ = questions.plan((q1,), {"one": 8}, tables, Budget(10.0, 48), dirs, 16.0, {"a": 16, "b": 12})
    assert new == {"one": 12}  # spent past the budget (a regeneration over more runs): still free up to 12


def test_a_failed_run_is_named_by_its_reason_not_its_paths():
    message = ("exit 1; log /r/logs/98.retry.log: run failed: 1 of 1 members failed: /r/runs/ref-lf-s14-98: "
               "overlap of 0.90 radii at step 22125 (bound 0.9); reduce run.dt or check the stiffnesses")
    assert questions.failure_reason(message) == "overlap of 0.90 radii at step 22125 (bound 0.9)"
    assert questions.failure_reason("exit 2; bad input") == "exit 2; bad input"


def test_xval_all_replaces_every_presets_budget_where_given():
    """--max-seeds and --minutes of xval-all: each preset's most seeds and core-minutes, its caps per set kept."""
    from compare.crossval.presets import PRESETS, with_budget
    slow = next(p for p in PRESETS if p.budget.caps)
    wider = with_budget(slow, max_seeds=128)
    assert wider.budget == Budget(slow.budget.core_minutes, 128, slow.budget.caps) and wider.label == slow.label
    assert with_budget(slow, core_minutes=5.0).budget.max_seeds == slow.budget.max_seeds
    assert with_budget(slow) is slow and slow.budget.max_seeds != 128  # the preset itself is unchanged
