"""⟨θ⟩ against the shear velocity v_s (μ_pw = 5, μ_pp = 0.2): the paper finds it insensitive."""
from __future__ import annotations

from .shared.common import Context, label_of, table, verdict
from .shared.plan import Plan, Runs
from .shared.plots import estimates_figure
from .shared.sweeps import estimates, sweep_plan, theta_cells

TITLE = "⟨θ⟩ against the shear velocity v_s"
SWEEP, ENGINES, QUICK_POINTS = "sweep-v-s", ("reference", "yade-hm"), ("v_s=0.2", "v_s=10.0")
PAPER = {0.1: 25.8, 10.0: 23.6}


def plan(quick: bool) -> Plan:
    return sweep_plan(SWEEP, ENGINES, quick, QUICK_POINTS)


def analyse(ctx: Context, runs: Runs) -> str:
    rows, lines = [], {}
    for e, points in estimates(runs).items():
        items = sorted(((v["overrides"]["walls.right.velocity"][1], v) for v in points.values()), key=lambda t: t[0])
        lines[label_of(e)] = ([x for x, _ in items], [v["long"] for _, v in items],
                              [v["seeds"] for _, v in items])
        rows += [[label_of(e), f"{x:g}", str(v["seeds"]), f"{6.0 / x:g} s", f"{PAPER[x]:.1f}°" if x in PAPER else "",
                  *theta_cells(v), verdict(v["long"], ">0", PAPER.get(x))] for x, v in items]
    figure = estimates_figure(ctx, "theta_vs_v_s.png", "theta vs v_s", "shear velocity v_s (cm/s)", lines,
                              PAPER, log_x=True)
    return "\n\n".join([
        "Paper: ⟨θ⟩ is quite insensitive to v_s: 25.8 at v_s = 0.1 and 23.6 at v_s = 10. Every v_s runs the same "
        "6 cm of wall travel (so the run lasts 6 cm / v_s); the long window starts after 3 cm of travel, past the "
        "build-up at every v_s. Verdict against the paper's value where it gives one.",
        table(["engine", "v_s", "seeds", "run length", "paper", "⟨θ⟩ paper window", "⟨θ⟩ long window",
               "⟨θ⟩ second estimator", "drifting", "verdict"], rows),
        figure])
