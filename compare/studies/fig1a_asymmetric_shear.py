"""Fig. 1a: the configuration after 80 000 steps of asymmetric shear (v_s = 0.2); the paper: ⟨θ⟩ > 0."""
from __future__ import annotations

from .common import (Context, fmt, label_of, over_seeds, runs_by_engine, sign_verdict, single_scene_jobs, table,
                     theta_windows)
from compare.figures import heap_angle_series

from .plots import configurations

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
    runs = runs_by_engine(ctx, SCENE, ENGINES, *settings(ctx.quick))
    rows = []
    for e in ENGINES:
        finals = over_seeds([float(s["heap_angle"][-1]) for _, s in runs[e]])
        paper = over_seeds([theta_windows(s, m["scene"])["paper"] for m, s in runs[e]])
        steps = int(runs[e][0][1]["step"][-1]) if runs[e] else 0
        rows.append([label_of(e), str(steps), fmt(finals, unit="°"), fmt(paper, unit="°"), sign_verdict(paper, ">0")])
    fig1 = ctx.figure("fig1a_configurations.png")
    configurations([(label_of(e), runs[e][0][1]) for e in ENGINES if runs[e]], fig1)
    fig2 = ctx.figure("fig1a_theta.png")
    heap_angle_series({label_of(e): [s for _, s in runs[e]] for e in ENGINES if runs[e]}, fig2)
    return "\n\n".join([
        "Paper: after 80 000 steps the surface slope has grown and fluctuates around a non-zero value (θ > 0, "
        "rising towards the upward-moving right wall).",
        table(["engine", "steps", "θ at the end", "⟨θ⟩ last 5000 steps", "θ > 0?"], rows),
        f"![configurations]({ctx.link(fig1)})", f"![theta]({ctx.link(fig2)})"])
