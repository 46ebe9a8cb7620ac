"""Fig. 1b: ⟨θ⟩ against the sidewall friction μ_pw (μ_pp = 0.2, v_s = 0.2, bottom μ = 0)."""
from __future__ import annotations

from .shared.common import Context, fmt, label_of, table, verdict
from .shared.plan import Plan, Runs
from .shared.plots import estimates_figure
from .shared.sweeps import estimates, sweep_plan, theta_cells

TITLE = "Fig. 1b — ⟨θ⟩ against the sidewall friction μ_pw"
SWEEP, ENGINES, QUICK_POINTS = "sweep-mu-pw", ("reference", "yade-hm"), ("mu_pw=0.5", "mu_pw=5.0")


def plan(quick: bool) -> Plan:
    return sweep_plan(SWEEP, ENGINES, quick, QUICK_POINTS)


def analyse(ctx: Context, runs: Runs) -> str:
    rows, lines = [], {}
    for e, points in estimates(runs).items():
        items = sorted(points.items(), key=lambda kv: kv[1]["overrides"]["contact.side.mu"])
        for window in ("long", "paper"):
            lines[f"{label_of(e)}, {window} window"] = ([v["overrides"]["contact.side.mu"] for _, v in items],
                                                       [v[window] for _, v in items], [v["seeds"] for _, v in items])
        for label, v in items:
            mu = v["overrides"]["contact.side.mu"]
            # "the particles do not move significantly ... a zero angle": no heap builds on the settled surface
            claim = ("no heap builds: ⟨θ⟩ − θ_start ≈ 0", v["built"], "=0") if mu <= 1.0 else \
                ("θ > 0", v["long"], ">0")
            rows.append([label_of(e), f"{mu:g}", str(v["seeds"]), fmt(v["start"], unit="°"), *theta_cells(v),
                         f"{claim[0]}: {verdict(claim[1], claim[2])}"])
    figure = estimates_figure(ctx, "fig1b_theta_vs_mu_pw.png", "theta vs mu_pw",
                             "sidewall friction μ_pw (dimensionless)", lines)
    return "\n\n".join([
        "Paper: for μ_pw = 0.5 and 1.0 the particles hardly move and ⟨θ⟩ = 0; above a threshold μ_pw^c the "
        "angle is finite. Every point: 6 cm of wall travel (600 000 steps, 30 s); windows: *paper* = the last "
        "5000 steps (the paper's ≈5000 points), *long* = from 3 cm of travel to the end (300 000 steps, 15 s); "
        "*second* = the long window with the material surface; errors from the seed-to-seed spread; *drifting* = "
        "seeds whose θ drifts over the long window (slope of 8 block means of 10 τ, Student-t at 5 %; "
        "compare/observables/diagnostics.py).",
        table(["engine", "μ_pw", "seeds", "θ at the start", "⟨θ⟩ paper window", "⟨θ⟩ long window",
               "⟨θ⟩ second estimator", "drifting", "claim and verdict"], rows),
        figure])
