"""Fig. 1c: both sidewalls move down at 1.0 cm/s; after 50 000 steps a heap peaked in the middle."""
from __future__ import annotations

from .shared.common import Context, single_scene_plan
from .shared.plan import Plan, Runs
from .shared.shear_heap import heap_section

TITLE = "Fig. 1c — symmetric shear"
CLAIM = ("Paper: the downward flow along both walls merges in the centre and rises to the top: a heap peaked in the "
         "middle, shown after 50 000 steps (2.5 cm of travel). θ here is the peaked-pile angle (atan s_left − atan "
         "s_right)/2, > 0 for a heap.")
SCENE, ENGINES = "sym-shear", ("reference", "yade-hm", "yade-lee")
PAPER_STEP = 50000


def settings(quick: bool):
    if quick:
        return (1,), {"run.travel": 0.6, "observables.transient_travel": 0.3}, {"run.steps": 5000,
                                                                                "observables.transient_steps": 2500}
    return (1, 2, 3, 4), {}, {"run.steps": PAPER_STEP, "observables.transient_steps": PAPER_STEP // 2}


def plan(quick: bool) -> Plan:
    return single_scene_plan(SCENE, ENGINES, *settings(quick))


def analyse(ctx: Context, runs: Runs) -> str:
    return heap_section(ctx, runs, "fig1c", CLAIM, PAPER_STEP)
