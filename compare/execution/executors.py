"""Sweep executors: run the jobs of a :class:`compare.execution.sweep_jobs.Sweep` that are not done yet.

Each runs only the jobs not done; a task that leaves a job undone is retried once; failures are reported
without losing other jobs.

* ``local``: :func:`compare.execution.jobs.execute` — reference jobs batched into vectorised tasks (``python3 -m
  reference batch``), YADE and LAMMPS jobs one subprocess each, ``workers`` at a time.
* ``yade-batch`` (engine yade only): the jobs not done are written as a table whose ``out`` column holds their
  run directories, and run by :func:`yade_scenes.batch.launch.run_batch` (yade-batch inside ``unshare -rn``);
  each run directory gets the shared packing file first, so the reference and YADE start from the same one.
* ``dask`` / ``dask=ADDRESS``: the tasks of :func:`compare.execution.jobs.tasks` (after the packings), each submitted to
  ``distributed.Client(ADDRESS)``, or to a ``LocalCluster`` of ``workers`` single-threaded worker processes
  bound to 127.0.0.1 when no address is given. A task is :func:`run_command`: it runs the subprocess on the
  worker and returns its exit status; the child dies with its worker (``PR_SET_PDEATHSIG``,
  :func:`reference.commandline.child_dies_with_us`), so a killed worker takes its child with it. A task whose
  worker dies is rescheduled by dask (``distributed.scheduler.allowed-failures``); a task that still fails
  (``KilledWorker``, exit status, jobs left undone) is resubmitted once by us. A reference batch that is run
  again resumes from its checkpoint. Remote workers must see the sweep directory and this checkout at the same
  paths (shared filesystem).
"""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from compare.execution import jobs as jobmod
from compare.execution.jobs import Job, Outcome, Report
from compare.execution.sweep_jobs import Sweep, SweepError, say
from reference.commandline import child_dies_with_us

EXECUTORS = ("local", "yade-batch", "dask")
LOOPBACK_HTTP = "127.0.0.1:0"  # dask HTTP servers (dashboards): loopback, any free port


@dataclass
class Execution:
    """What an executor did: the job report, the number of subprocess tasks it ran (retries included), and
    its wall-clock seconds."""

    report: Report
    tasks_run: int = 0
    seconds: float = 0.0


