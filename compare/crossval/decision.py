"""The one decision rule of every verdict: Student-t tests of a difference, equivalence, and a table's error rate.

Every verdict of the project — a row of a cross-validation table, a claim of the reproduction, a point of the
beyond-the-paper studies — is one of three words about a difference d = A − B (or an effect d against 0) with
standard error se and ν degrees of freedom, against a floor δ > 0 (the smallest difference that matters, in d's
unit):

* **agree** (an equivalence test, two one-sided t-tests, TOST): both d − δ < 0 and d + δ > 0 are shown at level
  :data:`ALPHA_EQUIVALENCE`, i.e. the (1 − 2α) confidence interval d ± t_{1−α,ν} se lies inside ±δ. Its
  operating characteristic: a true |Δ| = δ is called "agree" with probability ≤ α (exactly α as se → 0 and
  ν → ∞), a larger one less often; at Δ = 0 "agree" needs se ≤ δ / t_{1−α,ν}.
* **disagree**: d ≠ 0 is shown by a two-sided t-test at the level Holm's rule gives the row within its table
  (:func:`holm`, family-wise :data:`ALPHA_FAMILY`), *and* |d| > δ (a significant difference below the floor
  does not matter). Its operating characteristic: a table whose rows all have Δ = 0 says "disagree" with
  probability ≤ :data:`ALPHA_FAMILY`, whatever its number of rows and their correlations (Holm 1979); gating by
  the floor only removes rejections, so it keeps that bound.
* **inconclusive** otherwise, with the smallest difference the row could have seen (:func:`detectable`).

A table **agrees** when every row agrees: an intersection–union test (Berger 1982), so the table's "agree" is
wrong with probability ≤ :data:`ALPHA_EQUIVALENCE` whatever its row count, with no correction. A profile (one
row holding B bins) is treated the same way inside the row: it agrees when every bin does, and its p-value for
"disagree" is Bonferroni's over its bins (B · the smallest p of the bins beyond the floor).

Pairing: when both sides hold runs of the same packings, the difference is formed per packing
(:func:`paired`: d_i = a_i − b_i, se = s_d/√n, ν = n − 1); otherwise the sides are independent
(:func:`unpaired`: Welch–Satterthwaite ν). The one-sided claims of the reproduction (an effect > 0 or < 0) use
:func:`sign_p_value` at :data:`ALPHA_SIGN`.

Pure functions of floats; Student's t from :mod:`compare.observables.stats`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from compare.observables.stats import t_quantile, t_sf

ALPHA_EQUIVALENCE = 0.05  # per row (and per table, by intersection–union): P(agree | |Δ| = floor) ≤ 5 %
ALPHA_FAMILY = 0.01       # per table: P(some row "disagree" | every Δ = 0) ≤ 1 % (Holm)
ALPHA_SIGN = 0.025        # one-sided, per claim of the reproduction: P("reproduced" | effect 0) ≤ 2.5 %
POWER = 0.80              # the detectable difference is flagged with this probability


@dataclass(frozen=True)
class Difference:
    """d = A − B: value and se in the observable's unit, dof ν (math.inf for a known error), how it was formed.

    paired: formed per packing (n pairs); correlation: Pearson r of the pairs (None when unpaired or n < 3).
    """

    value: float
    se: float
    dof: float
    paired: bool = False
    n: int = 0
    correlation: float | None = None

    @property
    def usable(self) -> bool:
        """A finite difference with a finite error and at least one degree of freedom (se = 0: known exactly,
        e.g. two noiseless series)."""
        return (math.isfinite(self.value) and math.isfinite(self.se) and self.se >= 0
                and not math.isnan(self.dof) and self.dof >= 1)

    def z(self, shift: float = 0.0) -> float:
        """(value − shift) / se, ±inf (or 0) for an exactly known difference."""
        x = self.value - shift
        if self.se > 0:
            return x / self.se
        return math.copysign(math.inf, x) if x != 0 else 0.0


def welch_dof(se_a: float, se_b: float, dof_a: float, dof_b: float) -> float:
    """Welch–Satterthwaite degrees of freedom of sqrt(se_a² + se_b²); a side with se = 0 adds none."""
    total = sum(s ** 4 / d for s, d in ((se_a, dof_a), (se_b, dof_b)) if s > 0)
    return math.inf if total == 0 else (se_a ** 2 + se_b ** 2) ** 2 / total


def unpaired(mean_a: float, se_a: float, dof_a: float, mean_b: float, se_b: float, dof_b: float) -> Difference:
    """The difference of two independent estimates (Welch): se = sqrt(se_a² + se_b²), Welch–Satterthwaite ν."""
    if min(dof_a, dof_b) < 1 or not (math.isfinite(se_a) and math.isfinite(se_b)):
        return Difference(mean_a - mean_b, math.nan, math.nan)
    return Difference(mean_a - mean_b, math.hypot(se_a, se_b), welch_dof(se_a, se_b, dof_a, dof_b))


def paired(a: Sequence[float], b: Sequence[float]) -> Difference:
    """The mean per-pair difference of a (n,) and b (n,), pair i being the runs of one packing: se = s_d/√n with
    s_d the (n − 1) standard deviation of a_i − b_i, ν = n − 1; a pair with a non-finite side is dropped whole."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    n = len(a)
    if n < 2:
        return Difference(float(np.mean(a - b)) if n else math.nan, math.nan, math.nan, True, n)
    d = a - b
    r = None
    if n >= 3 and np.std(a) > 0 and np.std(b) > 0:
        r = float(np.corrcoef(a, b)[0, 1])
    return Difference(float(d.mean()), float(d.std(ddof=1) / math.sqrt(n)), float(n - 1), True, n, r)


