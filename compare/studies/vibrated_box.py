"""The whole box vibrates (sidewalls move with the bottom): the paper finds convection but no heap."""
from __future__ import annotations

from .shared.common import Context
from .shared.plan import Plan, Runs
from .shared.vibration import analyse_vibration, vibration_plan

TITLE = "Vibrated box — sidewalls vibrate with the bottom"
SCENE, ENGINES = "vibrated-box", ("reference", "yade-hm")


def plan(quick: bool) -> Plan:
    return vibration_plan(SCENE, ENGINES, quick)


def analyse(ctx: Context, runs: Runs) -> str:
    return ("Paper: the net downward shear and flux near the walls and the convection remain, but no heap forms.\n\n"
            + analyse_vibration(ctx, runs, False, "vibrated_box"))
