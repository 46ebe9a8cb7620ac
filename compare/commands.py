"""The arguments of the subcommands of ``python3 -m compare`` that live in their own modules (reproduce, bench,
sweep, summary, export, movie, lammps), each an ``add_arguments(parser)`` that its module re-exports.

They are kept here, apart from the commands, so that building the parser (``--help``, and every command line
before it runs) imports no study, plotting or SciPy module: only this file and light modules (bench_report,
sweep_jobs). Names that the commands' own modules define are repeated here where importing them would not be
light or would make a cycle; tests/test_signals_faults.py checks that they agree.
"""
from __future__ import annotations

import argparse

from compare.bench.report import SCENES
from compare.execution.sweep_jobs import ENGINES
from reference.arguments import MAX_WORKERS, integer, number, output_path, seed_number

REPORTS = ("paper", "beyond")  # the keys of compare.reproduce.REPORTS (which studies, which report file)
BENCH_GROUPS = ("reference", "yade", "yade-lee", "batch", "lammps", "sweep", "scaling", "profile")  # bench.GROUPS
PANEL_INCHES = 4.0  # the width of each panel of a movie (compare.viewers.movie), which --dpi turns into pixels
MAX_DPI = 1000      # a 4-inch panel is then 4000 px wide: beyond it a frame no longer fits a video encoder's limits
MOVIE_DPI = 100     # a movie without --dpi has at least these pixels per inch: its 8-pt titles stay legible (11 px)
MIN_DISC_PIXELS = 4.0  # and enough that its smallest disc is this many pixels across (compare.viewers.movie.movie_dpi)
MAX_FPS = 1000.0    # a GIF's frame delay is counted in ms: faster than one frame per ms it cannot show