def zero_p_value(diff: Difference) -> float:
    """Two-sided p-value of Δ = 0 (1 for an unusable difference)."""
    if not diff.usable:
        return 1.0
    return min(1.0, 2.0 * t_sf(abs(diff.z()), diff.dof))


def equivalence_p_value(diff: Difference, floor: float) -> float:
    """TOST p-value of |Δ| ≥ floor: the larger of the two one-sided p-values (1 for an unusable difference)."""
    if not diff.usable:
        return 1.0
    lower = t_sf(diff.z(-floor), diff.dof)    # H0: Δ <= −floor
    upper = t_sf(-diff.z(floor), diff.dof)    # H0: Δ >= +floor
    return max(lower, upper)


def sign_p_value(diff: Difference, sign: float) -> float:
    """One-sided p-value of sign·Δ ≤ 0 (sign +1: the claim Δ > 0; −1: Δ < 0); 1 for an unusable difference."""
    if not diff.usable:
        return 1.0
    return t_sf(sign * diff.z(), diff.dof)


def holm(p_values: Sequence[float], alpha: float = ALPHA_FAMILY) -> list[bool]:
    """Holm's step-down rule: which of m hypotheses to reject so that the family-wise error is ≤ alpha.

    The i-th smallest p (i = 0 .. m−1) is rejected when it and every smaller one satisfy p ≤ alpha / (m − i).
    """
    m = len(p_values)
    rejected = [False] * m
    for rank, k in enumerate(sorted(range(m), key=lambda j: p_values[j])):
        if p_values[k] > alpha / (m - rank):
            break
        rejected[k] = True
    return rejected


def detectable(se: float, dof: float, alpha_two_sided: float, power: float = POWER) -> float:
    """The |Δ| that a two-sided t-test at ``alpha_two_sided`` flags with probability ``power``:
    (t_{1−α/2,ν} + t_{power,ν}) · se, in se's unit (nan for an unusable error)."""
    if not (math.isfinite(se) and dof >= 1):
        return math.nan
    return (t_quantile(1.0 - alpha_two_sided / 2.0, dof) + t_quantile(power, dof)) * se


@dataclass(frozen=True)
class RowTest:
    """What the table rule needs of one row: its differences (one, or one per bin of a profile), its floor in
    their unit, and whether its errors can be trusted (an unreliable row is never decided)."""

    differences: tuple[Difference, ...]
    floor: float
    reliable: bool = True

    def disagreement_p(self) -> float:
        """p-value of "some bin's Δ ≠ 0" over the bins whose |d| exceeds the floor (Bonferroni over the row's
        bins); 1 when no bin exceeds it or the row is unreliable."""
        if not self.reliable:
            return 1.0
        beyond = [zero_p_value(d) for d in self.differences if d.usable and abs(d.value) > self.floor]
        return min(1.0, len(self.differences) * min(beyond)) if beyond else 1.0

    def equivalent(self, alpha: float = ALPHA_EQUIVALENCE) -> bool:
        """Every bin's TOST passes at ``alpha`` (intersection–union: the row's error is ≤ alpha)."""
        return self.reliable and all(equivalence_p_value(d, self.floor) <= alpha for d in self.differences)


def table_verdicts(rows: Sequence[RowTest], alpha_family: float = ALPHA_FAMILY,
                   alpha_equivalence: float = ALPHA_EQUIVALENCE) -> list[str]:
    """One verdict per row of a table ('agree' | 'inconclusive' | 'disagree'), the family-wise rule applied
    across the rows (see the module docstring)."""
    rejected = holm([r.disagreement_p() for r in rows], alpha_family)
    return ["disagree" if rej else "agree" if r.equivalent(alpha_equivalence) else "inconclusive"
            for r, rej in zip(rows, rejected)]


def table_verdict(verdicts: Sequence[str]) -> str:
    """A table's word: 'disagree' if any row disagrees, 'agree' if every row agrees, else 'inconclusive'."""
    if "disagree" in verdicts:
        return "disagree"
    return "agree" if verdicts and all(v == "agree" for v in verdicts) else "inconclusive"


def claim_verdict(diff: Difference, expected: str, floor: float, alpha_sign: float = ALPHA_SIGN,
                  alpha_equivalence: float = ALPHA_EQUIVALENCE) -> str:
    """The reproduction's word for one claim about an effect d (mean ± se over seeds, ν = seeds − 1):
    expected '>0' / '<0': 'reproduced' when the sign is shown one-sided at ``alpha_sign``, 'not reproduced'
    when the opposite sign is shown at ``alpha_sign`` or |Δ| < floor is shown (TOST), else 'inconclusive';
    expected '=0': 'reproduced' when |Δ| < floor is shown (TOST), 'not reproduced' when |Δ| > floor is shown
    one-sided at ``alpha_sign``, else 'inconclusive'."""
    if not diff.usable:
        return "inconclusive"
    if expected == "=0":
        if equivalence_p_value(diff, floor) <= alpha_equivalence:
            return "reproduced"
        beyond = Difference(abs(diff.value) - floor, diff.se, diff.dof)
        return "not reproduced" if sign_p_value(beyond, 1.0) <= alpha_sign else "inconclusive"
    sign = 1.0 if expected == ">0" else -1.0
    if sign_p_value(diff, sign) <= alpha_sign:
        return "reproduced"
    if sign_p_value(diff, -sign) <= alpha_sign or equivalence_p_value(diff, floor) <= alpha_equivalence:
        return "not reproduced"
    return "inconclusive"
