"""Parameter sweeps from the command line: a yade-batch table (or a sweep TOML) → jobs → an executor → one
results table and a plot.

Usage: ``/usr/bin/python3 -m compare sweep SOURCE... --engine reference|yade|lammps [--law L]
--executor local|yade-batch|dask[=ADDRESS] --out DIR`` (also ``/usr/bin/python3 -m compare.execution.sweep ...``).

SOURCE is a yade-batch table (:mod:`yade_scenes.batch.tables`: columns description, sweep, point, label, seed,
law, steps, out; one line = one point × one seed), or a sweep name (``reference/scenes/sweeps/*.toml``) or
``.toml`` path, which is converted to a table first (written to ``DIR/tables/``). The parts, one module each:

* :mod:`compare.execution.sweep_jobs` — table lines → :class:`compare.execution.jobs.Job` (run directories and packings under
  DIR follow from the job alone, so a sweep started again skips every finished run);
* :mod:`compare.execution.executors` — ``local`` (:func:`compare.execution.jobs.execute`), ``yade-batch``, ``dask``;
* :mod:`compare.execution.sweep_results` — per point ⟨θ⟩ (and, vibrated, c_down − c_up and f_s) over seeds, written as
  ``DIR/sweep-ENGINE-LAW.csv`` and ``.npz`` and plotted to ``DIR/sweep-ENGINE-LAW.png``.

Exit status: 0 every point complete, 1 a point failed or is incomplete, 2 bad input. Progress on stderr.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from compare.commands import sweep as add_arguments
from compare.execution.executors import EXECUTORS, Execution, run_sweep
from compare.execution.jobs import Report
from compare.execution.sweep_jobs import DEFAULT_LAW, SweepError, build_sweep, say
from compare.execution.sweep_results import collect, format_results, plot_results, write_results
from reference.outputs import removed_on_error
from reference.ownership import OutputRefused, writer_lock
from reference.scenes import SceneError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def parse_executor(text: str) -> tuple[str, str | None]:
    """``'dask=tcp://h:8786'`` → ('dask', 'tcp://h:8786'); ``'local'`` → ('local', None). Raises SweepError."""
    name, _, address = text.partition("=")
    if name not in EXECUTORS:
        raise SweepError(f"unknown executor '{text}' (choose from local, yade-batch, dask, dask=ADDRESS)")
    if address and name != "dask":
        raise SweepError(f"executor '{name}' takes no address")
    return name, address or None


def main(args) -> int:
    """Run ``python3 -m compare sweep`` with parsed ``args``; returns the exit status. One sweep at a time
    writes a sweep directory (its writer lock is held throughout)."""
    try:
        with writer_lock(args.out):
            return sweep_and_collect(args)
    except OutputRefused as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


def sweep_and_collect(args) -> int:
    """The sweep of ``main`` under its writer lock."""
    try:
        executor, address = parse_executor(args.executor)
        if executor == "yade-batch" and args.engine != "yade":
            raise SweepError("--executor yade-batch runs YADE jobs only: use --engine yade, or --executor "
                             "local|dask for the reference")
        if args.out.exists() and not args.out.is_dir():
            raise SweepError(f"--out {args.out} is a file; give a directory for the sweep")
        # a sweep refused before any run started leaves no directory behind; started runs are kept
        with removed_on_error(args.out, keep=lambda: (args.out / "runs").exists()):
            sweep = build_sweep(args.sources, args.engine, args.law, args.out, args.steps, args.seeds, args.points)
            if args.collect_only:
                execution = Execution(Report())
            else:
                execution = run_sweep(sweep, args.out, executor, args.workers, address, args.allow_network,
                                      args.batch_size)
    except (SweepError, SceneError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    report = execution.report
    for outcome in report.failed:
        say(f"FAILED {outcome.job.label} seed {outcome.job.seed}: {outcome.message}")
    if report.failed:
        say(f"{len(report.failed)} run(s) not complete; finished runs are kept in {args.out}: the same command "
            "runs only those again")
    results = collect(sweep, args.out, report)
    law = results[0].law if results else (args.law or DEFAULT_LAW[args.engine])
    stem = Path(args.out) / f"sweep-{args.engine}-{law}"
    csv_path, npz_path = write_results(results, stem)
    png = plot_results(results, stem.with_suffix(".png"), args.x, f"{args.engine} / {law}")
    print(format_results(results))
    say(f"{execution.tasks_run} task(s) run in {execution.seconds:.0f} s; results {csv_path}, {npz_path}, plot {png}")
    return EXIT_OK if all(r.status == "complete" for r in results) else EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python3 -m compare.execution.sweep", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return parser


def cli(argv=None) -> int:
    return main(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