def run_sweep(sweep: Sweep, root, executor: str = "local", workers: int = 2, address=None,
              allow_network: bool = False, batch_size: int | None = None) -> Execution:
    """Run the sweep's jobs that are not done with ``executor`` (local | yade-batch | dask); ``batch_size``:
    at most that many runs per reference batch (local and dask)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    todo, _ = jobmod.split_done(sweep.jobs, root)
    say(f"{len(sweep.jobs)} run(s) in {len(sweep.points())} point(s); {len(sweep.jobs) - len(todo)} already "
        f"complete, {len(todo)} to run ({executor}, engine {sweep.engine})")
    started = time.perf_counter()
    if executor == "local":
        report = jobmod.execute(sweep.jobs, root, workers, progress=say, batch_size=batch_size)
        result = Execution(report, report.tasks_run)
    elif executor == "dask":
        result = execute_dask(sweep.jobs, root, workers, address, batch_size)
    elif executor == "yade-batch":
        result = execute_yade_batch(sweep, root, workers, allow_network)
    else:
        raise SweepError(f"unknown executor '{executor}' (choose from local, yade-batch, dask[=ADDRESS])")
    result.seconds = time.perf_counter() - started
    return result


# ------------------------------------------------------------------------------------------------- yade-batch
def execute_yade_batch(sweep: Sweep, root: Path, workers: int = 2, allow_network: bool = False) -> Execution:
    """Run the YADE jobs not done through yade-batch (network-isolated), one retry of the lines left undone."""
    from yade_scenes.batch.launch import BatchUnavailable, run_batch
    from yade_scenes.batch.tables import format_table
    if sweep.engine != "yade":
        raise SweepError("--executor yade-batch runs YADE jobs only: use --engine yade, or --executor local|dask "
                         "for the reference")
    root = Path(root)
    todo, report = jobmod.split_done(sweep.jobs, root)
    if not todo:
        return Execution(report, 0)
    log_dir = root / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    for job in {j.packing_file(root): j for j in todo}.values():
        jobmod.pack_in_subprocess(job, root, log_dir)
    row_of = {j: r for r, j in zip(sweep.rows, sweep.jobs)}
    n_tasks, remaining = 0, list(todo)
    for attempt in range(1, jobmod.MAX_ATTEMPTS + 1):
        if attempt > 1:
            say(f"{len(remaining)} yade-batch line(s) failed; running them again (try {attempt})")
        rows = []
        for job in remaining:
            out = job.run_dir(root).resolve()
            out.mkdir(parents=True, exist_ok=True)
            if job.packing_file(root).exists():  # both engines start from the same packing file
                shutil.copyfile(job.packing_file(root), out / "packing.npz")
            rows.append({**row_of[job], "law": job.law, "out": str(out)})
        table = root / "tables" / f"yade-batch-{time.strftime('%Y%m%d-%H%M%S')}-a{attempt}.table"
        table.parent.mkdir(parents=True, exist_ok=True)
        table.write_text(format_table(rows, "+".join(Path(str(s)).stem for s in sweep.sources),
                                      "python3 -m compare sweep --executor yade-batch"))
        say(f"yade-batch -j {workers} on {table} ({len(rows)} line(s))")
        n_tasks += len(rows)
        try:
            run_batch(table, workers, log_dir / "yade-batch", allow_network=allow_network, cwd=jobmod.ROOT)
        except BatchUnavailable as err:
            raise SweepError(str(err)) from None
        remaining = jobmod.jobs_to_retry(remaining, root, attempt)
        if not remaining:
            break
    report.outcomes += [Outcome(j, j.done(root), attempt, "" if j.done(root) else
                                f"yade-batch left it incomplete; logs in {log_dir / 'yade-batch'}") for j in todo]
    return Execution(report, n_tasks)


# ------------------------------------------------------------------------------------------------------- dask
def run_command(command: list[str], cwd: str, log: str, cap: dict | None = None) -> dict:
    """Run one task's subprocess (on a dask worker); returns its exit status, duration, host and worker pid.
    ``cap``: the submitter's step cap (:func:`compare.execution.jobs.cap_env`), which the worker's own
    environment does not hold."""
    started = time.perf_counter()
    Path(log).parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as fh:
        rc = subprocess.run(command, cwd=cwd, env=jobmod.child_env(cap), stdout=fh, stderr=subprocess.STDOUT,
                            preexec_fn=child_dies_with_us()).returncode
    return {"rc": rc, "seconds": time.perf_counter() - started, "host": socket.gethostname(), "pid": os.getpid()}


def dask_client(address, workers: int):
    """(client, cluster): a Client of ``address`` (a string or an existing Client), or of a new loopback-only
    LocalCluster of ``workers`` single-threaded processes (cluster is None unless we made it)."""
    from distributed import Client, LocalCluster
    if address is not None and not isinstance(address, str):
        return address, None
    if address:
        try:
            return Client(address), None
        except (OSError, TimeoutError) as err:  # refused, unresolvable, or no answer within the connect timeout
            raise SweepError(f"no Dask scheduler answers at {address} ({type(err).__name__}); start one (see "
                             "compare/SWEEPS.md) or use --executor local") from None
    # Every HTTP server pinned to loopback: with dashboard_address=None, distributed 2022.12 still starts the
    # scheduler's HTTP server on 0.0.0.0:8787 and each worker's on 0.0.0.0 (random port).
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           scheduler_port=0, dashboard_address=LOOPBACK_HTTP, worker_dashboard_address=LOOPBACK_HTTP,
                           silence_logs=40)
    return Client(cluster), cluster


def submit(client, command: list[str], log: str):
    return client.submit(run_command, command, str(jobmod.ROOT), log, jobmod.cap_env(), pure=False)


def dask_packings(client, todo: list[Job], root: Path, log_dir: Path) -> int:
    """Settle the missing packings of ``todo`` as dask tasks; returns the number of tasks."""
    from distributed import as_completed
    packs = {j.packing_file(root): j for j in todo if not j.packing_file(root).exists()}
    for path in packs:
        path.parent.mkdir(parents=True, exist_ok=True)
    futures = [submit(client, jobmod.pack_command(j, root), str(log_dir / f"pack-{p.stem}.log"))
               for p, j in packs.items()]
    for future in as_completed(futures):
        try:
            future.result()
        except Exception as err:  # a missing packing is made by the run task itself, or fails it
            say(f"packing task failed: {type(err).__name__}: {err}")
    if packs:
        say(f"{sum(p.exists() for p in packs)}/{len(packs)} packing(s) ready")
    return len(futures)


def execute_dask(jobs: list[Job], root: Path, workers: int = 2, address=None,
                 batch_size: int | None = None) -> Execution:
    """Run the jobs not done as dask tasks (packings first, then reference batches, YADE and LAMMPS runs).

    ``address``: a scheduler address, an existing ``distributed.Client`` (left open), or None for a new
    LocalCluster (closed at the end). A task that fails or leaves a job undone is resubmitted once.
    """
    from distributed import as_completed
    root = Path(root)
    todo, report = jobmod.split_done(jobs, root)
    if not todo:
        return Execution(report, 0)
    log_dir = root / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    client, cluster = dask_client(address, workers)
    try:
        say(f"dask scheduler {client.scheduler.address}, {len(client.scheduler_info()['workers'])} worker(s)")
        n_tasks = dask_packings(client, todo, root, log_dir)
        pending = {}
        for batch, cmd in jobmod.tasks(todo, root, batch_size):
            log = str(log_dir / f"{batch[0].key()}.log")
            pending[submit(client, cmd, log)] = (batch, cmd, log, 1)
        total, finished = len(pending), 0
        n_tasks += total
        queue = as_completed(list(pending))
        for future in queue:
            batch, cmd, log, attempt = pending.pop(future)
            try:
                result = future.result()
                message = f"exit {result['rc']}; log {log}: {jobmod.tail(Path(log))}"
            except Exception as err:  # KilledWorker, CancelledError, ...
                result, message = None, f"{type(err).__name__}: {err}"
            done = [j.done(root) for j in batch]
            if jobmod.jobs_to_retry(batch, root, attempt):
                say(f"task of {len(batch)} run(s) ({batch[0].label} s{batch[0].seed}...) failed ({message}); "
                    f"running it again (try {attempt + 1})")
                retry = submit(client, cmd, log)
                pending[retry] = (batch, cmd, log, attempt + 1)
                queue.add(retry)
                n_tasks += 1
                continue
            finished += 1
            seconds = result["seconds"] if result else 0.0
            report.outcomes += [Outcome(j, ok, attempt, "" if ok else message, seconds) for j, ok in zip(batch, done)]
            bad = done.count(False)
            say(f"[{finished}/{total}] {batch[0].engine} {batch[0].label} s{batch[0].seed} {len(batch)} run(s) in "
                f"{seconds:.0f} s" + (f" on {result['host']} pid {result['pid']}" if result else "")
                + (f", {bad} FAILED" if bad else ""))
    finally:
        if cluster is not None:
            client.close()
            cluster.close()
    return Execution(report, n_tasks)
