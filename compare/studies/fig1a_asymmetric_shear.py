"""Fig. 1a: the configuration after 80 000 steps of asymmetric shear (v_s = 0.2); the paper: ⟨θ⟩ > 0."""
from __future__ import annotations

from .common import Context, single_scene_jobs
from .shear_heap import heap_section

TITLE = "Fig. 1a — asymmetric shear, configuration after 80 000 steps"
SCENE = "asym-shear"
ENGINES = ("reference", "yade-hm", "yade-lee")


def settings(quick: bool) -> tuple[tuple[int, ...], dict, dict]:
    """Seeds, overrides of every engine, overrides of the slow exact-Eq. (1) YADE hook (one seed)."""
    if quick:
        return (1,), {"run.steps": 20000}, {"run.steps": 5000}
    return (1, 2, 3), {}, {}


def jobs(quick: bool) -> list:
    return single_scene_jobs(SCENE, ENGINES, *settings(quick))


def analyse(ctx: Context) -> str:
    return heap_section(ctx, "fig1a", SCENE, ENGINES, settings(ctx.quick),
                        "Paper: after 80 000 steps the surface slope has grown and fluctuates around a non-zero "
                        "value (θ > 0, rising towards the upward-moving right wall).", "θ > 0?")
