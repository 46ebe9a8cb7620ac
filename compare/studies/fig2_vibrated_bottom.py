"""Fig. 2: vibrated bottom (A = 0.19 cm, f = 20 Hz), fixed sidewalls: heap, convection, c(φ) and f_s(φ)."""
from __future__ import annotations

from .shared.common import Context
from .shared.plan import Plan, Runs
from .shared.vibration import analyse_vibration, vibration_plan

TITLE = "Fig. 2 — vibrated bottom, fixed sidewalls"
SCENE, ENGINES = "vibrated-bottom", ("reference", "yade-hm", "yade-lee")


def plan(quick: bool) -> Plan:
    return vibration_plan(SCENE, ENGINES, quick)


def analyse(ctx: Context, runs: Runs) -> str:
    return ("Paper: after 16 cycles a heap and convection (down along the sidewalls); c(φ) is smaller while the "
            "plate moves down (0.25 < φ < 0.75); f_s, the vertical force of the right wall on the particles, is "
            "roughly opposite to the plate velocity and larger in magnitude in the upward phase, so the net "
            "shear over a cycle is downward.\n\n" + analyse_vibration(ctx, runs, True, "fig2"))
