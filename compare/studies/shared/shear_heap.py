"""Shared analysis of the single-configuration shear figures (Fig. 1a, Fig. 1c): θ table and two figures.

Each engine's runs are read twice: at the paper's step (the configuration the paper shows, which lies inside
the heap's build-up) and over the scene's analysis window (after the build-up, in cm of wall travel), with the
drift of θ there, the second surface estimator and, for asymmetric shear, the jam fraction of the column at the
downward-moving wall.
"""
from __future__ import annotations

import numpy as np

from compare.crossval.figures import heap_angle_series
from compare.observables import diagnostics
from compare.observables.windows import analysis_window
from reference.scenes.drive import window_text

from .common import Context, fmt, label_of, over_seeds, table, theta_at, theta_windows, truncated, verdict
from .plan import Runs
from .plots import configurations, movie


def jam_of(series: dict, scene: dict, wall: str) -> float:
    """Jam fraction of the column at ``wall`` over the analysis window (NaN if that wall does not move)."""
    first, last = analysis_window(scene, int(series["step"][-1]))
    column = diagnostics.wall_columns(series, scene, first, last).get(wall)
    return column.jam_fraction if column else float("nan")


def heap_section(ctx: Context, plan_runs: Runs, name: str, claim: str, paper_step: int, jam_wall: str | None = None,
                 build_up_movie: bool = False) -> str:
    """The paper's claim and a table per engine (the keys of a :func:`~.common.single_scene_plan`): θ at the
    paper's step, ⟨θ⟩ over the analysis window with its window, drift, second estimator and verdict (θ > 0);
    configurations at the paper's step and θ(t)."""
    engines = plan_runs.keys()
    runs = {e: plan_runs.of(e) for e in engines}
    rows = []
    for e in engines:
        if not runs[e]:
            rows.append([label_of(e), "not run"] + [""] * 6)
            continue
        windows = [theta_windows(s, m["scene"]) for m, s in runs[e]]
        at_paper = over_seeds([theta_at(s, m["scene"], paper_step) for m, s in runs[e]])
        long, second = over_seeds([w["long"] for w in windows]), over_seeds([w["second"] for w in windows])
        drifting = sum(w["drift"].significant for w in windows)
        m0, s0 = runs[e][0]
        win = window_text(m0["scene"], *analysis_window(m0["scene"], int(s0["step"][-1])))
        jam = (f"; {jam_wall} wall jammed in {100 * np.nanmean([jam_of(s, m['scene'], jam_wall) for m, s in runs[e]]):.0f} %"
               " of the intervals" if jam_wall else "")
        rows.append([label_of(e), str(len(runs[e])), fmt(at_paper, unit="°"), fmt(long, unit="°"), win,
                     f"{drifting} of {len(windows)} seeds drift (t at 5 %){jam}", fmt(second, unit="°"),
                     verdict(long, ">0")])
    fig1, fig2 = ctx.figure(f"{name}_configurations.png"), ctx.figure(f"{name}_theta.png")
    configurations([(f"{label_of(e)} (seed {runs[e][0][0]['seed']})", runs[e][0][0]["scene"],
                     truncated(runs[e][0][1], paper_step)) for e in engines if runs[e]], fig1)
    heap_angle_series({label_of(e): runs[e] for e in engines if runs[e]}, fig2)
    movie_line = []
    if build_up_movie and runs[engines[0]]:
        meta, series = runs[engines[0]][0]
        gif = ctx.figure(f"{name}_build_up.gif")
        until = analysis_window(meta["scene"], int(series["step"][-1]))[0]  # the build-up: up to the window
        part = truncated(series, until)
        movie(gif, f"{label_of(engines[0])}, seed {meta['seed']}", meta, part,
              every=max(1, len(part["snap_step"]) // 60))
        movie_line = [f"The build-up (first seed, {label_of(engines[0])}, up to the analysis window):",
                      f"![build-up]({ctx.link(gif)})"]
    return "\n\n".join([
        claim, table(["engine", "seeds", f"θ at step {paper_step} (paper's)", "⟨θ⟩ analysis window", "window",
                      "stationarity", "⟨θ⟩ second estimator", "verdict: θ > 0"], rows),
        f"Configurations at step {paper_step} (the paper's), first seed of each engine:",
        f"![configurations]({ctx.link(fig1)})", f"![theta]({ctx.link(fig2)})", *movie_line])
