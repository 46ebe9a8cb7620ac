"""The decision rule's operating characteristics, measured by simulation (compare/crossval/decision.py).

Each rate is measured over enough trials that the binomial bound used here passes the rule at its nominal rate
(with probability ≥ 99 %) and fails a rule at twice that rate (with probability ≥ 99 %); each bound is also shown
to fail a planted wrong rule (no family-wise correction; the old "|d| ≤ floor and detectable ≤ floor" agree;
"2 se" one-sided claims with 2 seeds). Seeds are explicit.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from compare.crossval import decision as dc


def binomial_bound(trials: int, rate: float, z: float = 2.33) -> int:
    """The largest count of events accepted for a rule of nominal ``rate`` (one-sided, ~99 %)."""
    return int(trials * rate + z * math.sqrt(trials * rate * (1 - rate)))


def twice_nominal_fails(trials: int, rate: float) -> bool:
    """Whether the bound rejects a rule at twice ``rate`` with probability ≥ 99 % (normal approximation)."""
    mean, sd = 2 * trials * rate, math.sqrt(trials * 2 * rate * (1 - 2 * rate))
    return (mean - binomial_bound(trials, rate)) / sd >= 2.33


def seed_rows(rng, n_rows: int, seeds: int, delta: float, sigma: float, r: float = 0.0):
    """Per-row seed values of two sides: a (n_rows, seeds), b = a's partner (correlation r), b's mean shifted by
    −delta (so Δ = A − B = delta)."""
    z1 = rng.standard_normal((n_rows, seeds))
    z2 = r * z1 + math.sqrt(1 - r * r) * rng.standard_normal((n_rows, seeds))
    return sigma * z1 + delta, sigma * z2


def unpaired_of(a: np.ndarray, b: np.ndarray) -> dc.Difference:
    k = len(a)
    return dc.unpaired(a.mean(), a.std(ddof=1) / math.sqrt(k), k - 1, b.mean(), b.std(ddof=1) / math.sqrt(k), k - 1)


def a_a_tables(rng, trials: int, n_rows: int, seeds: int, pair: bool, r: float, verdicts=dc.table_verdicts) -> int:
    """How many of ``trials`` tables of identical physics (every Δ = 0; floor 0.1 σ, far below the noise) say
    'disagree'."""
    count = 0
    for _ in range(trials):
        a, b = seed_rows(rng, n_rows, seeds, 0.0, 1.0, r)
        diffs = [dc.paired(x, y) if pair else unpaired_of(x, y) for x, y in zip(a, b)]
        rows = [dc.RowTest((d,), floor=0.1) for d in diffs]
        count += dc.table_verdict(verdicts(rows)) == "disagree"
    return count


def per_row_verdicts(rows):
    """A planted wrong rule: each row tested at the family-wise level, no correction across the table."""
    return ["disagree" if r.disagreement_p() <= dc.ALPHA_FAMILY else "inconclusive" for r in rows]


TRIALS_AA = 3000


@pytest.mark.parametrize("pair, r", [(False, 0.0), (True, 0.5)])
def test_a_a_tables_disagree_at_most_at_the_family_wise_rate(pair, r):
    """12-row tables of identical physics (4 seeds a side; paired at r = 0.5, or unpaired): 'disagree' at ≤ 1 %."""
    assert twice_nominal_fails(TRIALS_AA, dc.ALPHA_FAMILY)
    bound = binomial_bound(TRIALS_AA, dc.ALPHA_FAMILY)
    count = a_a_tables(np.random.default_rng(7 + pair), TRIALS_AA, 12, 4, pair, r)
    assert count <= bound, f"{count} of {TRIALS_AA} A/A tables disagreed (bound {bound})"


def test_the_a_a_bound_catches_a_table_rule_without_correction():
    count = a_a_tables(np.random.default_rng(11), TRIALS_AA, 12, 4, False, 0.0, per_row_verdicts)
    assert count > binomial_bound(TRIALS_AA, dc.ALPHA_FAMILY)


TRIALS_EQ = 4000


def agree_rate_at_the_floor(rng, trials: int, rule) -> int:
    """How many rows with a true Δ equal to the floor are called 'agree' (16 seeds a side, paired at r = 0.5;
    σ = floor: the equivalence test has the power to agree at Δ = 0 about 2 times in 3)."""
    count = 0
    for _ in range(trials):
        a, b = seed_rows(rng, 1, 16, 1.0, 1.0, 0.5)
        count += rule(dc.paired(a[0], b[0]), 1.0)
    return count


def tost_rule(d: dc.Difference, floor: float) -> bool:
    return dc.table_verdicts([dc.RowTest((d,), floor)])[0] == "agree"


def old_agree_rule(d: dc.Difference, floor: float) -> bool:
    """The rule this replaced: |d| ≤ max(k se, floor) and detectable ≤ floor (k = 3 normal se, t-scaled)."""
    k = dc.t_quantile(1 - 0.00135, d.dof)
    return abs(d.value) <= max(k * d.se, floor) and (k + dc.t_quantile(0.8, d.dof)) * d.se <= floor


def test_agree_at_a_true_difference_of_one_floor_is_at_most_alpha():
    assert twice_nominal_fails(TRIALS_EQ, dc.ALPHA_EQUIVALENCE)
    bound = binomial_bound(TRIALS_EQ, dc.ALPHA_EQUIVALENCE)
    count = agree_rate_at_the_floor(np.random.default_rng(3), TRIALS_EQ, tost_rule)
    assert count <= bound, f"'agree' {count} of {TRIALS_EQ} times at Δ = floor (bound {bound})"


def test_the_equivalence_bound_catches_the_old_agree_rule():
    count = agree_rate_at_the_floor(np.random.default_rng(5), 1000, old_agree_rule)
    assert count > binomial_bound(1000, dc.ALPHA_EQUIVALENCE)


def test_equivalence_has_power_where_it_should():
    """At Δ = 0 with se ≈ floor/4 (16 pairs, σ = 1, r = 0.5: se_d = 0.25) nearly every row agrees."""
    rng = np.random.default_rng(9)
    agreed = 0
    for _ in range(400):
        a, b = seed_rows(rng, 1, 16, 0.0, 1.0, 0.5)
        agreed += tost_rule(dc.paired(a[0], b[0]), 1.0)
    assert agreed >= 0.9 * 400


TRIALS_CLAIM = 4000


def reproduced_at_no_effect(rng, trials: int, rule) -> int:
    """How often a claim '>0' is called 'reproduced' when the effect is 0, with 2 seeds (ν = 1)."""
    count = 0
    for _ in range(trials):
        x = rng.standard_normal(2)
        count += rule(dc.Difference(x.mean(), x.std(ddof=1) / math.sqrt(2), 1.0))
    return count


def test_a_one_sided_claim_with_two_seeds_keeps_its_level():
    bound = binomial_bound(TRIALS_CLAIM, dc.ALPHA_SIGN)
    count = reproduced_at_no_effect(np.random.default_rng(13), TRIALS_CLAIM,
                                    lambda d: dc.claim_verdict(d, ">0", 0.5) == "reproduced")
    assert count <= bound


def test_the_claim_bound_catches_two_se():
    count = reproduced_at_no_effect(np.random.default_rng(17), TRIALS_CLAIM, lambda d: d.value - 2 * d.se > 0)
    assert count > binomial_bound(TRIALS_CLAIM, dc.ALPHA_SIGN)


def test_holm_steps_down_and_stops_at_the_first_failure():
    assert dc.holm([0.001, 0.2, 0.004, 0.013], 0.05) == [True, False, True, True]
    assert dc.holm([0.02, 0.02], 0.03) == [False, False]       # 0.02 > 0.03/2: nothing rejected
    assert dc.holm([], 0.05) == []


def test_paired_drops_a_pair_with_a_failed_run_and_counts_its_dof():
    d = dc.paired([1.0, 2.0, math.nan, 4.0], [0.5, 1.0, 3.0, math.inf])
    assert d.paired and d.n == 2 and d.dof == 1 and d.value == pytest.approx(0.75)
    assert d.se == pytest.approx(np.std([0.5, 1.0], ddof=1) / math.sqrt(2))
    assert not dc.paired([1.0], [2.0]).usable


def test_a_profile_row_agrees_only_when_every_bin_does_and_is_bonferroni_within():
    good = dc.Difference(0.0, 0.01, 30)
    bad = dc.Difference(0.5, 0.01, 30)
    assert dc.RowTest((good, good), 1.0).equivalent()
    assert not dc.RowTest((good, dc.Difference(0.0, 1.0, 30)), 1.0).equivalent()
    row = dc.RowTest((good, bad, good, good), 0.1)
    assert row.disagreement_p() == pytest.approx(min(1.0, 4 * dc.zero_p_value(bad)))
    assert dc.RowTest((bad,), 1.0).disagreement_p() == 1.0      # beyond zero but within the floor
    assert dc.RowTest((bad,), 0.1, reliable=False).disagreement_p() == 1.0


def test_table_words():
    assert dc.table_verdict(["agree", "agree"]) == "agree"
    assert dc.table_verdict(["agree", "inconclusive"]) == "inconclusive"
    assert dc.table_verdict(["inconclusive", "disagree"]) == "disagree"
    assert dc.table_verdict([]) == "inconclusive"


def test_the_reproductions_claims_keep_their_level_with_two_seeds():
    """The reproduction's verdict (compare/studies/shared/common.py) on a seed mean of 2 seeds of no effect:
    "reproduced" at most at ALPHA_SIGN; the former "2 se" rule said so ~15 % of the time."""
    from compare.observables.stats import seed_mean
    from compare.studies.shared.common import verdict
    rng = np.random.default_rng(19)
    words = [verdict(seed_mean(list(rng.standard_normal(2))), ">0") for _ in range(TRIALS_CLAIM)]
    assert sum(w.startswith("reproduced") for w in words) <= binomial_bound(TRIALS_CLAIM, dc.ALPHA_SIGN)
    assert any(w.startswith("inconclusive") for w in words)
    strong = verdict(seed_mean([5.0, 5.2, 4.9]), ">0", paper=10.0)
    assert strong.startswith("reproduced but weaker")
    assert verdict(seed_mean([0.01, -0.02, 0.0, 0.01]), "=0", floor=0.5).startswith("reproduced")
    assert verdict(seed_mean([0.01, -0.02, 0.0, 0.01]), ">0", paper=2.0) == "not reproduced"
