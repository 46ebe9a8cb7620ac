"""⟨θ⟩ against the particle friction μ_pp at v_s = 1.0, for both readings of the printed μ_pw (0.2, 5.0)."""
from __future__ import annotations

import math

import numpy as np

from compare.observables.stats import Estimate

from .shared.common import Context, fmt, label_of, table, verdict
from .shared.plan import Plan, Runs
from .shared.plots import estimates_figure
from .shared.sweeps import estimates, sweep_plan, theta_cells

TITLE = "⟨θ⟩ against the particle friction μ_pp (both readings of μ_pw)"
SWEEP, ENGINES = "sweep-mu-pp", ("reference", "yade-hm")
QUICK_POINTS = ("mu_pw=5.0,mu_pp=0.1", "mu_pw=5.0,mu_pp=0.5")


def plan(quick: bool) -> Plan:
    return sweep_plan(SWEEP, ENGINES, quick, QUICK_POINTS)


def slope(xs, ests) -> Estimate | None:
    """Weighted least-squares slope d⟨θ⟩/dμ_pp with its standard error (errors from the seed spread)."""
    pts = [(x, e) for x, e in zip(xs, ests) if e is not None]
    if len(pts) < 2:
        return None
    x = np.array([p[0] for p in pts])
    y = np.array([p[1].mean for p in pts])
    se = np.array([p[1].se if math.isfinite(p[1].se) and p[1].se > 0 else 1.0 for p in pts])
    w = 1 / se ** 2
    xm = np.sum(w * x) / np.sum(w)
    b = np.sum(w * (x - xm) * y) / np.sum(w * (x - xm) ** 2)
    return Estimate(float(b), float(math.sqrt(1 / np.sum(w * (x - xm) ** 2))), len(pts))


def analyse(ctx: Context, runs: Runs) -> str:
    rows, lines, trend = [], {}, []
    for e, points in estimates(runs).items():
        for mu_pw in (0.2, 5.0):
            items = sorted(((v["overrides"]["contact.particle.mu"], v) for v in points.values()
                            if v["overrides"]["contact.side.mu"] == mu_pw), key=lambda t: t[0])
            if not items:
                continue
            xs, ests = [x for x, _ in items], [v["long"] for _, v in items]
            lines[f"{label_of(e)}, μ_pw = {mu_pw:g}"] = (xs, ests, [v["seeds"] for _, v in items])
            rows += [[label_of(e), f"{mu_pw:g}", f"{x:g}", str(v["seeds"]), *theta_cells(v)] for x, v in items]
            b = slope(xs, ests)
            trend.append([label_of(e), f"{mu_pw:g}", fmt(b, 1, "°"), verdict(b, ">0")])
    figure = estimates_figure(ctx, "theta_vs_mu_pp.png", "theta vs mu_pp",
                             "particle friction μ_pp (dimensionless)", lines)
    return "\n\n".join([
        "Paper: with μ_pw = 0.2 (printed) and v_s = 1.0, ⟨θ⟩ grows with μ_pp (averages over ≈1000 points). "
        "μ_pw = 0.2 is below the Fig. 1b threshold, so we also run the likely intended μ_pw = 5.0. Every point: "
        "6 cm of wall travel (120 000 steps, 6 s); long window from 3 cm of travel; second estimator: the material "
        "surface over the long window.",
        table(["engine", "μ_pw", "μ_pp", "seeds", "⟨θ⟩ paper window", "⟨θ⟩ long window", "⟨θ⟩ second estimator",
               "drifting"], rows),
        "Trend (slope of ⟨θ⟩ in the long window against μ_pp):",
        table(["engine", "μ_pw", "d⟨θ⟩/dμ_pp", "verdict: grows"], trend),
        figure])