def reproduce(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare reproduce``."""
    parser.add_argument("--out", type=output_path, required=True, help="directory for the runs (reused on restart)")
    parser.add_argument("--quick", action="store_true", help="one seed, short runs, fewer points (minutes)")
    parser.add_argument("--report-dir", type=output_path, help="where REPRODUCTION.md and figures/ go (default: --out)")
    parser.add_argument("--workers", type=integer(1, MAX_WORKERS), default=2, help="parallel tasks (default 2: both cores)")
    parser.add_argument("--only", nargs="+", metavar="STUDY", help="run only these studies (module names)")
    parser.add_argument("--report", choices=REPORTS, default="paper",
                        help="paper: the reproduction (REPRODUCTION.md, default); beyond: the studies beyond the "
                             "paper (BEYOND.md)")


def bench(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare bench``."""
    parser.add_argument("--out", type=output_path, required=True, help="directory for bench.json and bench.md")
    parser.add_argument("--quick", action="store_true", help="short version (about 2-3 minutes)")
    parser.add_argument("--only", help=f"comma-separated groups to run (default all): {','.join(BENCH_GROUPS)}")
    parser.add_argument("--scenes", help=f"comma-separated scenes (default {','.join(SCENES)})")
    parser.add_argument("--repeat", type=integer(1), help="repetitions per timed case (the median is reported)")
    parser.add_argument("--scale", type=number(0, above_minimum=True), default=1.0,
                        help="multiply every step count by this factor (default 1)")
    parser.add_argument("--packings", type=output_path, help="packing cache directory (default OUT/packings)")
    parser.add_argument("--packing-mode", choices=("settled", "lattice"),
                        help="settled: reference.packing.make_packing (full default); lattice: "
                             "reference.packing.rows_packing, discs in rows, settled (quick default)")


def sweep(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare sweep``."""
    parser.add_argument("sources", nargs="+", metavar="TABLE",
                        help="yade-batch table(s) (yade_scenes/batch/*.table), or sweep name(s) / .toml file(s), "
                             "converted to tables in OUT/tables")
    parser.add_argument("--engine", choices=ENGINES, required=True,
                        help="which engine runs the table's jobs: " + " | ".join(ENGINES))
    parser.add_argument("--law", choices=("lee1993", "hertz-mindlin"),
                        help="contact law (default: the table's 'law' column; for a sweep TOML lee1993 with the "
                             "reference and LAMMPS, hertz-mindlin with YADE; LAMMPS runs lee1993 only)")
    parser.add_argument("--executor", default="local", metavar="local|yade-batch|dask[=ADDRESS]",
                        help="local: thread pool of subprocesses (default); yade-batch: YADE's batch runner "
                             "(engine yade); dask: a distributed scheduler at ADDRESS, or a loopback LocalCluster")
    parser.add_argument("--workers", type=integer(1, MAX_WORKERS), default=2,
                        help="parallel tasks / LocalCluster workers (default 2)")
    parser.add_argument("--out", type=output_path, required=True,
                        help="sweep directory: runs/, packings/, logs/, tables/ and the results")
    parser.add_argument("--batch-size", type=integer(1), metavar="K",
                        help="reference: at most K runs per vectorised batch (default: as many as fit 6000 discs); "
                             "a run that blows up fails its whole batch, so K = 1 confines failures to their point")
    parser.add_argument("--steps", type=integer(0), default=0, help="driven steps per run, transient its first half "
                        "(sweep TOML only; 0 = the sweep's own length and windows)")
    parser.add_argument("--seeds", type=seed_number, nargs="+", help="run only these seeds")
    parser.add_argument("--points", type=integer(0), nargs="+", help="run only these point indices")
    parser.add_argument("--x", help="label parameter on the plot's x axis (default: the first one that varies)")
    parser.add_argument("--collect-only", action="store_true", help="run nothing; collect what is complete")
    parser.add_argument("--allow-network", action="store_true",
                        help="yade-batch: run even where 'unshare -rn' is refused (it then listens on 0.0.0.0)")


def summary(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare summary``."""
    parser.add_argument("runs", nargs="+", metavar="RUN", help="run directories (complete runs of either engine)")
    parser.add_argument("--json", action="store_true", help="print JSON (keys: heap_angle.mean, heap_angle.se, "
                        "heap_angle.window_steps, heap_angle.drift_deg_per_s, ...)")


def export(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare export``."""
    parser.add_argument("run", metavar="RUN", help="a complete run directory (either engine)")
    parser.add_argument("--out", type=output_path, required=True,
                        help="directory for the ParaView series (new or empty)")
    parser.add_argument("--force", action="store_true", help="replace an earlier export in --out (only a directory "
                        "whose every entry an export wrote; anything else is refused)")


def movie(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare movie``."""
    parser.add_argument("run", metavar="RUN", help="a complete run directory (either engine)")
    parser.add_argument("--out", type=output_path, required=True, help="movie file, .mp4 (ffmpeg) or .gif (Pillow)")
    parser.add_argument("--force", action="store_true", help="replace an existing movie FILE (only an MP4 or GIF "
                        "file; anything else is refused)")
    parser.add_argument("--b", metavar="RUN2", help="a second run, drawn beside the first at the common snapshots")
    parser.add_argument("--trails", type=integer(0), default=0, metavar="K",
                        help="draw each disc's path through the previous K frames (default 0: none)")
    parser.add_argument("--every", type=integer(1), default=1, metavar="K", help="use every K-th snapshot (default 1)")
    parser.add_argument("--fps", type=number(0, MAX_FPS, above_minimum=True), default=10.0,
                        help="frames per second (default 10)")
    parser.add_argument("--dpi", type=integer(10, MAX_DPI), default=None,
                        help=f"pixels per inch (default: at least {MOVIE_DPI}, and enough that the smallest disc is "
                        f"{MIN_DISC_PIXELS:g} px across); a panel is {PANEL_INCHES:g} in wide")


def lammps(parser: argparse.ArgumentParser) -> None:
    """``python3 -m compare lammps run``: the options of the other engines' ``run`` where they mean the same."""
    sub = parser.add_subparsers(dest="lammps_command", required=True)
    run = sub.add_parser("run", help="run a preset or scene file in LAMMPS (Debian's lmp) and write a run directory",
                         description="Run a scene in LAMMPS's GRANULAR package (Debian's lmp, serial) from the same "
                                     "packing as the other engines and write a run directory in the project's format. "
                                     "Eq. (1) as LAMMPS's granular model: compare/lammps/mapping.py (README, LAMMPS). "
                                     "LAMMPS's shear spring is truncated at the Coulomb cap, so a scene that leaves "
                                     "options.shear_history unset runs with 'truncated' (said on stderr); 'total' is "
                                     "refused. No --integrator (velocity-Verlet) and no --resume (a run that stops "
                                     "is marked failed; run it again).",
                         epilog="Exit status: 0 complete, 1 failed (LAMMPS's error, a blow-up), 2 bad input (nothing "
                                "written), 130 Ctrl-C.")
    run.add_argument("scene", nargs="?", help="preset name (see 'python3 -m reference list') or a .toml scene file")
    run.add_argument("--law", choices=("lee1993",), default="lee1993",
                     help="the one law (default lee1993): Eq. (1) mapped onto pair granular and fix wall/gran")
    run.add_argument("--steps", type=integer(1), help="driven steps (overrides run.steps)")
    run.add_argument("--seed", type=seed_number, help="seed of the random packing (default 1; with --packing: the "
                     "file's own seed)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scene value by its dotted key, e.g. contact.side.mu=3.0 (repeatable)")
    run.add_argument("--packing", type=output_path, help="start from this packing file instead of making one")
    run.add_argument("--out", type=output_path, help="run directory to write")
    run.add_argument("--quiet", action="store_true", help="no progress output")
