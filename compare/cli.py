"""Command line of the comparison harness: ``/usr/bin/python3 -m compare COMMAND`` (every command is in ``--help``).

* ``runs A B`` or ``runs --a DIR... --b DIR...``: compare two runs or two sets of runs (seeds) and print the table.
* ``xval SCENE [--law L] [--seeds K] [--quick] [--steps N] [--out DIR]``: make packings, run the scene in the
  reference and in YADE from them, compare, print the tables and write a report with figures.
* ``demo``: YADE against the reference on the vibrated bottom, seeds by power until the heap angle and the phase
  profiles are decided (a few minutes; :mod:`compare.crossval.demo`).

Exit status of ``runs`` and ``xval``: 0 every row agrees (each could have detected a difference of its floor),
1 any row disagrees (or a run failed), 2 bad or incomplete input, 3 inconclusive (none disagrees, some rows'
errors are too large or unreliable to decide; more seeds or longer windows decide them). Progress goes to
stderr, tables to stdout.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from compare import commands
from reference.commandline import BadInput
from reference.arguments import integer, number, output_path
from reference.commandline import OneLineParser, guarded, interrupt_on_sigterm, writable
from reference.outputs import RunIncomplete, set_differences
from reference.ownership import OutputRefused, writer_lock
from reference.scenes import CAP_VARIABLE, SceneError, load_scene, parse_override, step_cap

if TYPE_CHECKING:  # the commands import the cross-validation only when they run
    from compare.crossval.result import XvalResult


def imported_on_first_use(name: str):
    """Module ``name``, executed when one of its attributes is first read (importlib's LazyLoader) unless it
    is imported already: the commands use it, the parser does not, and it imports SciPy."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


comparison = imported_on_first_use("compare.crossval.comparison")

EXIT_OK, EXIT_DISAGREE, EXIT_BAD_INPUT, EXIT_INCONCLUSIVE = 0, 1, 2, 3
# The keys of compare.crossval.questions.QUESTIONS, repeated so that the parser imports no SciPy (tests check that
# they agree): xval-all asks the first six (PRESET_QUESTIONS) unless --questions names others (the LAMMPS ones).
XVAL_QUESTIONS = ("engine", "law", "integrator", "integrator-half", "leapfrog-dt", "gear-dt", "lammps-engine",
                  "lammps-vs-yade-native")
DEFAULT_XVAL_QUESTIONS = XVAL_QUESTIONS[:6]
EXIT_OF = {"agree": EXIT_OK, "disagree": EXIT_DISAGREE, "inconclusive": EXIT_INCONCLUSIVE}


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python3 -m compare", description=__doc__.splitlines()[0],
                                epilog="exit status (runs, xval, demo): 0 all agree, 1 any disagrees, 2 bad input, "
                                       "3 inconclusive (none disagrees, some rows undecided)")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("runs", help="compare two runs, or two sets of runs (--a ... --b ...)")
    r.add_argument("pair", nargs="*", metavar="RUN", help="two run directories A B")
    r.add_argument("--a", nargs="+", default=[], metavar="DIR", help="run directories of set A (seeds)")
    r.add_argument("--b", nargs="+", default=[], metavar="DIR", help="run directories of set B (seeds)")
    r.add_argument("--transient", type=integer(0), help="steps excluded from averages (default: scene's transient_steps)")
    r.add_argument("--trajectory", action="store_true",
                   help="tier-1 trajectory comparison of two runs from the same packing instead of statistics")
    r.add_argument("--allow-mixed", action="store_true",
                   help="accept a set whose runs differ in engine, law, scene or length (the differences are printed)")
    x = sub.add_parser("xval", help="run a scene in both engines from the same packings and compare")
    x.add_argument("scene", help="preset name or .toml scene file")
    x.add_argument("--law", choices=("hertz-mindlin", "lee1993"), default="lee1993",
                   help="YADE's law (the reference also runs it with leapfrog); default lee1993")
    x.add_argument("--seeds", type=integer(1), help="number of seeds (1..K)")
    x.add_argument("--quick", action="store_true", help="small, stationary settings (see compare/crossval/xval.py)")
    x.add_argument("--steps", type=integer(1), help="driven steps per run")
    x.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="scene override for both engines (repeatable)")
    x.add_argument("--out", type=output_path, help="output directory (default: xval-SCENE-LAW)")
    x.add_argument("--power", action="store_true",
                   help="add seeds in rounds, sized from the runs so far, until every row is decided or the "
                        "budget is spent")
    x.add_argument("--max-seeds", type=integer(1), default=16, help="--power: at most this many seeds (default 16)")
    x.add_argument("--minutes", type=number(0, above_minimum=True), default=20.0,
                   help="--power: core-minutes the runs may take in all, the first seeds included (default 20)")
    xa = sub.add_parser("xval-all", help="tier 2 of every preset, both YADE laws: the table XVAL.md")
    xa.add_argument("--out", type=output_path, required=True, help="directory for packings and runs")
    xa.add_argument("--report-dir", type=output_path, default=Path("compare/reproduction"), help="where XVAL.md and its figure go (default compare/reproduction)")
    xa.add_argument("--only", action="append", metavar="LABEL", help="only this preset label (repeatable)")
    xa.add_argument("--questions", nargs="+", choices=XVAL_QUESTIONS, default=list(DEFAULT_XVAL_QUESTIONS),
                    metavar="KEY", help="ask these questions of every preset (default the six: "
                    f"{' '.join(DEFAULT_XVAL_QUESTIONS)}; LAMMPS's, on demand: {' '.join(XVAL_QUESTIONS[6:])}; their "
                    "section 'Three engines' of XVAL.md)")
    xa.add_argument("--max-seeds", type=integer(2), help="every preset's most seeds per question instead of its "
                    "own (compare/crossval/presets.py; its caps per run set stay)")
    xa.add_argument("--minutes", type=number(0, above_minimum=True),
                    help="every preset's core-minutes of runs instead of its own (runs found in --out count)")
    for name, (_, add_arguments, text) in MODULE_COMMANDS.items():
        add_arguments(sub.add_parser(name, help=text))
    d = sub.add_parser("demo", help="decide in a few minutes whether YADE and the reference agree on the heap "
                                    "angle and the phase-resolved wall forces (compare/crossval/demo.py)")
    d.add_argument("--out", type=output_path, help="output directory (default: a new temporary directory)")
    return p


