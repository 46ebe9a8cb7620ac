"""The whole box vibrates (sidewalls move with the bottom): the paper finds convection but no heap."""
from __future__ import annotations

from .shared.common import Context
from .shared.vibration import analyse_vibration, vibration_jobs

TITLE = "Vibrated box — sidewalls vibrate with the bottom"
SCENE, ENGINES = "vibrated-box", ("reference", "yade-hm")


def jobs(quick: bool) -> list:
    return vibration_jobs(SCENE, ENGINES, quick)


def analyse(ctx: Context) -> str:
    return ("Paper: the net downward shear and flux near the walls and the convection remain, but no heap forms.\n\n"
            + analyse_vibration(ctx, SCENE, ENGINES, False, "vibrated_box"))
