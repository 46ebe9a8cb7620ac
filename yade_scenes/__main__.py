"""Command line: ``/usr/bin/python3 -m yade_scenes {run,script,list,batch-table,batch} ...`` (see ``--help``)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from reference.arguments import MAX_WORKERS, integer, output_path, seed_number
from reference.commandline import BadInput, OneLineParser, guarded, interrupt_on_sigterm
from reference.ownership import OutputRefused
from reference.scenes import SceneError

NO_INTEGRATOR = ("There is no --integrator: YADE's NewtonIntegrator is leapfrog (the reference's 'leapfrog'); "
                 "the reference's gear5 has no YADE counterpart.")


def scene_options(cmd: argparse.ArgumentParser) -> None:
    """--law, --set, --packing, --seed: the options that choose a run."""
    cmd.add_argument("--law", choices=("hertz-mindlin", "lee1993"),
                     help="hertz-mindlin (default): YADE's native law with the documented mapping; lee1993: exact "
                          "Eq. (1) by a NumPy hook after each interaction loop (several times slower than native: "
                          "compare/BENCHMARKS.md)")
    cmd.add_argument("--seed", type=seed_number, help="packing seed when no --packing is given (default 1)")
    cmd.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a scene key, e.g. --set contact.side.mu=3.0 (repeatable)")
    cmd.add_argument("--packing", help="start from this packing file (.npz) instead of settling a new one")


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python3 -m yade_scenes",
                                description="Lee (1993) heap-formation scenes in YADE 2023.02a (module mode: "
                                            "no launcher, no network servers).")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a preset or scene file in YADE and write a run directory",
                         description="Run a scene in YADE (module mode, in a child process) and write a run "
                                     "directory; the reference's options where they mean the same. " + NO_INTEGRATOR,
                         epilog="Exit status: 0 complete, 1 failed or killed (the run stays resumable when killed), "
                                "2 bad input (nothing written), 130 Ctrl-C (resumable).")
    run.add_argument("scene", nargs="?", help="preset name (see 'list') or a .toml scene file")
    scene_options(run)
    run.add_argument("--steps", type=integer(1), help="driven steps (default: the scene's run.steps)")
    run.add_argument("--threads", type=integer(1, MAX_WORKERS), default=1, help="OpenMP threads for YADE (default 1)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--out", type=output_path, help="run directory to write")
    run.add_argument("--resume", type=output_path, metavar="DIR", help="continue the killed or failed run in DIR from its last "
                     "checkpoint (run.checkpoint_every); its scene, law, seed and packing come from DIR/meta.json")

    script = sub.add_parser("script", help="write a scene as one plain YADE script (yade scene.py OUT)",
                            description="Write a plain YADE script with every parameter inlined and a literal "
                                        "O.engines list, importing nothing of this project; it runs with "
                                        "'yade scene.py OUT', 'yade -n -x scene.py OUT' or '/usr/bin/python3 "
                                        "scene.py OUT' and writes the run directory OUT.",
                            epilog="Exit status: 0 written, 2 bad input (nothing written).")
    script.add_argument("scene", help="preset name (see 'list') or a .toml scene file")
    scene_options(script)
    script.add_argument("--out", type=output_path, help="script file to write (.py)")
    script.add_argument("--force", action="store_true", help="replace an existing script (only one this command "
                        "wrote; anything else is refused)")

    listing = sub.add_parser("list", help="list preset scenes and sweeps, one per line: name, kind, description")
    listing.add_argument("--json", action="store_true", help="a JSON list of {name, kind, description}")

    table = sub.add_parser("batch-table", help="write a yade-batch table for a sweep")
    table.add_argument("sweep", help="sweep name (reference/scenes/sweeps) or .toml file")
    table.add_argument("--out", type=output_path, required=True, help="table file to write")
    table.add_argument("--force", action="store_true", help="replace an existing table (only one this command "
                       "wrote; anything else is refused)")
    table.add_argument("--law", choices=("hertz-mindlin", "lee1993"), default="hertz-mindlin",
                       help="YADE's contact law for every job: hertz-mindlin (native) | lee1993 (the exact Eq. (1) "
                            "hook); default hertz-mindlin")
    table.add_argument("--steps", type=integer(0), default=0, help="driven steps per job (default: the sweep's)")
    table.add_argument("--out-root", type=output_path, default="runs/yade", help="root of the jobs' run directories (default runs/yade)")
    table.add_argument("--seeds", type=seed_number, nargs="*", help="keep only these seeds")
    table.add_argument("--points", type=integer(0), nargs="*", help="keep only these point indices")

    batch = sub.add_parser("batch", help="run yade-batch on a table inside a private network namespace")
    batch.add_argument("table", help="table file (see batch-table)")
    batch.add_argument("-j", "--jobs", type=integer(1, MAX_WORKERS), default=2, help="simultaneous jobs (default 2)")
    batch.add_argument("--log-dir", type=output_path, help="job logs (default: runs/yade/batch-logs/<table name>)")
    batch.add_argument("--allow-network", action="store_true",
                       help="run yade-batch even where 'unshare -rn' is refused (it then listens on 0.0.0.0)")
    return p


def list_command(args) -> int:
    from reference.scenes import catalogue_text
    print(catalogue_text(args.json))
    return 0


def table_command(args) -> int:
    from reference.ownership import check_file_output, starts_with
    from .batch.tables import TABLE_HEADER, write_table
    check_file_output(args.out, args.force, lambda path: starts_with(path, TABLE_HEADER.encode()))
    try:
        n = write_table(args.sweep, args.out, args.law, args.steps, args.out_root, args.seeds, args.points)
    except ValueError as err:  # a seed or point the sweep lacks
        raise BadInput(str(err)) from None
    print(f"{args.out}: {n} jobs")
    return 0


def batch_command(args) -> int:
    from .batch.launch import BatchUnavailable, REPO, run_batch
    table = Path(args.table)
    if not table.is_file():
        raise BadInput(f"table {table} not found")
    log_dir = args.log_dir or REPO / "runs" / "yade" / "batch-logs" / table.stem
    try:
        return run_batch(table, args.jobs, log_dir, args.allow_network)
    except BatchUnavailable as err:
        raise BadInput(str(err)) from None


def dispatch(args) -> int:
    """Run the chosen command; its exit status (stdout flushed here, so that a closed pipe is caught)."""
    status = COMMANDS[args.command](args)
    sys.stdout.flush()
    return status


def run(args) -> int:
    from .runner import run_command
    return run_command(args)


def script(args) -> int:
    from .script import script_command
    return script_command(args)


COMMANDS = {"run": run, "script": script, "list": list_command, "batch-table": table_command,
            "batch": batch_command}


def main(argv=None) -> int:
    interrupt_on_sigterm()  # SIGTERM is a Ctrl-C: the worker is stopped, the run stays resumable
    args = parser().parse_args(argv)
    return guarded(dispatch, args, (BadInput, SceneError, OutputRefused))


if __name__ == "__main__":
    sys.exit(main())
