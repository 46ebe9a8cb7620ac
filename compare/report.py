"""Markdown report of a cross-validation: settings, tables, figures, and which differences are model or engine."""
from __future__ import annotations

import math
from pathlib import Path

from compare import figures
from compare.comparison import Comparison, fmt
from compare.tolerances import TRAJECTORY_HORIZON


def markdown_table(c: Comparison) -> str:
    lines = [f"A = `{c.label_a}`, B = `{c.label_b}`; window: {c.window}", "",
             "| observable | A ± se | B ± se | A − B | se_c | allowed | verdict | note |",
             "|---|---|---|---|---|---|---|---|"]
    for r in c.rows:
        a = fmt(r.a, 0) + ("" if not math.isfinite(r.a_se) else f" ± {fmt(r.a_se, 0)}")
        b = fmt(r.b, 0) + ("" if not math.isfinite(r.b_se) else f" ± {fmt(r.b_se, 0)}")
        lines.append(f"| {r.name} [{r.unit}] | {a} | {b} | {fmt(r.difference, 0)} | {fmt(r.se_combined, 0)} | "
                     f"{fmt(r.allowed, 0)} | {'agree' if r.ok else '**DISAGREE**'} | {r.note} |")
    lines.append("")
    lines.append(f"Overall: **{'all agree' if c.agree else 'disagree'}**.")
    return "\n".join(lines)


def classification(c: Comparison) -> str:
    if not c.differences:
        return "The two sides have the same set-up: any difference is round-off."
    model = [t for k, t in c.differences if k == "model"]
    engine = [t for k, t in c.differences if k == "engine"]
    scene = [t for k, t in c.differences if k == "scene"]
    out = []
    if model:
        out.append("*Model differences* (law and law options): " + "; ".join(model) + ".")
    if engine:
        out.append("*Engine differences* (implementation and time integration): " + "; ".join(engine) + ".")
    if scene:
        out.append("*Scene differences*: " + "; ".join(scene) + ".")
    return "\n".join(out)


def write_report(result: dict, out: Path) -> Path:
    """Write OUT/report.md and OUT/figures/*.png; returns the report's path."""
    out = Path(out)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    runs, cfg, law = result["runs"], result["settings"], result["law"]
    labels = {"ref-tier2": "reference lee1993+gear5", "ref-c2c": f"reference {law}+leapfrog", "yade": f"YADE {law}"}
    figs = [figures.configurations([runs[k][0] for k in labels], [labels[k] + f" (seed {runs[k][0].meta.get('seed')})"
                                                                   for k in labels], fig_dir / "configurations.png"),
            figures.heap_angle_series({labels[k]: runs[k] for k in labels}, fig_dir / "heap_angle.png")]
    if "c(phi)" in result["tier2"].values_a:
        values = {labels["ref-tier2"]: result["tier2"].values_a, labels["ref-c2c"]: result["engine"].values_a,
                  labels["yade"]: result["tier2"].values_b}
        figs.append(figures.phase_profiles(values, fig_dir / "phase_profiles.png"))
    t = result.get("timing", {})
    lines = [f"# Cross-validation: {result['scene']} ({law})", "",
             f"- discs: {cfg['n']}; steps: {cfg['steps']}; seeds: {', '.join(map(str, cfg['seeds']))}; "
             f"transient excluded: {cfg['transient']} steps; quick: {result['quick']}",
             f"- scene overrides (both engines): `{cfg['overrides']}`",
             f"- packings: `packings/seed*.npz` (one per seed, shared by all engines)",
             f"- wall-clock: packings {t.get('packings_s', 0):.0f} s, runs {t.get('runs_s', 0):.0f} s", "",
             "Error bars: seed means with the standard error from the seed spread (never less than the runs' own "
             "block/cycle errors combined); tolerances and their derivations: `compare/tolerances.py`.", "",
             "## Engine comparison (code-to-code: same law, both leapfrog)", "", markdown_table(result["engine"]), "",
             classification(result["engine"]), "",
             "## Tier 2: reference Eq. (1) + Gear vs YADE", "", markdown_table(result["tier2"]), "",
             classification(result["tier2"]), ""]
    if law == "hertz-mindlin":
        lines += ["The native Hertz-Mindlin law is a different model from Eq. (1) (radius-dependent kno, damping ∝ "
                  "δ^¼, kso·sqrt(δ), truncated incremental shear, F_n ≥ 0): differences in the tier-2 table beyond "
                  "those of the engine table are model differences.", ""]
    traj = result.get("trajectory")
    if traj is not None:
        lines += [f"## Trajectories of the first seed (engine pair, first {TRAJECTORY_HORIZON} steps; "
                  "reported, not part of the verdict)", "",
                  "The tier-1 tolerances are derived for the 30-disc tier-1 box (tests/test_xval_tier1.py); in a "
                  "larger chaotic packing the divergence can exceed them without any error in either engine.", "",
                  markdown_table(traj), ""]
    lines += ["## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figs] + [""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