def command_runs(args) -> int:
    if args.pair and (args.a or args.b):
        raise BadInput("give either two runs A B or --a ... --b ..., not both")
    if args.pair:
        if len(args.pair) != 2:
            raise BadInput(f"'runs' needs exactly two run directories (got {len(args.pair)})")
        a_paths, b_paths = [args.pair[0]], [args.pair[1]]
    else:
        if not args.a or not args.b:
            raise BadInput("give two runs A B, or sets with --a DIR... --b DIR...")
        a_paths, b_paths = args.a, args.b
    a, b = comparison.load_runs(a_paths), comparison.load_runs(b_paths)
    for name, runs in (("A", a), ("B", b)):
        differences = set_differences([run.meta for run in runs])
        if differences and not args.allow_mixed:
            raise BadInput(f"set {name} mixes runs that differ in {'; '.join(differences)}; give runs "
                                      "of one experiment (seeds), or --allow-mixed")
        if differences:
            print(f"warning: set {name} mixes runs: {'; '.join(differences)}", file=sys.stderr)
    if args.trajectory:
        if len(a) != 1 or len(b) != 1:
            raise BadInput("--trajectory compares one run with one run")
        c = comparison.compare_trajectories(a[0], b[0])
    else:
        c = comparison.compare_sets(a, b, args.transient)
    print(comparison.format_table(c))
    return EXIT_OF[c.verdict]


def print_xval(result: XvalResult) -> None:
    print("== engine (code-to-code) ==")
    print(comparison.format_table(result.engine))
    print("\n== tier 2 (reference lee1993+gear5 vs YADE) ==")
    print(comparison.format_table(result.tier2))
    if result.trajectory is not None:
        print("\n== trajectories of the first seed (reported, not checked) ==")
        print(comparison.format_table(result.trajectory))
    print(f"\nreport: {result.report}")


