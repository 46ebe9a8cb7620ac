"""compare/reproduction/XVAL.md: every preset's questions (:mod:`compare.crossval.presets`) as tables, a summary
matrix of the default six, the seeds each table needed and why it stopped, a figure of the headline differences
against their floors, and — when LAMMPS's questions were asked — the three engines' matrix ("Three engines")."""
from __future__ import annotations

import math
from pathlib import Path

from compare.crossval import power
from compare.crossval.comparison import RULE_TEXT, Comparison, fmt, overall_text
from compare.crossval.decision import ALPHA_EQUIVALENCE, ALPHA_FAMILY, t_quantile
from compare.crossval.presets import PresetResult
from compare.crossval.questions import LAMMPS_QUESTIONS, PRESET_SETS, Answer
from compare.crossval.report import verdict_cell
from compare.plotting import label_points
from reference.scenes import cap_report_line

# The rows a table is read for (the mission's heap angle and phase-resolved wall forces; for the sheared presets the
# mean wall forces); the summary counts every row.
HEADLINE = ("heap_angle", "c(phi)", "f_s(phi)", "fs_net", "fs_cos", "F_left_x", "F_left_y", "F_right_x",
            "F_right_y", "F_bottom_y")

# What each question asks, in the report's words; the four integrator tables are one question (the integrator
# and the time step), LAMMPS's two another (the third engine). Key -> (group, the group's name in the title, its
# sentence in the report's introduction).
INTEGRATOR = ("the integrator", "**integrator** — the reference's Eq. (1), Gear against leapfrog at the paper's dt "
              "and at dt/2, and each integrator at dt against dt/2")
LAMMPS = ("the third engine (LAMMPS)", "**lammps-engine** — the reference's Eq. (1) + leapfrog with the truncated "
          "shear history against LAMMPS's Eq. (1), one model up to LAMMPS's radius classes, so these must agree; "
          "**lammps-vs-yade-native** — LAMMPS against YADE's native Hertz–Mindlin")
QUESTION_WORDS = {
    "engine": ("the engine", "**engine** — the reference's Eq. (1) + leapfrog against YADE's Eq. (1) (the hook), "
                             "the same dynamics by tier 1, so these must agree"),
    "law": ("the law", "**law** — the reference's Eq. (1) + leapfrog against YADE's native Hertz–Mindlin"),
    "integrator": INTEGRATOR, "integrator-half": INTEGRATOR, "leapfrog-dt": INTEGRATOR, "gear-dt": INTEGRATOR,
    "lammps-engine": LAMMPS, "lammps-vs-yade-native": LAMMPS,
}
COUNT_WORDS = ("No", "One", "Two", "Three", "Four")


def asked_words(keys) -> tuple[str, str]:
    """The report's title phrase and introduction for the questions ``keys`` asked (in their order), e.g. for the
    default six: 'the engine, the law and the integrator' and 'Three questions per preset, ...'."""
    groups = list(dict.fromkeys(QUESTION_WORDS[k] for k in keys))
    names = [g[0] for g in groups]
    title = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    count = COUNT_WORDS[len(groups)] if len(groups) < len(COUNT_WORDS) else str(len(groups))
    intro = (f"{count} question{'s' if len(groups) != 1 else ''} per preset, asked as tables of two run sets from "
             "the same packings (compare/crossval/questions.py): " + "; ".join(g[1] for g in groups) + ".")
    return title, intro
# The three engines' view: the question of each pair of engines and its column title, and the rows read from it
# (the heap angle; the phase-resolved shear wall force of the vibrated presets, the sheared ones' mean wall forces).
THREE_ENGINES = (("law", "reference vs YADE native"), ("lammps-engine", "reference (truncated history) vs LAMMPS"),
                 ("lammps-vs-yade-native", "LAMMPS vs YADE native"))
THREE_ENGINE_ROWS = (("heap_angle", "θ"), ("f_s(phi)", "f_s(φ)"), ("F_left_y", "F_left,y"), ("F_right_y", "F_right,y"))

MODEL_CAUSES = ("radius-dependent stiffness (kno ∝ sqrt(R*): ±20 % over the radii), damping ∝ δ^¼ (restitution "
                "matched at 20 cm/s only), incremental truncated shear with kso·sqrt(δ) ≈ 5× Lee's k_s, F_n ≥ 0")
