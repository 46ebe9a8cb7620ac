"""Fig. 1c: both sidewalls move down at 1.0 cm/s; after 50 000 steps a heap peaked in the middle."""
from __future__ import annotations

from .common import Context, fmt, job, label_of, load, over_seeds, sign_verdict, table, theta_windows
from .plots import configurations, theta_series

TITLE = "Fig. 1c — symmetric shear, configuration after 50 000 steps"
SCENE, ENGINES = "sym-shear", ("reference", "yade-hm", "yade-lee")


def settings(quick: bool):
    return ((1,), {"run.steps": 15000}, {"run.steps": 5000}) if quick else ((1, 2, 3), {}, {})


def jobs(quick: bool) -> list:
    seeds, common, slow = settings(quick)
    return [job(e, SCENE, s, common) for e in ENGINES[:2] for s in seeds] + [job("yade-lee", SCENE, seeds[0], slow)]


def analyse(ctx: Context) -> str:
    seeds, common, slow = settings(ctx.quick)
    runs = {e: [r for r in (load(ctx, job(e, SCENE, s, slow if e == "yade-lee" else common))
                            for s in (seeds[:1] if e == "yade-lee" else seeds)) if r] for e in ENGINES}
    rows = []
    for e in ENGINES:
        final = over_seeds([float(s["heap_angle"][-1]) for _, s in runs[e]])
        recent = over_seeds([theta_windows(s, m["scene"])["paper"] for m, s in runs[e]])
        rows.append([label_of(e), fmt(final, unit="°"), fmt(recent, unit="°"), sign_verdict(recent, ">0")])
    fig1, fig2 = ctx.figure("fig1c_configurations.png"), ctx.figure("fig1c_theta.png")
    configurations([(label_of(e), runs[e][0][1]) for e in ENGINES if runs[e]], fig1)
    theta_series({label_of(e): [s for _, s in runs[e]] for e in ENGINES if runs[e]}, fig2)
    return "\n\n".join([
        "Paper: the downward flow along both walls merges in the centre and rises to the top: a heap peaked in "
        "the middle. θ here is the peaked-pile angle (atan s_left − atan s_right)/2, > 0 for a heap.",
        table(["engine", "θ at the end", "⟨θ⟩ last 5000 steps", "heap?"], rows),
        f"![configurations]({ctx.link(fig1)})", f"![theta]({ctx.link(fig2)})"])
