"""The averaging window of a run, in steps, from the scene's resolved window keys.

The schema resolves ``observables.transient_*`` and ``observables.window_*`` (given in steps, cm of wall travel
or cycles) to ``transient_steps`` and ``window_steps``; every time average of a run is over
[transient_steps, transient_steps + window_steps] (to the end of the run when window_steps = 0).
:func:`reference.scenes.drive.describe_steps` states a window in steps, seconds and travel or cycles.
"""
from __future__ import annotations

import math

import numpy as np

from reference.outputs import SERIES_SHAPES
from reference.scenes.drive import drive_frequency

SAMPLED = tuple(k for k, dims in SERIES_SHAPES.items() if dims[0] == "T")  # the arrays with one row per sample


def analysis_window(scene: dict, last_step: int, transient: int | None = None) -> tuple[int, int]:
    """(first, last) step of the averaging window of a run that ended at ``last_step``.

    transient: steps to exclude instead of the scene's (then the window runs to the end). Raises ValueError when
    the transient leaves nothing of the run.
    """
    obs = scene["observables"]
    first = int(obs["transient_steps"] if transient is None else transient)
    length = int(obs["window_steps"]) if transient is None else 0
    last = min(first + length, int(last_step)) if length else int(last_step)
    if first >= last:
        raise ValueError(f"the transient ({first} steps) leaves nothing of a run that ended at step {last_step}")
    return first, last


def first_cycle(scene: dict, step: int) -> int:
    """Index floor(f t) of the first complete drive cycle at or after ``step``."""
    return math.ceil(step * scene["run"]["dt"] * drive_frequency(scene) - 1e-9)


def series_until(series: dict, last: int) -> dict:
    """A shallow copy of ``series`` whose sampled arrays (:data:`SAMPLED`, (T, ...)) stop at step ``last``: what a
    phase average over "the complete cycles of the window" may see when the window ends before the run does."""
    n = int(np.searchsorted(np.asarray(series["step"]), last, side="right"))
    return {k: (v[:n] if k in SAMPLED else v) for k, v in series.items()}