# Which part of the native model is expected to act on which observable: candidate mechanisms behind a law-table
# difference (the engine table rules out the engines); which one dominates is not separated by these runs.
MECHANISMS = (
    "⟨θ⟩ and the moving walls' vertical forces: the shear spring. Eq. (1) builds a contact's shear force as k_s "
    "times the *total* tangential displacement since the contact began, capped at μ F_n; the native spring is "
    "incremental, truncated at the cap (Cundall–Strack) and ~5× stiffer (kso·sqrt(δ) ≈ 5e4 dyn/cm at "
    "δ = 3e-3 cm vs k_s = 1e4). A disc sliding along a moving wall reaches the wall's Coulomb cap μ_pw F_n after a "
    "fifth of the slip, so the walls drag harder for the same normal force, and the bottom carries what the drag "
    "pulls down (F_bottom_y + F_left_y + F_right_y = W on time average).",
    "Kinetic energy and coordination: the normal damping and the shear law. The δ^¼ damping is matched to Lee's "
    "restitution at 20 cm/s only (Lee's e grows with impact speed, Mindlin's does not), and the stiffer truncated "
    "shear spring dissipates more of the drive's work at sliding contacts; a layer with less kinetic energy is "
    "denser and holds more contacts, so the two rows move together.",
    "Centre-of-mass height and the packing profile: the normal stiffness. kno ∝ sqrt(R*) is Lee's k_n only for "
    "the mean pair; small discs are softer, large ones stiffer (±20 %), which shifts the packing fraction by a few "
    "1e-4, far below the floors; a packing-profile row that differs is the surface (a heap of another slope fills "
    "the top bins differently).",
)


def counts(c: Comparison) -> str:
    """'a agree, i inconclusive, d disagree' of a table."""
    return ", ".join(f"{len(c.names(v))} {v}" for v in ("agree", "inconclusive", "disagree"))


def needs_text(answer: Answer, name: str) -> str:
    """The seeds an undecided row would need ('~N seeds', 'unbounded' when its |A − B| sits at the floor)."""
    k = answer.needs.get(name)
    if k is None:
        return ""
    return "no estimate (unreliable error)" if not math.isfinite(k) else f"~{math.ceil(k)} seeds"


