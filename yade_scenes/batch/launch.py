"""Run ``yade-batch`` on a table with the job script, inside a private network namespace when possible.

yade-batch serves an HTTP overview on 0.0.0.0:9080, and each job it starts (the ``yade`` launcher) opens a
TCP Python prompt and an XMLRPC server on 0.0.0.0 (ports 9000 and 21000, or the next free ones); no flag turns
them off. ``unshare -rn`` (user + network namespace, no root needed where unprivileged user namespaces are
allowed) gives the batch a network with only a loopback interface, which we bring up so that yade-batch can
still poll its jobs over 127.0.0.1; nothing is reachable from outside. Where ``unshare -rn`` is refused, the
batch is refused too unless ``allow_network=True`` (``--allow-network``).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from .tables import TableError, check_table, read_table

SCRIPT = Path(__file__).with_name("sweep_job.py")
REPO = Path(__file__).resolve().parents[2]
INNER = 'ip link set lo up 2>/dev/null || true; exec "$@"'


class BatchUnavailable(RuntimeError):
    """The batch cannot run: yade-batch or the network sandbox is missing, or a line of the table is no valid
    job (:func:`.tables.check_table`)."""


def sandbox_available() -> bool:
    """True when ``unshare -rn true`` works here."""
    if not shutil.which("unshare"):
        return False
    try:
        return subprocess.run(["unshare", "-rn", "true"], capture_output=True, timeout=20).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def batch_command(table, jobs: int = 2, log_dir=None, script=SCRIPT, sandbox: bool = True) -> list[str]:
    """The command line: ``[unshare -rn sh -c 'ip link set lo up; exec "$@"' sh] yade-batch -j N --log L T S``."""
    exe = shutil.which("yade-batch") or shutil.which("yade-double-batch")
    if exe is None:
        raise BatchUnavailable("yade-batch is not installed (Debian package 'yade')")
    cmd = [exe, "-j", str(jobs), "--job-threads", "1"]
    if log_dir is not None:
        cmd += ["--log", str(Path(log_dir) / "@.log")]
    cmd += [str(table), str(script)]
    if sandbox:
        cmd = ["unshare", "-rn", "sh", "-c", INNER, "sh"] + cmd
    return cmd


def table_out_dirs(table, cwd=None) -> list[Path]:
    """The ``out`` directory of every job line of a table (relative ones resolved against ``cwd``); raises
    :class:`BatchUnavailable` for a table that cannot be read or lacks the column."""
    try:
        rows = read_table(table)
    except TableError as err:
        raise BatchUnavailable(str(err)) from None
    if any("out" not in row for row in rows):
        raise BatchUnavailable(f"table {table} has no 'out' column")
    base = Path(cwd or REPO)
    return [base / Path(row["out"]) for row in rows]


def incomplete_runs(table, cwd=None) -> list[str]:
    """'dir: reason' for every job of the table whose run directory is not a complete run."""
    from reference.outputs import RunIncomplete, load_run
    bad = []
    for out in table_out_dirs(table, cwd):
        try:
            load_run(out)
        except RunIncomplete as err:
            bad.append(str(err))
    return bad


def run_batch(table, jobs: int = 2, log_dir=None, allow_network: bool = False, cwd=None) -> int:
    """Run the batch (blocking); returns 0 when every job left a complete run directory, 1 otherwise
    (yade-batch itself exits 0 even when jobs fail). Jobs run with ``cwd`` (default: the repository root),
    against which the table's relative ``out`` paths resolve."""
    try:
        check_table(table, cwd or REPO)  # every line checked as a job before anything runs
    except TableError as err:
        raise BatchUnavailable(str(err)) from None
    sandbox = sandbox_available()
    if not sandbox and not allow_network:
        raise BatchUnavailable("'unshare -rn' is not permitted here, so yade-batch would listen on 0.0.0.0 "
                               "(ports 9080, 9000, 21000); pass --allow-network to run it anyway")
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        log_dir = Path(log_dir).resolve()
    cmd = batch_command(Path(table).resolve(), jobs, log_dir, sandbox=sandbox)
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "YADE_SCENES_REPO": str(REPO)}
    rc = subprocess.run(cmd, cwd=str(cwd or REPO), env=env).returncode
    bad = incomplete_runs(table, cwd)
    for problem in bad:
        print(f"yade_scenes batch: job failed: {problem}", file=sys.stderr)
    if rc != 0:
        print(f"yade_scenes batch: yade-batch exited with status {rc}", file=sys.stderr)
    return 0 if rc == 0 and not bad else 1
