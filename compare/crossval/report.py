"""Markdown report of a cross-validation: settings, tables, figures, and which differences are model or engine."""
from __future__ import annotations

import math
import os
from pathlib import Path

from compare.crossval import figures
from compare.crossval.comparison import RULE_TEXT, Comparison, VERDICT_TEXT, fmt, overall_text
from compare.crossval.result import XvalResult
from compare.crossval.tolerances import TRAJECTORY_HORIZON
from reference.scenes import cap_report_line


def markdown_table(c: Comparison) -> str:
    lines = [f"A = `{c.label_a}`, B = `{c.label_b}`; window: {c.window}", "",
             f"Differences {c.pairing or 'unpaired'}. {RULE_TEXT[0].upper() + RULE_TEXT[1:]}.", "",
             *[text for check in c.selection for text in (check, "")],
             "| observable | A ± se | B ± se | A − B | se_c | bound | detectable | floor | verdict | note |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in c.rows:
        lines.append(f"| {r.name} [{r.unit}] | {with_se(r.a, r.a_se)} | {with_se(r.b, r.b_se)} | "
                     f"{fmt(r.difference, 0)} | {fmt(r.se_combined, 0)} | {fmt(r.bound, 0)} | "
                     f"{fmt(r.detectable, 0)} | {fmt(r.threshold, 0)} | {verdict_cell(r.verdict)} | {r.note} |")
    lines.append("")
    lines.append(f"Overall: **{overall_text(c)}**.")
    return "\n".join(lines)


def with_se(x: float, se: float) -> str:
    return fmt(x, 0) + ("" if not math.isfinite(se) else f" ± {fmt(se, 0)}")


def verdict_cell(verdict: str) -> str:
    return f"**{VERDICT_TEXT[verdict]}**" if verdict == "disagree" else VERDICT_TEXT[verdict]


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


def engine_section(c: Comparison | None) -> str:
    """The engine table with its classification, or why there is none."""
    if c is None:
        return "Not run (no reference law+leapfrog set): the engines' equality rests on tier 1 (TIER1.md)."
    return markdown_table(c) + "\n\n" + classification(c)


def packing_text(packings: list[Path], seeds: list[int], out: Path) -> str:
    """The packing files, relative to the report's directory ``out``: one pattern ``DIR/DIGEST-s<seed>.npz`` when
    the seeds' files differ only in their seed, else every file."""
    rel = [os.path.relpath(p, out) for p in packings]
    ends = [f"-s{s}.npz" for s in seeds]
    if len(rel) == len(ends) and all(r.endswith(e) for r, e in zip(rel, ends)):
        stems = {r[: -len(e)] for r, e in zip(rel, ends)}
        if len(stems) == 1:
            return f"`{stems.pop()}-s<seed>.npz`"
    return ", ".join(f"`{r}`" for r in rel)


def write_report(result: XvalResult, out: Path) -> Path:
    """Write OUT/report.md and OUT/figures/*.png; returns the report's path."""
    out = Path(out)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    runs, cfg, law = result.runs, result.settings, result.law
    labels = {"ref-tier2": "reference lee1993+gear5", "ref-c2c": f"reference {law}+leapfrog", "yade": f"YADE {law}"}
    labels = {k: v for k, v in labels.items() if k in runs}
    figs = [figures.configurations([runs[k][0] for k in labels], [labels[k] + f" (seed {runs[k][0].meta.get('seed')})"
                                                                   for k in labels], fig_dir / "configurations.png"),
            figures.heap_angle_series({labels[k]: runs[k] for k in labels}, fig_dir / "heap_angle.png")]
    if "c(phi)" in result.tier2.values_a:
        values = {labels["ref-tier2"]: result.tier2.values_a, labels["yade"]: result.tier2.values_b}
        if result.engine is not None:
            values[labels["ref-c2c"]] = result.engine.values_a
        figs.append(figures.phase_profiles(values, fig_dir / "phase_profiles.png"))
    capped = cap_report_line()
    lines = [f"# Cross-validation: {result.scene} ({law})", "", *([capped, ""] if capped else []),
             f"- discs: {cfg.n}; steps: {cfg.steps}; seeds: {', '.join(map(str, cfg.seeds))}; "
             f"transient excluded: {cfg.transient} steps; quick: {result.quick}",
             f"- scene overrides (both engines): `{cfg.overrides}`",
             f"- packings: {packing_text(result.packings, cfg.seeds, out)} (one per seed, shared by all engines)",
             f"- wall-clock: packings {result.packings_s:.0f} s, runs {result.runs_s:.0f} s", "",
             "Error bars: seed means with the standard error from the seed spread (never less than the runs' own "
             "block/cycle errors combined); tolerances and their derivations: `compare/crossval/tolerances.py`.", "",
             "## Engine comparison (code-to-code: same law, both leapfrog)", "", engine_section(result.engine), "",
             "## Tier 2: reference Eq. (1) + Gear vs YADE", "", markdown_table(result.tier2), "",
             classification(result.tier2), ""]
    if result.failed:
        lines += ["## Runs that failed", "", "Left out with their packing's pair (the tables compare the packings "
                  "that survived on both sides):", ""] + [f"- {f}" for f in result.failed] + [""]
    if result.power:
        lines += ["## Seeds chosen by power", "", "| round | seeds (engine, tier 2) | core-minutes of runs so far | "
                  "minutes | rows still inconclusive |", "|---|---|---|---|---|"]
        lines += [f"| {k} | {', '.join(str(n) for n in h.seeds.values())} | {h.core_minutes:.1f} | {h.minutes:.1f} | "
                  f"{'; '.join(f'{q}: ' + (', '.join(v) or 'none') for q, v in h.undecided.items())} |"
                  for k, h in enumerate(result.power, 1)]
        lines += ["", f"Every engine (reference lee1993+gear5, reference {law}+leapfrog, YADE {law}) ran the same "
                  f"seeds from the same packings; each round's seeds come from the runs so far "
                  "(compare/crossval/power.py).", ""]
    if law == "hertz-mindlin":
        lines += ["The native Hertz-Mindlin law is a different model from Eq. (1) (radius-dependent kno, damping ∝ "
                  "δ^¼, kso·sqrt(δ), truncated incremental shear, F_n ≥ 0): differences in the tier-2 table beyond "
                  "those of the engine table are model differences.", ""]
    traj = result.trajectory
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
