"""Reproduce the paper: every study's runs in both engines, then one report with its figures.

``python3 -m compare reproduce --out DIR [--quick] [--report-dir DIR] [--workers 2]`` runs the jobs of every
study's plan in :mod:`compare.studies` (finished runs in DIR are reused, so an interrupted reproduction restarts
where it stopped), then hands each study's analysis the runs of that same plan and writes ``REPRODUCTION.md``
and ``figures/`` into the report directory (default: DIR).
``--report beyond`` does the same for the studies beyond the paper and writes ``BEYOND.md``.
Runs that fail (e.g. a blow-up of a variant beyond the integrator's stability) are listed in the report; the
exit status is 0 once the report is written, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from contextlib import ExitStack
from pathlib import Path

from compare.commands import reproduce as add_arguments
from reference.commandline import BadInput
from compare.execution.jobs import execute
from compare.measured import hook_cost
from compare.studies import BEYOND, STUDIES
from compare.studies.shared.common import Context
from compare.studies.shared.plan import Runs
from reference.outputs import RunIncomplete, read_meta
from reference.ownership import check_replaceable, remove_output, write_manifest, writer_lock
from reference.scenes import cap_report_line

EXIT_OK = 0


def log(message: str) -> None:
    print(f"[reproduce {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def selected(only: list[str] | None, report: str = "paper") -> list:
    studies = REPORTS[report][0]
    if not only:
        return studies
    names = {s.__name__.rsplit(".", 1)[-1]: s for s in studies}
    unknown = sorted(set(only) - set(names))
    if unknown:
        raise BadInput(f"unknown study {unknown[0]!r} (choose from {', '.join(names)})")
    return [names[n] for n in only]


def main(args) -> int:
    """``python3 -m compare reproduce``: exit 0 once the report is written; bad input raises (exit 2). The runs
    directory and a separate report directory are each held by their writer lock throughout."""
    with ExitStack() as held:
        for path in dict.fromkeys(p for p in (args.out, args.report_dir) if p is not None):
            held.enter_context(writer_lock(path, "--out" if path == args.out else "--report-dir"))
        return reproduce(args)


def reproduce(args) -> int:
    """Run the selected studies' plans, then analyse each plan's runs into the report (the body of :func:`main`)."""
    studies = selected(args.only, args.report)
    report_name, title = REPORTS[args.report][1:]
    for flag, path in (("--out", args.out), ("--report-dir", args.report_dir)):
        if path is not None and path.exists() and not path.is_dir():
            raise BadInput(f"{flag} {path} is a file; give a directory")
    report_dir = args.report_dir or args.out
    figures = report_dir / "figures"
    check_replaceable(figures, "--report-dir figures")  # before the runs, not after them
    started = time.perf_counter()
    plans = [study.plan(args.quick) for study in studies]  # each study's runs, declared once
    jobs = [j for plan in plans for j in plan.jobs]
    log(f"{len(studies)} studies, {len(set(jobs))} runs ({'quick' if args.quick else 'full'}) in {args.out}")
    report = execute(jobs, args.out, args.workers, log)
    run_seconds = accumulated_run_seconds(Path(args.out), time.perf_counter() - started)
    for outcome in report.failed:
        log(f"FAILED {outcome.job.engine}/{outcome.job.law} {outcome.job.scene} {outcome.job.label} "
            f"seed {outcome.job.seed}: {outcome.message}")
    if report.failed:
        log(f"{len(report.failed)} run(s) not complete; finished runs are kept in {args.out}: the same command "
            "runs only those again")
    if figures.exists():
        remove_output(figures)  # only what an earlier report wrote (checked above)
    ctx = Context(report_dir, figures, args.quick)
    sections = []
    for study, plan in zip(studies, plans):
        log(f"analysing {study.TITLE}")
        body = study.analyse(ctx, Runs(plan, Path(args.out)))
        tail = "".join(f"\n\n{t}" for t in section_failures(plan, report.failed))
        sections.append(f"## {study.TITLE}\n\n{body}{tail}")
    text = header(args, jobs, run_seconds, time.perf_counter() - started, report.failed, title) + \
        "\n\n".join(sections)
    report_dir.mkdir(parents=True, exist_ok=True)
    if figures.exists():
        write_manifest(figures, f"python3 -m compare reproduce --report {args.report}")
    (report_dir / report_name).write_text(text + "\n")
    log(f"report: {report_dir / report_name} ({time.perf_counter() - started:.0f} s in all, "
        f"{len(report.failed)} runs failed: listed in the report)")
    return EXIT_OK


def accumulated_run_seconds(out: Path, seconds: float) -> float:
    """Wall-clock spent running jobs into ``out``, summed over invocations (a restart reuses earlier runs)."""
    path = out / "reproduce-timing.json"
    try:
        earlier = json.loads(path.read_text())["run_seconds"] if path.exists() else 0.0
    except (ValueError, KeyError, TypeError):  # a timing record cut short: the earlier time is unknown
        earlier = 0.0
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"run_seconds": earlier + seconds}))
    return earlier + seconds


REPORTS = {"paper": (STUDIES, "REPRODUCTION.md", "Reproduction of Lee (1993), *Heap formation in granular media*"),
           "beyond": (BEYOND, "BEYOND.md", "Beyond Lee (1993): the order of the μ_pw transition, a heaping map, "
                                           "the drift of the sheared heap")}


def failure_line(outcome) -> str:
    """One failed run, as the report lists it: engine/law scene `label` seed N: the message's last part."""
    j = outcome.job
    return f"- {j.engine}/{j.law} {j.scene} `{j.label}` seed {j.seed}: {outcome.message.split(': ', 2)[-1]}"