def xval_exit(results: list[XvalResult]) -> int:
    """Exit status of cross-validations: the worst verdict of their engine and tier-2 tables."""
    verdicts = {c.verdict for r in results for c in r.tables()}
    return EXIT_OF[next((v for v in ("disagree", "inconclusive") if v in verdicts), "agree")]


def command_xval(args) -> int:
    from compare.crossval import xval
    overrides = dict(parse_override(t) for t in args.overrides)
    out = args.out or Path(f"xval-{Path(args.scene).stem}-{args.law}")
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out} is a file; give a directory for the cross-validation")
    power = {"max_seeds": args.max_seeds, "minutes": args.minutes} if args.power else None
    load_scene(args.scene, overrides)  # a bad scene file is refused before --out is made
    with writer_lock(out):
        writable(out, f"--out {out}")
        result = xval.cross_validate(args.scene, out, args.law, args.seeds, args.quick, args.steps, overrides,
                                     power=power)
    print_xval(result)
    return xval_exit([result])


def command_demo(args) -> int:
    import time
    from compare.crossval import demo, power
    out = args.out or Path(tempfile.mkdtemp(prefix="compare-demo-"))
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out} is a file; give a directory for the demo's runs")
    t0 = time.perf_counter()
    with writer_lock(out):
        writable(out, f"--out {out}")
        asked = demo.run_demo(out)
    answer = asked.answer("engine")
    if answer.table is None:
        raise BadInput(f"the demo's runs failed: {'; '.join(answer.failed)}")
    print(comparison.format_table(answer.table))
    print(demo_lines(answer, power.core_minutes([d for ds in asked.dirs.values() for d in ds]),
                     (time.perf_counter() - t0) / 60, len(asked.rounds)))
    return EXIT_OF[answer.table.verdict]


def demo_lines(answer, core_minutes: float, minutes: float, rounds: int) -> str:
    """What the demo decided (each row's word with its bound or difference against the floor), what it could
    have detected, and what it cost."""
    said = []
    for r in answer.table.rows:
        if r.verdict == "agree":
            said.append(f"{r.name}: agree (|A-B| + t se = {comparison.fmt(r.bound, 0).strip()} < floor "
                        f"{comparison.fmt(r.threshold, 0).strip()} {r.unit})")
        elif r.verdict == "disagree":
            said.append(f"{r.name}: DISAGREE (A-B = {comparison.fmt(r.difference, 0).strip()} {r.unit}, beyond the "
                        f"floor {comparison.fmt(r.threshold, 0).strip()})")
        else:
            said.append(f"{r.name}: undecided (needs ~{answer.needs.get(r.name, float('nan')):.0f} seeds)")
    detect = ", ".join(f"{r.name} {comparison.fmt(r.detectable, 0).strip()} {r.unit}" for r in answer.table.rows)
    failed = (f"\nleft out with their pair ({len(answer.failed)} failed run(s)): " + "; ".join(answer.failed)
              if answer.failed else "")
    return ("\ndecided: " + "; ".join(said)
            + f"\ncould have detected (80 % power, Holm level): {detect}"
            + f"\ncost: {answer.seeds} seeds per engine in {rounds} round(s), {core_minutes:.1f} core-minutes of runs, "
              f"{minutes:.1f} min wall-clock{failed}")


