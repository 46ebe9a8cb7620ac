"""Seeds sized by power: how many seeds a table's undecided rows need, and what they cost.

From the runs so far (K seeds), each row of a table (:class:`compare.crossval.decision.RowTest`) has a difference
d and a standard error se that shrinks as 1/√K (paired: s_d/√K; Welch: both sides' seed spreads, each /√K). The
difference planned for is the observed one shrunk by its standard error, Δ = max(|d| − se, 0) (:func:`planned`):
an observed |d| overstates a true difference near zero by about one se, and planning for it would chase seeds
that noise alone asked for (the first rounds would size an equivalence for Δ = |d| ≈ se and need many times the
seeds it does at Δ = 0); as the seeds grow, se shrinks and Δ tends to |d|. With that Δ and the spread as the
truth, the row's verdict at K' seeds comes with these probabilities (the estimate's error read as Student's t
with K' − 1 dof, se' = se·√(K/K')):

* *agree* (:func:`agree_probability`, when Δ < the floor δ): the TOST bound passes on both sides,
  P = F((δ − |Δ|)/se' − t_{1−α}) − F((−δ − |Δ|)/se' + t_{1−α}), α = :data:`~compare.crossval.decision.
  ALPHA_EQUIVALENCE`; every bin of a profile must pass, so a profile needs the most seeds of its bins;
* *disagree* (:func:`disagree_probability`, when Δ ≥ δ): the t-test at the strictest level Holm can give the row
  (:data:`~compare.crossval.decision.ALPHA_FAMILY` / (rows · bins)) flags it, P = 1 − F(t_{1−α/2} − |Δ|/se');
  one bin beyond the floor suffices, so a profile needs the fewest seeds of those bins.

:func:`seeds_to_decide` is the smallest K' at which that probability reaches :data:`~compare.crossval.decision.
POWER`. It is an estimate: the pilot's spread is itself noisy (with 6 seeds
its se is ~30 % off), so a sizing runs in rounds — at most doubling the seeds per round, re-estimating after each
(:func:`next_seeds`) — and a row whose |d| sits at its floor needs seeds without bound: it is reported with the
seeds it would need, not chased. tests/test_power.py measures how often a row sized this way is decided.

Cost: the core-minutes of finished runs from their meta.json (each run's share of its vectorised batch's
wall-clock, :func:`core_minutes`); a set's cost per seed is what its runs so far took.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

from compare.crossval import decision as dc
from compare.observables.stats import t_quantile, t_sf
from reference.outputs import read_meta

UNBOUNDED = math.inf
MOST_SEEDS = 100000  # no estimate beyond this (a row whose |d| is at its floor)


def cdf(x: float, dof: float) -> float:
    """P(T <= x), Student's t with ``dof``."""
    return 1.0 - t_sf(x, dof)


def agree_probability(delta: float, se: float, dof: float, floor: float,
                      alpha: float = dc.ALPHA_EQUIVALENCE) -> float:
    """P(TOST passes) for a true difference ``delta`` estimated with error ``se`` (``dof``), floor ``floor``."""
    t = t_quantile(1.0 - alpha, dof)
    return max(0.0, cdf((floor - abs(delta)) / se - t, dof) - cdf((-floor - abs(delta)) / se + t, dof))


def disagree_probability(delta: float, se: float, dof: float, alpha_two_sided: float) -> float:
    """P(the two-sided t-test at ``alpha_two_sided`` flags a true difference ``delta``), its far tail ignored."""
    return t_sf(t_quantile(1.0 - alpha_two_sided / 2.0, dof) - abs(delta) / se, dof)


def seeds_for(probability: Callable[[float, float], float], seeds_now: int, se_now: float,
              power: float = dc.POWER) -> float:
    """The smallest K' >= 2 with probability(se', K' − 1) >= power, se' = se_now·√(seeds_now/K'); inf when not by
    :data:`MOST_SEEDS` or for an unusable error (a zero error needs no more seeds than now)."""
    if not (math.isfinite(se_now) and se_now >= 0):
        return UNBOUNDED
    if se_now == 0:
        return float(max(seeds_now, 2))

    def enough(k: int) -> bool:
        return probability(se_now * math.sqrt(seeds_now / k), k - 1.0) >= power

    low, high = 2, 2
    while not enough(high):
        if high >= MOST_SEEDS:
            return UNBOUNDED
        low, high = high, min(2 * high, MOST_SEEDS)
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (low, mid) if enough(mid) else (mid, high)
    return float(high if not enough(low) else low)


def seeds_to_decide(test: dc.RowTest, seeds_now: int, n_rows: int, power: float = dc.POWER,
                    alpha_family: float = dc.ALPHA_FAMILY, alpha_equivalence: float = dc.ALPHA_EQUIVALENCE) -> float:
    """Seeds per side at which the row would be decided with probability ``power`` (see the module docstring);
    inf when it cannot be estimated (an unreliable row, an unusable error) or not within :data:`MOST_SEEDS`."""
    if not test.reliable or not test.differences or any(not d.usable for d in test.differences):
        return UNBOUNDED
    bins = len(test.differences)
    beyond = [d for d in test.differences if planned(d) >= test.floor]
    if beyond:
        alpha = alpha_family / (n_rows * bins)
        return min(seeds_for(lambda se, dof, d=d: disagree_probability(planned(d), se, dof, alpha), seeds_now, d.se,
                             power) for d in beyond)
    return max(seeds_for(lambda se, dof, d=d: agree_probability(planned(d), se, dof, test.floor, alpha_equivalence),
                         seeds_now, d.se, power) for d in test.differences)


def planned(d: dc.Difference) -> float:
    """The difference a sizing plans for: the observed |d| shrunk by its standard error, never below zero."""
    return max(abs(d.value) - d.se, 0.0)


def next_seeds(seeds_now: int, needed: Sequence[float], most: int) -> int:
    """Seeds of the next round: the largest of ``needed`` that ``most`` allows (rows needing more are not chased),
    at most twice ``seeds_now`` (the estimate is re-made after each round), at least ``seeds_now``."""
    reachable = [k for k in needed if k <= most]
    if not reachable:
        return seeds_now
    return max(seeds_now, min(math.ceil(max(reachable)), 2 * seeds_now, most))


def core_minutes(run_dirs) -> float:
    """Core-minutes of finished runs: each run's wall-clock divided by the members of its vectorised batch
    (YADE runs are batches of one), from meta.json."""
    total = 0.0
    for d in run_dirs:
        meta = read_meta(d)
        total += float(meta.get("wall_clock_s") or 0.0) / max(int(meta.get("batch_size") or 1), 1)
    return total / 60.0