def section_failures(plan, failed: list) -> list[str]:
    """The paragraph a study's section ends with when runs of its plan failed (none otherwise): a section states
    what its table lacks, not only the report's header."""
    own = set(plan.jobs)
    mine = [o for o in failed if o.job in own]
    if not mine:
        return []
    return [f"{len(mine)} run(s) of this section failed and are left out of it:\n"
            + "\n".join(map(failure_line, mine))]


def header(args, jobs: list, run_seconds: float, total_seconds: float, failed: list, title: str) -> str:
    mode = "quick (one seed, short runs, fewer points)" if args.quick else "full"
    flag = "" if args.report == "paper" else f" --report {args.report}"
    capped = cap_report_line()
    lines = [
        f"# {title}",
        "",
        *([capped, ""] if capped else []),
        f"Produced by `/usr/bin/python3 -m compare reproduce{flag} --out {args.out}{' --quick' if args.quick else ''}` "
        f"({mode}) on {platform.node() or 'this machine'}: {len(set(jobs))} runs taking {run_seconds / 60:.1f} min of "
        f"wall-clock in this command with {args.workers} parallel tasks (summed over restarts; this invocation "
        f"{total_seconds / 60:.1f} min).",
        f"The runs' own compute: {run_cost_minutes(jobs, args.out):.0f} core-minutes (each run's share of its "
        "vectorised batch's wall-clock, summed).",
        "",
    ]
    lines += PAPER_PROTOCOL if args.report == "paper" else BEYOND_PROTOCOL
    if failed:
        lines += ["", f"**{len(failed)} run(s) failed**; their table cells show '—':"]
        lines += [failure_line(o) for o in failed]
    return "\n".join(lines) + "\n\n"


def run_cost_minutes(jobs: list, root: Path) -> float:
    """Core-minutes of the finished runs: each run's batch wall-clock divided by the batch's members."""
    total = 0.0
    for j in set(jobs):
        try:
            meta = read_meta(j.run_dir(root))
        except RunIncomplete:
            continue
        total += float(meta.get("wall_clock_s") or 0.0) / max(int(meta.get("batch_size") or 1), 1)
    return total / 60.0


BEYOND_PROTOCOL = [
    "Engine: the reference solver of Eq. (1) with the paper's Gear predictor–corrector, batched (many systems in "
    "one vectorised step; each system's series are those of its solo run, bit for bit). Options are the defaults "
    "unless a section says otherwise: disc mass, literal F_n, total ds. Every table states its window (steps, "
    "seconds, cm of travel or cycles); values are mean ± standard error over seeds.",
]
PAPER_PROTOCOL = [
        "Engines: the reference solver of Eq. (1) with the paper's Gear predictor–corrector; YADE 2023.02a with "
        "its native Hertz–Mindlin law (parameters mapped from Eq. (1), a different model: radius-dependent "
        "stiffness, δ^1/4 damping, truncated incremental shear spring, F_n ≥ 0); YADE with the exact Eq. (1) "
        f"through a per-step hook (up to {hook_cost().slowdown:.0f}× slower than native, compare/BENCHMARKS.md: "
        "one seed, the paper's run lengths, "
        "single-configuration figures only; the engines' agreement is measured in TIER1.md and XVAL.md). "
        "Options are the defaults unless a "
        "section says otherwise: disc mass, literal F_n, total ds.",
        "",
        "Protocol: shear runs last 6 cm of sidewall travel whatever v_s, and their averages start after 3 cm (the "
        "heap builds over about 2.5 cm); vibrated runs last 40 cycles, averaged over cycles 10–40. Every table "
        "states its window (steps, seconds, cm or cycles). ⟨θ⟩ comes with its drift over the window (a seed "
        "'drifts' when the slope of θ(t) differs from 0 by more than 2 standard errors) and with a second surface "
        "estimator (highest disc vs material per column; vibrated beds use the stroboscopic material surface, "
        "compare/observables/heap.py). Values are mean ± standard error over seeds (n = seeds; one seed: its own "
        "blocked error).",
        "",
        "Verdicts: **reproduced** (the paper's sign holds at 2 SE; *but weaker/stronger by X* when the paper gives "
        "a value and ours differs from it by more than 2 SE), **not reproduced** (the opposite sign at 2 SE, or "
        "zero within 2 SE where 2 SE is below the paper's effect — then the section says whether it is a model "
        "property and why), **inconclusive** (with the smallest effect, 2 SE, the runs could have detected). A "
        "claimed zero is an equivalence test: reproduced when |value| + 2 SE is below the size that does not "
        "matter (2° for an angle, one radius for a height), not reproduced when |value| − 2 SE is above it.",
]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python3 -m compare.reproduce", description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))
