"""Fig. 1c: both sidewalls move down at 1.0 cm/s; after 50 000 steps a heap peaked in the middle."""
from __future__ import annotations

from .common import (Context, fmt, label_of, over_seeds, runs_by_engine, sign_verdict, single_scene_jobs, table,
                     theta_windows)
from compare.figures import heap_angle_series

from .plots import configurations

TITLE = "Fig. 1c — symmetric shear, configuration after 50 000 steps"
SCENE, ENGINES = "sym-shear", ("reference", "yade-hm", "yade-lee")


def settings(quick: bool):
    return ((1,), {"run.steps": 15000}, {"run.steps": 5000}) if quick else ((1, 2, 3), {}, {})


def jobs(quick: bool) -> list:
    return single_scene_jobs(SCENE, ENGINES, *settings(quick))


def analyse(ctx: Context) -> str:
    runs = runs_by_engine(ctx, SCENE, ENGINES, *settings(ctx.quick))
    rows = []
    for e in ENGINES:
        final = over_seeds([float(s["heap_angle"][-1]) for _, s in runs[e]])
        recent = over_seeds([theta_windows(s, m["scene"])["paper"] for m, s in runs[e]])
        rows.append([label_of(e), fmt(final, unit="°"), fmt(recent, unit="°"), sign_verdict(recent, ">0")])
    fig1, fig2 = ctx.figure("fig1c_configurations.png"), ctx.figure("fig1c_theta.png")
    configurations([(label_of(e), runs[e][0][1]) for e in ENGINES if runs[e]], fig1)
    heap_angle_series({label_of(e): [s for _, s in runs[e]] for e in ENGINES if runs[e]}, fig2)
    return "\n\n".join([
        "Paper: the downward flow along both walls merges in the centre and rises to the top: a heap peaked in "
        "the middle. θ here is the peaked-pile angle (atan s_left − atan s_right)/2, > 0 for a heap.",
        table(["engine", "θ at the end", "⟨θ⟩ last 5000 steps", "heap?"], rows),
        f"![configurations]({ctx.link(fig1)})", f"![theta]({ctx.link(fig2)})"])
