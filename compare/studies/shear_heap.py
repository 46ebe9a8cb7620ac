"""Shared analysis of the single-configuration shear figures (Fig. 1a, Fig. 1c): θ table and two figures."""
from __future__ import annotations

from compare.figures import heap_angle_series

from .common import Context, fmt, label_of, over_seeds, runs_by_engine, sign_verdict, table, theta_windows
from .plots import configurations


def heap_section(ctx: Context, name: str, scene: str, engines, settings, claim: str, question: str) -> str:
    """The paper's claim, a table of θ at the end and over the last 5000 steps per engine (seed means, with the
    verdict on θ > 0), the final configurations side by side and θ(t)."""
    runs = runs_by_engine(ctx, scene, engines, *settings)
    rows = []
    for e in engines:
        final = over_seeds([float(s["heap_angle"][-1]) for _, s in runs[e]])
        recent = over_seeds([theta_windows(s, m["scene"])["paper"] for m, s in runs[e]])
        steps = int(runs[e][0][1]["step"][-1]) if runs[e] else 0
        rows.append([label_of(e), str(steps), fmt(final, unit="°"), fmt(recent, unit="°"), sign_verdict(recent, ">0")])
    fig1, fig2 = ctx.figure(f"{name}_configurations.png"), ctx.figure(f"{name}_theta.png")
    configurations([(label_of(e), runs[e][0][1]) for e in engines if runs[e]], fig1)
    heap_angle_series({label_of(e): [s for _, s in runs[e]] for e in engines if runs[e]}, fig2)
    return "\n\n".join([claim, table(["engine", "steps", "θ at the end", "⟨θ⟩ last 5000 steps", question], rows),
                        f"![configurations]({ctx.link(fig1)})", f"![theta]({ctx.link(fig2)})"])
