"""Markdown report of a cross-validation: settings, tables, figures, and which differences are model or engine."""
from __future__ import annotations

import math
import os
from pathlib import Path

from compare.crossval import figures
from compare.crossval.comparison import RULE_TEXT, Comparison, VERDICT_TEXT, fmt, overall_text
from compare.crossval.decision import ALPHA_EQUIVALENCE, ALPHA_FAMILY
from compare.crossval.result import XvalResult
from compare.crossval.tolerances import TRAJECTORY_HORIZON
from reference.outputs import read_meta


def markdown_table(c: Comparison) -> str:
    lines = [f"A = `{c.label_a}`, B = `{c.label_b}`; window: {c.window}", "",
             f"Differences {c.pairing or 'unpaired'}. {RULE_TEXT[0].upper() + RULE_TEXT[1:]}.", "",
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


def engine_verdict(c: Comparison | None) -> str:
    return "not run (tier 1 stands for it)" if c is None else f"{verdict_counts(c)}: **{overall_text(c)}**"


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
    lines = [f"# Cross-validation: {result.scene} ({law})", "",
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
    if result.power:
        lines += ["## Seeds chosen by power", "", "| seeds per engine | minutes | rows still inconclusive |", "|---|---|---|"]
        lines += [f"| {h.seeds} | {h.minutes:.1f} | {', '.join(h.undecided) or 'none'} |" for h in result.power]
        lines += ["", f"Every engine (reference lee1993+gear5, reference {law}+leapfrog, YADE {law}) ran the same "
                  f"{len(cfg.seeds)} seeds from the same packings.", ""]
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


# -- the tier-2 table of every preset (compare/reproduction/XVAL.md) -------------------------------------------
MODEL_CAUSES = ("radius-dependent stiffness (kno ∝ sqrt(R*): ±20 % over the radii), damping ∝ δ^¼ (restitution "
                "matched at 20 cm/s only), incremental truncated shear with kso·sqrt(δ) ≈ 5× Lee's k_s, F_n ≥ 0")
# Which part of the native model is expected to act on which observable (the candidate mechanism behind a
# tier-2 difference; the engine table rules out the engines, so what remains in tier 2 beyond it is the model;
# which mechanism dominates is not separated by these runs).
MECHANISMS = (
    "⟨θ⟩ and the moving walls' vertical forces: the shear spring. Eq. (1) builds a contact's shear force as k_s "
    "times the *total* tangential displacement since the contact began, capped at μ F_n; the native spring is "
    "incremental, truncated at the cap (Cundall–Strack) and ~5× stiffer (kso·sqrt(δ) ≈ 5e4 dyn/cm at "
    "δ = 3e-3 cm vs k_s = 1e4). A disc sliding along a moving wall therefore reaches the wall's Coulomb cap "
    "μ_pw F_n after a fifth of the slip: the walls drag harder for the same normal force (the left wall's "
    "F_y/F_x is the measure: with F_x alike, a larger |F_left_y| is a larger drag), and the bottom carries "
    "what the drag pulls down (F_bottom_y + F_left_y + F_right_y = W on time average). For the heap, contacts "
    "that reach the cap sooner and unload at once let the pile yield at a lower slope (the reproduction's "
    "plateau at v_s = 0.2 is ~16° against 20–22°).",
    "Kinetic energy and coordination: the normal damping and the shear law. The δ^¼ damping is matched to Lee's "
    "restitution at 20 cm/s only (Lee's e grows with impact speed, Mindlin's does not), and the stiffer truncated "
    "shear spring dissipates more of the drive's work at sliding contacts; a layer with less kinetic energy is "
    "denser and holds more contacts, so the two rows move together. F_n ≥ 0 (no attraction) would act the other "
    "way on the coordination (attraction keeps near-zero overlaps closed), so it is not what raises it; which of "
    "damping and shear lowers the energy is not separated by these runs.",
    "Centre-of-mass height and the packing profile: the normal stiffness. kno ∝ sqrt(R*) is Lee's k_n only for "
    "the mean pair; small discs are softer, large ones stiffer (±20 %): overlaps, and so the packing fraction, "
    "are expected to shift by a few 1e-4, far below the floors. A packing-profile row that disagrees (its worst "
    "bin is named in the run's report) is the surface: a heap of another slope fills the top bins differently.",
)


PROTOCOL = (
    "Protocols (compare/crossval/xval.py, ALL_PRESETS): power comes from seeds, not from longer windows. The seed spread of "
    "a time mean is a property of the packing: at asym-shear, v_s = 10 (YADE hertz-mindlin against reference "
    "Eq. (1)) se_c(⟨θ⟩) was 1.57° with 4 seeds over 3 cm of travel and 1.02° with 10 seeds over 21 cm, i.e. "
    "2.3° per seed either way (F_left_y: 537 and 546 dyn per seed), so a 7× longer window bought nothing. Shear "
    "presets therefore run at v_s = 10 cm/s (stationary, 12 000 steps for the scenes' 6 cm of travel, window the "
    "last 3 cm) with as many seeds as the budget allows; sym-shear runs its own 1 cm/s over 3 cm with 6 seeds and "
    "the vibrated presets the preset's 40 cycles in a 4 cm box with 7–10 seeds, each with both YADE laws. Floors "
    "(compare/crossval/tolerances.py): ⟨θ⟩ 2°, coordination 0.1, mean wall forces 0.1 W, f_s(φ) per bin 0.1 W, f_s summaries 0.05 W, kinetic energy "
    "10 % of the mean, centre-of-mass height 0.02 cm, packing fraction per bin 0.02.")


def xval_rows(c: Comparison) -> list[str]:
    """One markdown line per row: observable, A, B, A − B, se_c, equivalence bound, detectable, floor, verdict."""
    return [f"| {r.name} [{r.unit}] | {fmt(r.a, 0)} | {fmt(r.b, 0)} | {fmt(r.difference, 0)} | "
            f"{fmt(r.se_combined, 0)} | {fmt(r.bound, 0)} | {fmt(r.detectable, 0)} | {fmt(r.threshold, 0)} | "
            f"{verdict_cell(r.verdict)} |"
            for r in c.rows]


def short(x: float) -> str:
    return fmt(x, 0).strip()


def native_distance(results: list[XvalResult]) -> list[str]:
    """Where YADE's native law agrees with / differs from the reference Eq. (1), per preset (tier-2 rows)."""
    lines = []
    for r in results:
        if r.law != "hertz-mindlin":
            continue
        c = r.tier2
        bad = [row for row in c.rows if row.verdict == "disagree"]
        text = "; ".join(f"{row.name} by {short(row.difference)} {row.unit} (± {short(row.se_combined)})"
                         for row in bad) or "nothing"
        open_ = ", ".join(f"{row.name} (bound {short(row.bound)} against {short(row.threshold)})"
                          for row in c.rows if row.verdict == "inconclusive")
        lines.append(f"- **{r.label}**: disagrees in {text}; agrees in {', '.join(c.names('agree')) or 'nothing'}; "
                     f"undecided: {open_ or 'nothing'}.")
    return lines


def verdict_counts(c: Comparison) -> str:
    """'a agree, i inconclusive, d disagree' of a table."""
    return ", ".join(f"{len(c.names(v))} {v}" for v in ("agree", "inconclusive", "disagree"))


def run_core_minutes(run_dirs) -> float:
    """Core-minutes of finished runs: each run's wall-clock divided by the members of its vectorised batch
    (YADE runs are batches of one)."""
    total = 0.0
    for d in run_dirs:
        meta = read_meta(d)
        total += float(meta.get("wall_clock_s") or 0.0) / max(int(meta.get("batch_size") or 1), 1)
    return total / 60.0


def write_xval_table(results: list[XvalResult], report_dir: Path, command: str) -> Path:
    """Write REPORT_DIR/XVAL.md: per preset and YADE law the tier-2 rows, the engine verdict, seeds, wall-clock
    and CPU minutes."""
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    total = sum(r.minutes for r in results)
    cpu = sum(r.cpu_minutes for r in results)
    dirs = {r.label: {d for ds in r.dirs.values() for d in ds} for r in results}
    by_preset = {label: run_core_minutes(ds) for label, ds in dirs.items()}
    lines = ["# Tier 2 on every preset: reference Eq. (1) + Gear against YADE (both laws)", "",
             f"Generated by `{command}` ({total:.0f} min wall-clock on this 2-core machine, shared with other work"
             f"; {cpu:.0f} CPU-minutes in this invocation, runs and analysis; runs found complete from an earlier "
             f"invocation into the same --out are reused). The runs themselves took "
             f"{sum(by_preset.values()):.0f} core-minutes (each run's share of its batch's wall-clock, from its "
             "meta.json: " + "; ".join(f"{label}: {m:.0f}" for label, m in by_preset.items()) + "). "
             "A = reference lee1993+gear5, "
             "B = YADE. Verdicts (compare/crossval/decision.py, floors in compare/crossval/tolerances.py): *agree* "
             f"when the equivalence test shows |A − B| below the floor (TOST at {ALPHA_EQUIVALENCE:.0%}: the bound "
             "|A − B| + t se_c within it); *disagree* when |A − B| is beyond the floor and shown non-zero by a "
             f"t-test at the level Holm's rule gives it, {ALPHA_FAMILY:.0%} family-wise per table; *inconclusive* "
             "otherwise. Differences are paired per packing where both sides ran the same packings (se_c and dof "
             "from the per-packing differences), else Welch; each table says which.", "", PROTOCOL, ""]
    for r in results:
        cfg = r.settings
        lines += [f"## {r.label} — YADE {r.law}", "",
                  f"{len(cfg.seeds)} seeds, {cfg.n} discs, {cfg.steps} steps; {r.note}; "
                  f"window: {r.tier2.window}; {r.minutes:.1f} min, {r.cpu_minutes:.1f} CPU-min. "
                  f"Engine table (same law, both leapfrog): {engine_verdict(r.engine)}. Differences "
                  f"{r.tier2.pairing or 'unpaired'}.", "",
                  "| observable | A | B | A − B | se_c | bound | detectable | floor | verdict |",
                  "|---|---|---|---|---|---|---|---|---|"] + xval_rows(r.tier2) + [
                  "", f"Tier 2 ({verdict_counts(r.tier2)}): **{overall_text(r.tier2)}**.", ""]
    lines += ["## The native law's distance from Eq. (1)", "",
              "From the tier-2 tables of YADE hertz-mindlin above (the engine tables separate the engines' own "
              "differences from the model's):", ""] + native_distance(results) + [
              "", f"The native model differs from Eq. (1) by: {MODEL_CAUSES}. Where each acts:", ""] + [
              f"- {m}" for m in MECHANISMS] + [""]
    path = report_dir / "XVAL.md"
    path.write_text("\n".join(lines))
    return path