def command_xval_all(args) -> int:
    from compare.crossval import presets, xval_report
    labels = [p.label for p in presets.PRESETS]
    unknown = [label for label in args.only or [] if label not in labels]
    if unknown:
        raise BadInput(f"--only {unknown[0]!r} is not a preset label; labels: {'; '.join(labels)}")
    for directory, option in ((Path(args.out), "--out"), (Path(args.report_dir), "--report-dir")):
        writable(directory, f"{option} {directory}")  # before an hour of runs, not after the first preset
    from compare.crossval.questions import QUESTIONS
    asked = tuple(QUESTIONS[key] for key in dict.fromkeys(args.questions))
    command = f"/usr/bin/python3 -m compare xval-all --out {args.out} --report-dir {args.report_dir}" + (
        "" if list(args.questions) == list(DEFAULT_XVAL_QUESTIONS) else f" --questions {' '.join(args.questions)}")
    command += "".join(f" {flag} {value:g}" for flag, value in (("--max-seeds", args.max_seeds),
                                                                ("--minutes", args.minutes)) if value is not None)
    with writer_lock(args.out):
        results = presets.cross_validate_all(args.out, only=args.only, questions=asked, max_seeds=args.max_seeds,
                                             core_minutes=args.minutes,
                                             done=lambda rs: xval_report.write_xval_table(rs, args.report_dir, command))
    print(f"table: {xval_report.write_xval_table(results, args.report_dir, command)}")
    verdicts = {a.table.verdict for r in results for a in r.asked.answers.values() if a.table is not None}
    return EXIT_OF[next((v for v in ("disagree", "inconclusive") if v in verdicts), "agree")]


COMMANDS = {"runs": command_runs, "xval": command_xval, "xval-all": command_xval_all, "demo": command_demo}
# Subcommands that live in their own module, each with main(args) -> exit status: (module, its arguments, help).
# The arguments come from the light compare.commands; the module is imported only to run the command.
MODULE_COMMANDS = {
    "reproduce": ("compare.reproduce", commands.reproduce,
                  "run every study of the paper in both engines and write the report"),
    "bench": ("compare.bench.suite", commands.bench, "time both engines (and LAMMPS when installed) side by side"),
    "sweep": ("compare.execution.sweep", commands.sweep,
              "run a sweep table with local|yade-batch|dask executors and collect <theta>"),
    "summary": ("compare.viewers.summary", commands.summary,
                "print one or more runs' observables with their windows and diagnostics"),
    "export": ("compare.viewers.export", commands.export,
               "write a run's snapshots (discs, walls, contacts and their forces) as a ParaView time series"),
    "movie": ("compare.viewers.movie", commands.movie, "render a run (or two side by side) as an MP4 or GIF movie"),
    "lammps": ("compare.lammps.cli", commands.lammps, "run a scene in LAMMPS (Debian's lmp), a third engine"),
}
RESUMABLE = ("xval", "xval-all", "demo", "reproduce", "sweep")  # finished runs are found again and skipped
LAUNCHES_RUNS = RESUMABLE + ("bench",)  # the commands whose runs $LEE1993_MAX_STEPS caps (said in one line)


def bad_input() -> tuple:
    """The exceptions that are bad input (exit 2), imported once a command runs (not to build the parser)."""
    from reference.packing import PackingError
    return RunIncomplete, BadInput, SceneError, PackingError, FileExistsError, OutputRefused


def main(argv=None) -> int:
    """Parse and run a command; SIGTERM is a Ctrl-C from here on (one line, exit 130)."""
    interrupt_on_sigterm()
    args = build_parser().parse_args(argv)
    return guarded(dispatch, args, bad_input(), what_now=lambda: how_to_continue(args))


def how_to_continue(args) -> str:
    """What to do after a command stopped (Ctrl-C, a full disk): '' when it left nothing to continue."""
    return "run the same command again: finished runs are kept" if args.command in RESUMABLE else ""


def dispatch(args) -> int:
    """Run the subcommand; a failed subprocess of xval exits 2 when it was bad input, else 1."""
    from compare.crossval.xval import JobFailed
    cap = step_cap() if args.command in LAUNCHES_RUNS else None
    if cap is not None:
        print(f"capped: {CAP_VARIABLE}={cap} cuts every run of this {args.command} to at most {cap} steps (transients "
              "and windows scaled alike; run directories end in -capped-STEPS): not full runs", file=sys.stderr,
              flush=True)
    try:
        if args.command in MODULE_COMMANDS:
            return importlib.import_module(MODULE_COMMANDS[args.command][0]).main(args)
        return COMMANDS[args.command](args)
    except JobFailed as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT if err.rc == 2 else EXIT_DISAGREE
