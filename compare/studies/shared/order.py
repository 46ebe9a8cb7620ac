"""The order of a transition as one answer, by the project's decision rule, with a known operating characteristic.

From four readings of the measurements (compare/observables/transition.py), each decided with the helpers of
:mod:`compare.crossval.decision`:

* **bistability** at each point of a sweep (:func:`compare.observables.transition.bistability`: two states
  within runs' block means and across run means, p from the bootstrap of one state), Holm across the points at
  ALPHA_FAMILY = 1 %: P(some point flagged | one state everywhere) ≤ 1 %;
* **hysteresis** (:func:`compare.observables.transition.loop_trend`, the loop area against the ramp rate, frozen
  states left out by the caller): *persists* when a0 > 0 is shown one-sided at ALPHA_SIGN = 2.5 %; *vanishes*
  when a0 < :data:`LOOP_FLOOR` is shown one-sided at ALPHA_SIGN (a loop smaller than the floor may remain);
* **finite size** (:func:`compare.observables.transition.size_fits`, the rise's width against the box width,
  w ∝ W^λ): *sharpens* when λ < 0 is shown one-sided at ALPHA_SIGN; *keeps its width* when |λ| <
  :data:`EXPONENT_FLOOR` is shown (TOST at ALPHA_EQUIVALENCE = 5 %);
* the **width of the rise** (:func:`compare.observables.transition.rise_fit`: a jump excluded at 3σ).

The answer (:func:`order_answer`), first rule that applies:

1. **first order**: a bistable point, or a persisting loop;
2. **smooth crossover (finite size)**: the rise keeps its width as the box widens (no sharp transition in the
   limit);
3. **continuous**: a jump is excluded, the loop vanishes and the rise sharpens with the box;
4. **undetermined at this resolution** otherwise (a missing reading included).

Operating characteristic (tests/test_transition_order.py, synthetic sweeps at the design the study states):
"first order" for a continuous transition needs a false bistable flag (≤ 1 %) or a false persisting loop
(≤ 2.5 %), so P(first order | continuous) ≤ 3.5 % whatever the design; "continuous" for a first-order transition
whose loop is at least LOOP_FLOOR needs the loop shown below it, P ≤ 2.5 %. The rates at which each is called
correctly depend on the design and are measured there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from compare.crossval import decision as dc
from compare.observables.transition import LoopTrend, Rise, SizeFit

FIRST, CONTINUOUS, CROSSOVER, UNDETERMINED = ("first order", "continuous", "smooth crossover (finite size)",
                                              "undetermined at this resolution")
LOOP_FLOOR = 4.0       # deg × μ_pw: the loop of a coexistence of a 10° heap state with a flat one over 0.4 in μ_pw
# a rise whose width w ∝ W^λ has |λ| below this does not sharpen as a transition's rounding does: W^(−1/ν) for a
# continuous one (ν = 1 for 2-D Ising, 4/3 for percolation), W^(−d) for a first-order one
EXPONENT_FLOOR = 0.5


@dataclass(frozen=True)
class OrderAnswer:
    """One of FIRST, CONTINUOUS, CROSSOVER, UNDETERMINED with what each reading said: bistable (the points flagged
    after Holm), loop ('persists' | 'vanishes' | 'cannot tell' | 'not measured'), size ('sharpens' | 'keeps its
    width' | 'cannot tell' | 'not measured'), jump_excluded (None: no rise fit)."""

    word: str
    bistable: tuple
    loop: str
    size: str
    jump_excluded: bool | None


def bistable_points(p_values: dict, alpha: float = dc.ALPHA_FAMILY) -> tuple:
    """The points (keys of ``p_values``: {point: p of its bistability test}) flagged by Holm's rule at ``alpha``."""
    keys = list(p_values)
    return tuple(k for k, rejected in zip(keys, dc.holm([p_values[k] for k in keys], alpha)) if rejected)


def loop_reading(trend: LoopTrend | None, floor: float = LOOP_FLOOR) -> str:
    """'persists' (a0 > 0 shown), 'vanishes' (a0 < floor shown), 'cannot tell', or 'not measured' (no trend)."""
    if trend is None:
        return "not measured"
    if dc.sign_p_value(dc.Difference(trend.a0, trend.se, trend.dof), 1.0) <= dc.ALPHA_SIGN:
        return "persists"
    if dc.sign_p_value(dc.Difference(trend.a0 - floor, trend.se, trend.dof), -1.0) <= dc.ALPHA_SIGN:
        return "vanishes"
    return "cannot tell"


def size_reading(fits: dict[str, SizeFit] | None, floor: float = EXPONENT_FLOOR) -> str:
    """'sharpens' (λ < 0 shown), 'keeps its width' (|λ| < floor shown), 'cannot tell', or 'not measured'."""
    if fits is None:
        return "not measured"
    width = fits["log_width"]
    exponent = dc.Difference(width.slope, width.slope_se, math.inf)
    if dc.sign_p_value(exponent, -1.0) <= dc.ALPHA_SIGN:
        return "sharpens"
    if dc.equivalence_p_value(exponent, floor) <= dc.ALPHA_EQUIVALENCE:
        return "keeps its width"
    return "cannot tell"


def order_answer(rise: Rise | None, bistability_p: dict, trend: LoopTrend | None,
                 fits: dict[str, SizeFit] | None) -> OrderAnswer:
    """The answer of the module docstring from the rise fit, {point: bistability p}, the loop trend and the
    finite-size fits (each may be None or empty where not measured)."""
    flagged = bistable_points(bistability_p) if bistability_p else ()
    loop, size = loop_reading(trend), size_reading(fits)
    excluded = None if rise is None else rise.jump_excluded
    if flagged or loop == "persists":
        word = FIRST
    elif size == "keeps its width":
        word = CROSSOVER
    elif excluded and loop == "vanishes" and size == "sharpens":
        word = CONTINUOUS
    else:
        word = UNDETERMINED
    return OrderAnswer(word, flagged, loop, size, excluded)
