"""Fig. 1a: asymmetric shear (v_s = 0.2): the paper shows the configuration after 80 000 steps, with ⟨θ⟩ > 0."""
from __future__ import annotations

from .shared.common import Context, single_scene_plan
from .shared.plan import Plan, Runs
from .shared.shear_heap import heap_section

TITLE = "Fig. 1a — asymmetric shear (v_s = 0.2)"
CLAIM = ("Paper: after 80 000 steps (0.8 cm of wall travel) the surface slope has grown and fluctuates around a "
         "non-zero value (θ > 0, rising towards the upward-moving right wall). We read the runs at that step and over "
         "the analysis window after the build-up (from 3 cm of travel).")
SCENE = "asym-shear"
ENGINES = ("reference", "yade-hm", "yade-lee")
PAPER_STEP = 80000
# the exact-Eq. (1) YADE hook runs ~80 000 particle-steps/s: it runs the paper's 80 000 steps (one seed),
# averaged over the second half; the other engines run the preset's 6 cm of wall travel
SLOW = {"run.steps": PAPER_STEP, "observables.transient_steps": PAPER_STEP // 2}


def settings(quick: bool) -> tuple[tuple[int, ...], dict, dict]:
    """Seeds, overrides of every engine, overrides of the slow exact-Eq. (1) YADE hook (one seed)."""
    if quick:
        return (1,), {"run.travel": 0.4, "observables.transient_travel": 0.2}, {"run.steps": 5000,
                                                                                "observables.transient_steps": 2500}
    return (1, 2, 3, 4), {}, SLOW


def plan(quick: bool) -> Plan:
    return single_scene_plan(SCENE, ENGINES, *settings(quick))


def analyse(ctx: Context, runs: Runs) -> str:
    return heap_section(ctx, runs, "fig1a", CLAIM, PAPER_STEP, jam_wall="left", build_up_movie=True)