def question_section(answer: Answer) -> list[str]:
    """One question's table with its seeds, pairing, failed runs and why its seeds stopped."""
    q, c = answer.question, answer.table
    a, b = PRESET_SETS[q.a].label, PRESET_SETS[q.b].label
    head = [f"### {q.title}", "", f"A = {a}, B = {b}; seeds 1–{answer.seeds}."]
    if c is None:
        return head + ["", "No table: fewer than two complete runs on a side. " + "; ".join(answer.failed), ""]
    lines = head + [f"Differences {c.pairing}; window: {c.window}."]
    if answer.failed:
        lines.append(f"Failed runs (left out with their pair): {'; '.join(answer.failed)}.")
    lines += c.selection
    if c.names("inconclusive"):
        lines.append(f"Seeds stopped at {answer.seeds}: {answer.stop or 'no round left'}.")
    lines += ["", "| observable | A | B | A − B | se_c | r | bound | detectable | floor | verdict | to decide |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in c.rows:
        corr = f"{r.correlation:.2f}" if r.correlation is not None else "—"
        lines.append(f"| {r.name} [{r.unit}] | {fmt(r.a, 0)} | {fmt(r.b, 0)} | {fmt(r.difference, 0)} | "
                     f"{fmt(r.se_combined, 0)} | {corr} | {fmt(r.bound, 0)} | {fmt(r.detectable, 0)} | "
                     f"{fmt(r.threshold, 0)} | {verdict_cell(r.verdict)} | {needs_text(answer, r.name)} |")
    lines += ["", f"{counts(c)}: **{overall_text(c)}**.", ""]
    return lines


def row_of(c: Comparison | None, name: str):
    return next((r for r in c.rows if r.name == name), None) if c is not None else None


def summary_cell(answer: Answer) -> str:
    """One cell of the summary matrix: the heap angle's and the phase profile's words, the counts, the seeds."""
    c = answer.table
    if c is None:
        return "no table"
    words = []
    for name, short in (("heap_angle", "θ"), ("f_s(phi)", "f_s(φ)"), ("c(phi)", "c(φ)")):
        r = row_of(c, name)
        if r is not None:
            words.append(f"{short} {verdict_cell(r.verdict)}")
    tally = "/".join(str(len(c.names(v))) for v in ("agree", "inconclusive", "disagree"))
    return f"{'; '.join(words)} ({tally}; {answer.seeds} seeds)"


def summary(results: list[PresetResult]) -> list[str]:
    """The matrix of presets × the questions asked, and the shares of decided rows counted over all of them
    (the three engines' headline rows have their own matrix too: :func:`three_engines`)."""
    keys = list(results[0].asked.answers)
    lines = ["| preset | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    for res in results:
        lines.append(f"| {res.label} | " + " | ".join(summary_cell(res.asked.answers[k]) for k in keys) + " |")
    tables = [res.asked.answers[k].table for res in results for k in keys if res.asked.answers[k].table is not None]
    rows = [r for c in tables for r in c.rows]
    open_rows = [r for r in rows if r.verdict == "inconclusive"]
    heap = [row_of(c, "heap_angle") for c in tables if row_of(c, "heap_angle") is not None]
    profiles = [r for c in tables for r in c.rows if r.name in ("c(phi)", "f_s(phi)")]
    decided = lambda rs: sum(r.verdict != "inconclusive" for r in rs)
    lines += ["", "Cells: the heap angle's and the phase profiles' verdicts, then agree/inconclusive/disagree "
              "rows and the seeds. "
              f"Of {len(rows)} rows in {len(tables)} tables, {len(open_rows)} ({100 * len(open_rows) / max(len(rows), 1):.0f} %) "
              f"are inconclusive; the heap angle is decided in {decided(heap)} of {len(heap)} tables, c(φ) and "
              f"f_s(φ) in {decided(profiles)} of {len(profiles)} rows."]
    return lines


def time_step_findings(results: list[PresetResult]) -> list[str]:
    """What the time-step and integrator tables say per preset: is the paper's dt converged for YADE's leapfrog?"""
    lines = []
    for res in results:
        ans = res.asked.answers
        words = []
        for key, what in (("leapfrog-dt", "leapfrog dt vs dt/2"), ("gear-dt", "Gear dt vs dt/2"),
                          ("integrator", "Gear vs leapfrog at dt"), ("integrator-half", "at dt/2")):
            c = ans[key].table if key in ans else None
            if c is None:
                continue
            heads = [row_of(c, n) for n in ("heap_angle", "f_s(phi)") if row_of(c, n) is not None]
            words.append(f"{what}: " + ", ".join(f"{r.name} {r.verdict}" for r in heads) + f" ({counts(c)})")
        if not words:  # none of the integrator's tables asked of this preset
            continue
        lines.append(f"- **{res.label}**: {'; '.join(words)}. {leapfrog_verdict(ans.get('leapfrog-dt'))}.")
    return lines


def leapfrog_verdict(answer: Answer | None) -> str:
    """What the leapfrog dt-vs-dt/2 table says for YADE (which steps with leapfrog at the paper's dt)."""
    c = answer.table if answer is not None else None
    if c is None:
        return "Leapfrog at dt against dt/2 not compared"
    bad = c.names("disagree")
    if bad:
        return f"Leapfrog at the paper's dt differs from dt/2 in {', '.join(bad)}: YADE needs dt/2 there"
    heads = [n for n in ("heap_angle", "f_s(phi)", "c(phi)") if row_of(c, n) is not None]
    converged = [n for n in heads if row_of(c, n).verdict == "agree"]
    open_ = [n for n in heads if row_of(c, n).verdict != "agree"]
    text = (f"Leapfrog at the paper's dt is converged for {', '.join(converged)} (equivalent to dt/2)"
            if converged else "No row shows leapfrog at the paper's dt to differ from dt/2")
    return text + (f"; undecided: {', '.join(open_)}" if open_ else "")


def native_distance(results: list[PresetResult]) -> list[str]:
    """Where YADE's native law agrees with / differs from the reference Eq. (1), per preset (law tables)."""
    lines = []
    for res in results:
        c = res.asked.answers["law"].table if "law" in res.asked.answers else None
        if c is None:
            continue
        bad = "; ".join(f"{r.name} by {fmt(r.difference, 0).strip()} {r.unit} (± {fmt(r.se_combined, 0).strip()})"
                        for r in c.rows if r.verdict == "disagree") or "nothing"
        lines.append(f"- **{res.label}**: disagrees in {bad}; agrees in {', '.join(c.names('agree')) or 'nothing'}; "
                     f"undecided: {', '.join(c.names('inconclusive')) or 'nothing'}.")
    return lines


def three_engine_cell(answer: Answer | None) -> str:
    """One cell of the three engines' matrix: the verdicts of :data:`THREE_ENGINE_ROWS` in ``answer``'s table."""
    if answer is None:
        return "not asked"
    if answer.table is None:
        return "no table"
    words = [f"{short} {verdict_cell(row_of(answer.table, name).verdict)}" for name, short in THREE_ENGINE_ROWS
             if row_of(answer.table, name) is not None]
    return f"{'; '.join(words) or 'no headline row'} ({answer.seeds} seeds)"


def three_engines(results: list[PresetResult]) -> list[str]:
    """The section "Three engines": per preset the heap angle's and the wall forces' verdicts of the reference,
    YADE's native law and LAMMPS against each other; none when no LAMMPS question was asked."""
    lammps = {q.key for q in LAMMPS_QUESTIONS}
    if not any(k in lammps for res in results for k in res.asked.answers):
        return []
    lines = ["## Three engines", "",
             "The reference's Eq. (1), YADE's native Hertz–Mindlin and LAMMPS's Eq. (1) (`compare lammps run`: "
             "the truncated shear history, LAMMPS's one, and a Hertz stiffness per radius class), each pair from "
             "the same packings. *reference (truncated history) vs LAMMPS* is one model in two engines (the "
             "radius classes move a pair's stiffness by ≤ 0.2 %, a wall's by ≤ 1 %): anything but agree there is "
             "an engine's fault or too few seeds. *LAMMPS vs YADE native* differs by the native model's "
             "departures from Eq. (1) (below) but the truncation of the shear spring, which both have. Cells: "
             "the heap angle's and the wall-force rows' verdicts (f_s(φ) for the vibrated presets, the moving "
             "walls' vertical forces for the sheared ones), the seeds; the full tables are in each preset's "
             "section.", "",
             "| preset | " + " | ".join(title for _, title in THREE_ENGINES) + " |",
             "|---|" + "---|" * len(THREE_ENGINES)]
    for res in results:
        lines.append(f"| {res.label} | "
                     + " | ".join(three_engine_cell(res.asked.answers.get(k)) for k, _ in THREE_ENGINES) + " |")
    return lines + [""]


def row_count(c: Comparison, r) -> str:
    """What a row's interval rests on: 'n=6 pairs' (paired per packing) or 'n=4/3 seeds' (A/B, unpaired)."""
    if r.paired:
        return f"n={r.pairs} pairs"
    sides = [getattr(c, f"values_{s}").get(r.name) for s in "ab"]
    return "n=" + "/".join(str(len(v.per_run) or 1) if v is not None else "?" for v in sides) + " seeds"


def forest(results: list[PresetResult], path: Path) -> Path | None:
    """Heap angle and the headline wall-force row of every table: A − B with its 90 % interval (the TOST's,
    ± t_{0.95,ν} se_c), in units of the row's floor, against the ±1 band of 'agree'; beside each point the pairs
    (or seeds) it rests on."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    entries = []
    for res in results:
        for a in res.asked.answers.values():
            c = a.table
            other = row_of(c, "f_s(phi)") or row_of(c, "F_left_y")
            entries.append((f"{res.label}: {a.question.key}", row_of(c, "heap_angle"), other, c))
    if not entries:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.28 * len(entries) + 1.7), sharey=True)
    for ax, k, title in ((axes[0], 1, "⟨θ⟩"), (axes[1], 2, "f_s(φ) worst bin (vibrated) or F_left_y (sheared)")):
        for y, entry in enumerate(entries):
            r = entry[k]
            if r is None or not math.isfinite(r.se_combined) or not r.threshold > 0:
                continue
            half = t_quantile(1 - ALPHA_EQUIVALENCE, r.dof) * r.se_combined if r.dof >= 1 else math.nan
            colour = {"agree": "tab:green", "disagree": "tab:red"}.get(r.verdict, "tab:grey")
            ax.errorbar(r.difference / r.threshold, y, xerr=half / r.threshold, fmt="o", color=colour, ms=3)
            label_points(ax, [r.difference / r.threshold], [y], [row_count(entry[3], r)])
        ax.axvspan(-1, 1, color="tab:green", alpha=0.08)
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlabel(f"(A − B) / floor (dimensionless)\nbar: {1 - 2 * ALPHA_EQUIVALENCE:.0%} t-interval, "
                      f"± t({1 - ALPHA_EQUIVALENCE:g}, ν) × s.e. of A − B", fontsize=8)
        ax.set_title(title, fontsize=9)
    axes[0].set_yticks(range(len(entries)))
    axes[0].set_yticklabels([e[0] for e in entries], fontsize=7)
    axes[0].invert_yaxis()
    fig.suptitle("Tier 2: green inside the band = agree (TOST), red = disagree, grey = inconclusive; "
                 "n: the packings paired (or seeds A/B) behind each bar", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_xval_table(results: list[PresetResult], report_dir: Path, command: str) -> Path:
    """Write REPORT_DIR/XVAL.md (and REPORT_DIR/figures/xval_forest.png) from the presets answered so far."""
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    core = {res.label: power.core_minutes([d for ds in res.asked.dirs.values() for d in ds]) for res in results}
    figure = forest(results, report_dir / "figures" / "xval_forest.png")
    capped = cap_report_line()
    title, intro = asked_words(results[0].asked.answers)
    lines = [f"# Tier 2 on every preset: {title}, each with seeds sized by power", "",
             *([capped, ""] if capped else []),
             f"Generated by `{command}` ({sum(r.minutes for r in results):.0f} min wall-clock on this 2-core machine; "
             f"{sum(r.cpu_minutes for r in results):.0f} CPU-minutes in this invocation, runs and analysis; runs "
             "found complete in --out are reused). The runs took "
             f"{sum(core.values()):.0f} core-minutes (each run's share of its batch's wall-clock, from its meta.json: "
             + "; ".join(f"{k}: {v:.0f}" for k, v in core.items()) + ").", "",
             intro, "",
             f"Verdicts (compare/crossval/decision.py, floors in compare/crossval/tolerances.py): *agree* when the "
             f"equivalence test shows |A − B| below the floor (TOST at {ALPHA_EQUIVALENCE:.0%}: the bound "
             "|A − B| + t se_c within it); *disagree* when |A − B| is beyond the floor and shown non-zero by a "
             f"t-test at the level Holm's rule gives it, {ALPHA_FAMILY:.0%} family-wise per table; *inconclusive* "
             f"otherwise. {RULE_TEXT[0].upper() + RULE_TEXT[1:]}. Differences are paired per packing (se_c from the "
             "per-packing differences, ν = pairs − 1; r: their correlation); a run that failed is left out with its "
             "pair, and its table lists it with a selection check: the other side's heap angle on the packings "
             "dropped against its mean on those kept (compare/crossval/comparison.py: selection_check).", "",
             "Seeds by power (compare/crossval/power.py): each preset starts from a pilot and grows in rounds; a "
             "row's seeds to decide are estimated from the runs so far (the seeds at which its TOST bound, or its "
             "Holm-level t-test, would pass with 80 % probability were the present difference and spread the "
             "truth), at most doubling per round, within the preset's budget of core-minutes and seeds "
             "(compare/crossval/presets.py). 'to decide' gives that estimate for each undecided row.", "",
             "## Summary", ""] + summary(results) + [""]
    if figure is not None:
        lines += [f"![headline differences against their floors](figures/{figure.name})", ""]
    lines += three_engines(results)
    steps, native = time_step_findings(results), native_distance(results)
    if steps:
        lines += ["## The time step and the integrator", ""] + steps + [""]
    if native:
        lines += ["## The native law's distance from Eq. (1)", "", "From the law tables below:", ""] + native + \
            ["", f"The native model differs from Eq. (1) by: {MODEL_CAUSES}. Where each is expected to act:", ""] + \
            [f"- {m}" for m in MECHANISMS] + [""]
    for res in results:
        p, cfg = res.preset, res.settings
        lines += [f"## {p.label}", "", f"{cfg.n} discs, {cfg.steps} steps at the paper's dt; {p.note}; pilot "
                  f"{p.pilot} seeds, budget {p.budget.core_minutes:g} core-minutes and at most "
                  f"{p.budget.max_seeds} seeds" + (f" (caps: {', '.join(f'{k} {v}' for k, v in p.budget.caps.items())})"
                                                   if p.budget.caps else "")
                  + f"; the runs took {core[p.label]:.1f} core-minutes; this invocation {res.minutes:.1f} min."
                  + ("" if res.heap_compared else " Heap angle not compared (too few cycles)."), ""]
        for answer in res.asked.answers.values():
            lines += question_section(answer)
    path = report_dir / "XVAL.md"
    path.write_text("\n".join(lines))
    return path
