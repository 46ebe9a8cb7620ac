"""Time-dependent contact parameters: a scene's ``schedule``, a wall friction ramped during the run.

The value at step k is the piecewise-linear interpolation of the scene's points (``schedule.steps``,
``schedule.values``), held constant after the last point; it is the friction of the step from k to k + 1.
The schema (``reference/scenes/schema.py``) checks the points and derives the steps from cm of travel or
cycles; a scene without a schedule has no ``schedule`` table.
"""
from __future__ import annotations

import numpy as np

# Per scheduled key: the wall columns (left, right, bottom) of the law parameters it sets, and the parameter.
WALL_COLUMNS = {"contact.side.mu": (0, 1), "contact.bottom.mu": (2,)}


def value_at(schedule: dict, step: int) -> float:
    """The scheduled value at ``step`` (steps of the driven phase)."""
    return float(np.interp(step, schedule["steps"], schedule["values"]))


class Schedules:
    """The schedules of B systems run together: which discs' wall parameters each one sets.

    ``scenes``: the B resolved scenes; ``system`` (N,): each disc's system.
    """

    def __init__(self, scenes: list[dict], system: np.ndarray):
        self.of_system = [s.get("schedule") for s in scenes]
        self.targets = [(b, np.ix_(np.flatnonzero(system == b), WALL_COLUMNS[sch["key"]]))
                        for b, sch in enumerate(self.of_system) if sch]

    def __bool__(self) -> bool:
        return bool(self.targets)

    def apply(self, wall_params: dict, step: int) -> None:
        """Set the scheduled friction of step ``step`` in ``wall_params['mu']`` (N, 3), in place."""
        for b, cells in self.targets:
            wall_params["mu"][cells] = value_at(self.of_system[b], step)

    def value(self, b: int, step: int) -> float | None:
        """System b's scheduled value at ``step``; None when it has no schedule."""
        sch = self.of_system[b]
        return None if sch is None else value_at(sch, step)
