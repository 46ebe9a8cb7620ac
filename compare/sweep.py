"""Parameter sweeps: a yade-batch table (or a sweep TOML) → jobs → an executor → one results table and a plot.

Usage: ``/usr/bin/python3 -m compare sweep SOURCE... --engine reference|yade [--law L]
--executor local|yade-batch|dask[=ADDRESS] --out DIR`` (also ``/usr/bin/python3 -m compare.sweep ...``).

SOURCE is a yade-batch table (:mod:`yade_scenes.batch.tables`: columns description, sweep, point, label, seed,
law, steps, out; one line = one point × one seed), or a sweep name (``reference/scenes/sweeps/*.toml``) or
``.toml`` path, which is converted to a table first (written to ``DIR/tables/``). Every line becomes a
:class:`compare.jobs.Job`: scene = the sweep's base, overrides = the sweep's ``set`` then the point's ``set``
(then ``run.steps`` when the line's ``steps`` > 0), the line's seed and label; the law is ``--law``, else the
line's. The run directory and packing follow from the job alone (under DIR), so a sweep started again skips
every finished run (``Job.done``), whatever executor ran it before. The table's ``out`` column is not used:
run directories always live under DIR.

Executors (each runs only the jobs not done; a task that leaves a job undone is retried once; failures are
reported without losing other jobs):

* ``local``: :func:`compare.jobs.execute` — reference jobs batched into vectorised tasks (``python3 -m
  reference batch``), YADE jobs one subprocess each, ``--workers`` at a time.
* ``yade-batch`` (engine yade only): the jobs not done are written as a table whose ``out`` column holds their
  run directories, and run by :func:`yade_scenes.batch.launch.run_batch` (yade-batch inside ``unshare -rn``);
  each run directory gets the shared packing file first, so the reference and YADE start from the same one.
* ``dask`` / ``dask=ADDRESS``: the same tasks as ``local`` (packings, then reference batches and YADE runs),
  each submitted to ``distributed.Client(ADDRESS)``, or to a ``LocalCluster`` of ``--workers`` single-threaded
  worker processes bound to 127.0.0.1 without dashboard when no address is given. A task is a function that
  runs the subprocess on the worker and returns its exit status; the child gets ``PDEATHSIG`` (``setpriv``),
  so a killed worker takes its child with it. A task whose worker dies is rescheduled by dask
  (``distributed.scheduler.allowed-failures``); a task that still fails (``KilledWorker``, exit status, jobs
  left undone) is resubmitted once by us. A reference batch that is run again resumes from its checkpoint.
  Remote workers must see DIR and this checkout at the same paths (shared filesystem).

Collection (:func:`collect`): per point, over its seeds: ⟨θ⟩ of each seed (over the scene's analysis window,
:func:`compare.observables.summary.heap_estimate`), the mean over seeds and
its standard error from the seed spread (:func:`~compare.observables.stats.seed_mean`; NaN with one seed, then
``theta_block_se``, the within-run blocked error, is the only error there is); for vibrated scenes c_down −
c_up and the net right-wall shear f_s (:func:`compare.observables.phase.vibration_summary`, over the complete
cycles after the transient), each a seed mean. Written as ``DIR/sweep-ENGINE-LAW.csv`` and ``.npz`` (one row
per point) and plotted to ``DIR/sweep-ENGINE-LAW.png`` (⟨θ⟩ vs the first parameter of the point labels, one
line per value of the others, one panel per sweep). Parameters are read from labels ``name=value,...``.

Exit status: 0 every point complete, 1 a point failed or is incomplete, 2 bad input. Progress on stderr.
"""
from __future__ import annotations

import argparse
import ast
import csv
import math
import os
import shutil
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare import jobs as jobmod
from compare.jobs import Job, Outcome, Report
from reference.scenes import SWEEPS, SceneError, load_sweep
from reference.scenes.drive import drive_frequency

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
ENGINES = ("reference", "yade")
EXECUTORS = ("local", "yade-batch", "dask")
DEFAULT_LAW = {"reference": "lee1993", "yade": "hertz-mindlin"}
REQUIRED_COLUMNS = ("sweep", "point", "seed")
LOOPBACK_HTTP = "127.0.0.1:0"  # dask HTTP servers (dashboards): loopback, any free port


class SweepError(ValueError):
    """Bad input to a sweep (table, sweep, executor); the message says what and where."""


# ----------------------------------------------------------------------------------------------- tables
def read_table(path) -> list[dict]:
    """The job lines of a yade-batch table as dicts (column → value), in file order.

    ``#`` starts a comment; the first remaining line names the columns; values are Python literals (strings
    quoted), except ``description``, which is verbatim. Raises :class:`SweepError` naming file and line.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise SweepError(f"cannot read table {path}: {err.strerror}") from None
    lines = [(k, line.split("#", 1)[0].split()) for k, line in enumerate(text.splitlines(), 1)]
    lines = [(k, f) for k, f in lines if f]
    if not lines:
        raise SweepError(f"table {path} is empty")
    head = lines[0][1]
    missing = [c for c in REQUIRED_COLUMNS if c not in head]
    if missing:
        raise SweepError(f"table {path} lacks column '{missing[0]}' (header: {' '.join(head)})")
    rows = []
    for k, values in lines[1:]:
        if len(values) != len(head):
            raise SweepError(f"{path}:{k}: {len(values)} values for {len(head)} columns")
        row = {}
        for column, value in zip(head, values):
            if column == "description":
                row[column] = value
                continue
            try:
                row[column] = ast.literal_eval(value)
            except (ValueError, SyntaxError):
                raise SweepError(f"{path}:{k}: column '{column}': {value!r} is not a literal "
                                 f"(strings must be quoted)") from None
        rows.append(row)
    if not rows:
        raise SweepError(f"table {path} has no job lines")
    return rows


def is_table(source: str) -> bool:
    """A table is a file that is not a ``.toml``; anything else is a sweep name or a ``.toml`` path."""
    path = Path(source)
    return path.suffix != ".toml" and path.is_file()


def sweep_table(source: str, law: str, steps: int = 0, out_dir=None) -> tuple[list[dict], Path | None]:
    """Convert a sweep (name or ``.toml``) to table rows; with ``out_dir`` also write ``out_dir/NAME.table``.

    A sweep given as a path outside ``reference/scenes/sweeps`` keeps that (absolute) path in the ``sweep``
    column, so that the table's consumers (this module, yade-batch's job script) can load it.
    """
    from yade_scenes.batch.tables import format_table, table_rows
    try:
        rows = table_rows(source, law, steps)
    except (SceneError, ValueError, IndexError) as err:
        raise SweepError(f"sweep {source}: {err}") from None
    path = Path(source)
    if path.suffix == ".toml" and path.resolve().parent != SWEEPS.resolve():
        for row in rows:
            row["sweep"] = str(path.resolve())
    written = None
    if out_dir is not None:
        written = Path(out_dir) / "tables" / f"{path.stem}.table"
        written.parent.mkdir(parents=True, exist_ok=True)
        command = f"python3 -m compare sweep {source} --law {law}" + (f" --steps {steps}" if steps else "")
        written.write_text(format_table(rows, path.stem, command))
    return rows, written


_SWEEP_CACHE: dict = {}


def sweep_of(name: str) -> dict:
    if name not in _SWEEP_CACHE:
        try:
            _SWEEP_CACHE[name] = load_sweep(name)
        except SceneError as err:
            raise SweepError(str(err)) from None
    return _SWEEP_CACHE[name]


def row_job(row: dict, engine: str, law: str | None = None) -> Job:
    """The :class:`Job` of one table line (see the module docstring)."""
    sweep = sweep_of(row["sweep"])
    try:
        point = sweep["points"][int(row["point"])]
    except (IndexError, ValueError, TypeError):
        raise SweepError(f"table line {row.get('description', row)}: sweep {row['sweep']} has no point "
                         f"{row['point']!r}") from None
    label = row.get("label", point["label"])
    if label != point["label"]:
        raise SweepError(f"table line {row.get('description', '')}: label {label!r} is not point {row['point']}'s "
                         f"label {point['label']!r} in sweep {row['sweep']}: regenerate the table")
    overrides = {**sweep.get("set", {}), **point.get("set", {})}
    if int(row.get("steps", 0) or 0) > 0:
        overrides["run.steps"] = int(row["steps"])
    job = Job.make(engine, law or row.get("law") or DEFAULT_LAW[engine], sweep["base"], int(row["seed"]),
                   overrides, label=label)
    try:
        job.resolved()
    except SceneError as err:
        raise SweepError(f"table line {row.get('description', '')}: {err}") from None
    return job


@dataclass
class Sweep:
    """The sweep as run: its points (key (sweep, point index) → label) and one Job per table line."""

    sources: list
    engine: str
    law: str | None
    rows: list = field(default_factory=list)
    jobs: list = field(default_factory=list)      # parallel to rows
    tables: list = field(default_factory=list)    # table files read or written

    def points(self) -> list[tuple]:
        """(sweep name, point index, label) in first-seen order."""
        return list(dict.fromkeys((r["sweep"], int(r["point"]), self.jobs[k].label) for k, r in enumerate(self.rows)))

    def jobs_of(self, sweep: str, point: int) -> list[Job]:
        return [j for r, j in zip(self.rows, self.jobs) if r["sweep"] == sweep and int(r["point"]) == point]


def build_sweep(sources, engine: str, law: str | None = None, out_dir=None, steps: int = 0,
                seeds=None, points=None) -> Sweep:
    """Read every source (tables, or sweeps converted to tables) into a :class:`Sweep`; ``seeds``/``points``
    keep only those seeds / point indices."""
    if engine not in ENGINES:
        raise SweepError(f"unknown engine '{engine}' (choose from {', '.join(ENGINES)})")
    sweep = Sweep(list(sources), engine, law)
    for source in sources:
        source = str(source)
        if is_table(source):
            if steps:
                raise SweepError("--steps applies to a sweep TOML; a table carries its own 'steps' column")
            rows, table = read_table(source), Path(source)
        else:
            rows, table = sweep_table(source, law or DEFAULT_LAW[engine], steps, out_dir)
        if seeds:
            rows = [r for r in rows if int(r["seed"]) in seeds]
        if points is not None:
            rows = [r for r in rows if int(r["point"]) in points]
        sweep.rows += rows
        sweep.tables.append(table)
    if not sweep.rows:
        raise SweepError("no table lines left to run (check --seeds / --points)")
    sweep.jobs = [row_job(r, engine, law) for r in sweep.rows]
    return sweep


# ------------------------------------------------------------------------------------------- executors
def say(message: str) -> None:
    print(f"sweep: {message}", file=sys.stderr, flush=True)


def die_with_parent(command: list[str]) -> list[str]:
    """``command`` under ``setpriv --pdeathsig KILL`` where available: the child dies when its parent does."""
    exe = shutil.which("setpriv")
    return [exe, "--pdeathsig", "KILL", "--"] + list(command) if exe else list(command)


def run_command(command: list[str], cwd: str, log: str) -> dict:
    """Run one task's subprocess (on a dask worker); returns its exit status, duration, host and worker pid."""
    started = time.perf_counter()
    Path(log).parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as fh:
        rc = subprocess.run(die_with_parent(command), cwd=cwd, stdout=fh, stderr=subprocess.STDOUT).returncode
    return {"rc": rc, "seconds": time.perf_counter() - started, "host": socket.gethostname(), "pid": os.getpid()}


def pack_command(job: Job, root: Path) -> list[str]:
    """The command that settles ``job``'s packing file (as :func:`compare.jobs.pack_in_subprocess` runs it)."""
    cmd = [jobmod.PYTHON, "-m", "reference", "pack", job.scene, "--seed", str(job.seed), "--out",
           str(job.packing_file(root))]
    for key, value in job.override_dict.items():
        cmd += ["--set", f"{key}={jobmod.toml_value(value)}"]
    return cmd


def reference_batches(todo: list[Job], batch_size: int | None = None) -> list[list[Job]]:
    """:func:`compare.jobs.reference_batches`, each batch then cut into pieces of at most ``batch_size`` runs."""
    batches = jobmod.reference_batches([j for j in todo if j.engine == "reference"])
    if batch_size:
        batches = [b[k:k + batch_size] for b in batches for k in range(0, len(b), batch_size)]
    return batches


def tasks_of(todo: list[Job], root: Path, batch_size: int | None = None) -> list[tuple[list[Job], list[str]]]:
    """The subprocess tasks of :func:`compare.jobs.execute` for ``todo``: (jobs, command), longest first."""
    tasks = [(batch, jobmod.batch_command(batch, root)) for batch in reference_batches(todo, batch_size)]
    tasks += [([j], jobmod.yade_command(j, root)) for j in todo if j.engine == "yade"]
    tasks.sort(key=lambda t: -jobmod.task_cost(t[0]))
    return tasks


@dataclass
class Execution:
    """What an executor did: the job report, the number of subprocess tasks it ran (retries included)."""

    report: Report
    tasks_run: int = 0
    seconds: float = 0.0


def split_done(jobs: list[Job], root: Path) -> tuple[list[Job], Report]:
    unique = list(dict.fromkeys(jobs))
    todo = [j for j in unique if not j.done(root)]
    return todo, Report([Outcome(j, True, 0, "already complete") for j in unique if j not in todo])


def execute_local(jobs: list[Job], root: Path, workers: int = 2, batch_size: int | None = None) -> Execution:
    """:func:`compare.jobs.execute` (thread pool of subprocesses, reference jobs batched); with ``batch_size``
    the same pool with reference batches of at most that many runs (a run that blows up fails its whole
    batch, so small batches confine a failure to its own point)."""
    todo, report = split_done(jobs, root)
    tasks = tasks_of(todo, root, batch_size) if todo else []
    if batch_size is None:
        report = jobmod.execute(jobs, root, workers, progress=say)
    elif tasks:
        from concurrent.futures import ThreadPoolExecutor, as_completed
        log_dir = Path(root) / "logs"
        log_dir.mkdir(parents=True, exist_ok=True)
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(lambda j: jobmod.pack_in_subprocess(j, root, log_dir),
                          {j.packing_file(root): j for j in todo}.values()))
            futures = [pool.submit(jobmod.run_task, batch, cmd, root, log_dir) for batch, cmd in tasks]
            for k, future in enumerate(as_completed(futures), 1):
                outcomes = future.result()
                report.outcomes += outcomes
                bad = sum(not o.ok for o in outcomes)
                say(f"[{k}/{len(tasks)}] {outcomes[0].job.engine} {outcomes[0].job.label} s{outcomes[0].job.seed} "
                    f"{len(outcomes)} run(s) in {outcomes[0].seconds:.0f} s" + (f", {bad} FAILED" if bad else ""))
    retries = sum(1 for o in report.outcomes if o.attempts == 2)
    return Execution(report, len(tasks) + retries)


def dask_client(address, workers: int):
    """(client, cluster): a Client of ``address`` (a string or an existing Client), or of a new loopback-only
    LocalCluster of ``workers`` single-threaded processes (cluster is None unless we made it)."""
    from distributed import Client, LocalCluster
    if address is not None and not isinstance(address, str):
        return address, None
    if address:
        return Client(address), None
    # Every HTTP server pinned to loopback: with dashboard_address=None, distributed 2022.12 still starts the
    # scheduler's HTTP server on 0.0.0.0:8787 and each worker's on 0.0.0.0 (random port).
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           scheduler_port=0, dashboard_address=LOOPBACK_HTTP, worker_dashboard_address=LOOPBACK_HTTP,
                           silence_logs=40)
    return Client(cluster), cluster


def execute_dask(jobs: list[Job], root: Path, workers: int = 2, address=None,
                 batch_size: int | None = None) -> Execution:
    """Run the jobs not done as dask tasks (packings first, then reference batches and YADE runs).

    ``address``: a scheduler address, an existing ``distributed.Client`` (left open), or None for a new
    LocalCluster (closed at the end). A task that fails or leaves a job undone is resubmitted once.
    """
    root = Path(root)
    todo, report = split_done(jobs, root)
    if not todo:
        return Execution(report, 0)
    from distributed import as_completed
    log_dir = root / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    client, cluster = dask_client(address, workers)
    started, n_tasks = time.perf_counter(), 0
    try:
        say(f"dask scheduler {client.scheduler.address}, {len(client.scheduler_info()['workers'])} worker(s)")
        packs = {j.packing_file(root): j for j in todo if not j.packing_file(root).exists()}
        for path in packs:
            path.parent.mkdir(parents=True, exist_ok=True)
        futures = [client.submit(run_command, pack_command(j, root), str(jobmod.ROOT),
                                 str(log_dir / f"pack-{p.stem}.log"), pure=False) for p, j in packs.items()]
        n_tasks += len(futures)
        for future in as_completed(futures):
            try:
                future.result()
            except Exception as err:  # a missing packing is made by the run task itself, or fails it
                say(f"packing task failed: {type(err).__name__}: {err}")
        if packs:
            say(f"{sum(p.exists() for p in packs)}/{len(packs)} packing(s) ready")
        pending = {}
        for batch, cmd in tasks_of(todo, root, batch_size):
            log = str(log_dir / f"{batch[0].key()}.log")
            pending[client.submit(run_command, cmd, str(jobmod.ROOT), log, pure=False)] = (batch, cmd, log, 1)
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
            if not all(done) and attempt == 1:
                say(f"task of {len(batch)} run(s) ({batch[0].label} s{batch[0].seed}...) failed ({message}); "
                    "retrying once")
                jobmod.clear_failed(batch, root)
                retry = client.submit(run_command, cmd, str(jobmod.ROOT), log, pure=False)
                pending[retry] = (batch, cmd, log, 2)
                queue.add(retry)
                n_tasks += 1
                continue
            finished += 1
            seconds = result["seconds"] if result else 0.0
            report.outcomes += [Outcome(j, ok, attempt, "" if ok else message, seconds) for j, ok in zip(batch, done)]
            bad = done.count(False)
            say(f"[{finished}/{total}] {batch[0].engine} {batch[0].scene} {len(batch)} run(s) in {seconds:.0f} s"
                + (f" on {result['host']} pid {result['pid']}" if result else "") + (f", {bad} FAILED" if bad else ""))
    finally:
        if cluster is not None:
            client.close()
            cluster.close()
    return Execution(report, n_tasks, time.perf_counter() - started)


def execute_yade_batch(sweep: Sweep, root: Path, workers: int = 2, allow_network: bool = False) -> Execution:
    """Run the YADE jobs not done through yade-batch (network-isolated), one retry of the lines left undone."""
    from yade_scenes.batch.launch import BatchUnavailable, run_batch
    from yade_scenes.batch.tables import format_table
    if sweep.engine != "yade":
        raise SweepError("--executor yade-batch runs YADE jobs only: use --engine yade, or --executor local|dask "
                         "for the reference")
    root = Path(root)
    todo, report = split_done(sweep.jobs, root)
    if not todo:
        return Execution(report, 0)
    log_dir = root / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    for job in {j.packing_file(root): j for j in todo}.values():
        jobmod.pack_in_subprocess(job, root, log_dir)
    row_of = {j: r for r, j in zip(sweep.rows, sweep.jobs)}
    started, n_tasks, remaining = time.perf_counter(), 0, list(todo)
    for attempt in (1, 2):
        if attempt == 2:
            jobmod.clear_failed(remaining, root)
            say(f"{len(remaining)} yade-batch line(s) failed; retrying them once")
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
        remaining = [j for j in remaining if not j.done(root)]
        if not remaining:
            break
    report.outcomes += [Outcome(j, j.done(root), attempt, "" if j.done(root) else
                                f"yade-batch left it incomplete; logs in {log_dir / 'yade-batch'}") for j in todo]
    return Execution(report, n_tasks, time.perf_counter() - started)


def run_sweep(sweep: Sweep, root, executor: str = "local", workers: int = 2, address=None,
              allow_network: bool = False, batch_size: int | None = None) -> Execution:
    """Run the sweep's jobs that are not done with ``executor`` (local | yade-batch | dask)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    todo, _ = split_done(sweep.jobs, root)
    say(f"{len(sweep.jobs)} run(s) in {len(sweep.points())} point(s); {len(sweep.jobs) - len(todo)} already "
        f"complete, {len(todo)} to run ({executor}, engine {sweep.engine})")
    started = time.perf_counter()
    if executor == "local":
        result = execute_local(sweep.jobs, root, workers, batch_size)
    elif executor == "dask":
        result = execute_dask(sweep.jobs, root, workers, address, batch_size)
    elif executor == "yade-batch":
        result = execute_yade_batch(sweep, root, workers, allow_network)
    else:
        raise SweepError(f"unknown executor '{executor}' (choose from local, yade-batch, dask[=ADDRESS])")
    result.seconds = time.perf_counter() - started
    return result


# ------------------------------------------------------------------------------------------ collection
def label_params(label: str) -> dict:
    """``'Gamma=2,f=20'`` → {'Gamma': 2.0, 'f': 20.0}; parts that are not ``name=number`` are skipped."""
    params = {}
    for part in label.split(","):
        name, _, value = part.partition("=")
        try:
            params[name.strip()] = float(value)
        except ValueError:
            continue
    return params


def seed_values(meta: dict, series: dict) -> dict:
    """One run's numbers: theta (Estimate of ⟨θ⟩ over the scene's window) and, vibrated, c_dmu and fs_net."""
    from compare.observables import phase, summary, windows
    scene = meta["scene"]
    out = {"theta": summary.heap_estimate(series, scene)}
    frequency = drive_frequency(scene)
    if frequency is not None and np.all(np.isfinite(series["phase"])):
        first = windows.first_cycle(scene, windows.analysis_window(scene, int(series["step"][-1]))[0])
        try:
            summary = phase.vibration_summary(series, frequency, n_last=None, first=first)
            out["c_dmu"], out["fs_net"] = summary["c_down_minus_up"], summary["fs_net"]
        except (ValueError, IndexError) as err:
            say(f"vibration summary unavailable: {err}")
    return out


@dataclass
class PointResult:
    sweep: str
    point: int
    label: str
    params: dict
    engine: str
    law: str
    n_seeds: int
    n_done: int
    theta: object            # stats.Estimate over seeds
    theta_seeds: list        # each complete seed's own ⟨θ⟩, deg
    theta_block_se: float    # within-run blocked errors combined, sqrt(sum se_i^2) / n
    window: tuple | None     # (first, last) step of the θ average
    c_dmu: object | None
    fs_net: object | None
    status: str
    run_dirs: list


def collect(sweep: Sweep, root, report: Report | None = None) -> list[PointResult]:
    """One :class:`PointResult` per point, from the complete run directories under ``root``."""
    from compare.observables import stats
    from reference.outputs import RunIncomplete, load_run
    root = Path(root)
    failed = {o.job for o in (report.failed if report else [])}
    results = []
    for name, index, label in sweep.points():
        point_jobs = sweep.jobs_of(name, index)
        values, dirs = [], []
        for job in point_jobs:
            d = job.run_dir(root)
            dirs.append(str(d))
            try:
                values.append(seed_values(*load_run(d)))
            except RunIncomplete:
                continue
        n = len(values)
        theta = stats.seed_mean([v["theta"] for v in values])
        block = math.sqrt(sum(v["theta"].se ** 2 for v in values)) / n if n else math.nan
        windows = {v["theta"].window for v in values}

        def over_seeds(key):
            items = [v[key] for v in values if key in v]
            return stats.seed_mean(items) if items else None

        if n == len(point_jobs):
            status = "complete"
        elif any(j in failed for j in point_jobs):
            status = f"failed ({len(point_jobs) - n} of {len(point_jobs)} runs)"
        else:
            status = f"incomplete ({n}/{len(point_jobs)})"
        results.append(PointResult(Path(name).stem, index, label, label_params(label), sweep.engine,
                                   point_jobs[0].law, len(point_jobs), n, theta,
                                   [v["theta"].mean for v in values], block,
                                   windows.pop() if len(windows) == 1 else None, over_seeds("c_dmu"),
                                   over_seeds("fs_net"), status, dirs))
    return results


def result_columns(results: list[PointResult]) -> dict:
    """Column name → list of values (one per point): the results table."""
    names = list(dict.fromkeys(k for r in results for k in r.params))
    est = lambda e, attr: (getattr(e, attr) if e is not None else math.nan)  # noqa: E731
    cols = {"sweep": [r.sweep for r in results], "point": [r.point for r in results],
            "label": [r.label for r in results]}
    for name in names:
        cols[f"param_{name}"] = [r.params.get(name, math.nan) for r in results]
    cols.update({
        "engine": [r.engine for r in results], "law": [r.law for r in results],
        "n_seeds": [r.n_seeds for r in results], "n_done": [r.n_done for r in results],
        "theta_mean_deg": [r.theta.mean for r in results], "theta_se_deg": [r.theta.se for r in results],
        "theta_block_se_deg": [r.theta_block_se for r in results],
        "theta_seeds_deg": [";".join(f"{t:.4g}" for t in r.theta_seeds) for r in results],
        "window_first_step": [r.window[0] if r.window else math.nan for r in results],
        "window_last_step": [r.window[1] if r.window else math.nan for r in results],
        "c_down_minus_up": [est(r.c_dmu, "mean") for r in results],
        "c_down_minus_up_se": [est(r.c_dmu, "se") for r in results],
        "fs_net_dyn": [est(r.fs_net, "mean") for r in results],
        "fs_net_se_dyn": [est(r.fs_net, "se") for r in results],
        "status": [r.status for r in results], "run_dirs": [";".join(r.run_dirs) for r in results]})
    return cols


def write_results(results: list[PointResult], stem) -> tuple[Path, Path]:
    """Write ``stem.csv`` and ``stem.npz`` (the same columns; NPZ strings as unicode arrays)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    cols = result_columns(results)
    csv_path, npz_path = stem.with_suffix(".csv"), stem.with_suffix(".npz")
    tmp = csv_path.with_name(csv_path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for k in range(len(results)):
            writer.writerow([format_cell(cols[c][k]) for c in cols])
    tmp.replace(csv_path)
    arrays = {c: np.array(v) for c, v in cols.items()}
    tmp = npz_path.with_name(npz_path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(npz_path)
    return csv_path, npz_path


def format_cell(value) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def plot_results(results: list[PointResult], path, x: str | None = None, title: str = "") -> Path | None:
    """⟨θ⟩ (± seed SE, else the within-run blocked SE, dashed caps) vs the parameter ``x`` (default: the first
    label parameter that varies), one line per value of the other varying parameters, one panel per sweep."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sweeps = list(dict.fromkeys(r.sweep for r in results))
    fig, axes = plt.subplots(1, len(sweeps), figsize=(5.2 * len(sweeps), 4.0), sharey=True, squeeze=False)
    for ax, name in zip(axes[0], sweeps):
        rows = [r for r in results if r.sweep == name]
        varying = [k for k in dict.fromkeys(k for r in rows for k in r.params)
                   if len({r.params.get(k) for r in rows}) > 1]
        xname = x if x in varying else (varying[0] if varying else None)
        others = [k for k in varying if k != xname]
        groups: dict = {}
        for k, r in enumerate(rows):
            key = tuple((o, r.params.get(o)) for o in others)
            groups.setdefault(key, []).append((r.params.get(xname, k) if xname else k, r))
        for colour, (key, members) in enumerate(groups.items()):
            members.sort(key=lambda m: m[0])
            xs = np.array([m[0] for m in members], float)
            ys = np.array([m[1].theta.mean for m in members], float)
            se = np.array([m[1].theta.se if np.isfinite(m[1].theta.se) else m[1].theta_block_se for m in members])
            text = ", ".join(f"{o} = {v:g}" for o, v in key) or name
            c = f"C{colour % 10}"
            ax.errorbar(xs, ys, yerr=se, marker="o", capsize=3, color=c, label=text)
            partial = np.array([m[1].n_done < m[1].n_seeds for m in members])
            if partial.any():  # seeds missing: open markers (error bar: within-run blocked SE if one seed)
                ax.plot(xs[partial], ys[partial], "o", mfc="white", mec=c, zorder=3)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(xname or "point")
        ax.set_title(name, fontsize=10)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel("⟨θ⟩ (deg), seed mean ± SE")
    if title:
        fig.suptitle(title + "   (open marker: seeds missing)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def format_results(results: list[PointResult]) -> str:
    """The results as a fixed-width text table (stdout)."""
    lines = [f"{'sweep':24s} {'label':18s} {'seeds':>5s} {'<theta> deg':>16s} {'c_down-c_up':>16s} "
             f"{'f_s net dyn':>18s}  status"]
    for r in results:
        def pm(e, fmt):
            if e is None or not np.isfinite(e.mean):
                return "-"
            return f"{e.mean:{fmt}} ± {e.se:{fmt}}" if np.isfinite(e.se) else f"{e.mean:{fmt}}"
        theta = pm(r.theta, ".2f") if r.n_done > 1 or not r.n_done else \
            f"{r.theta.mean:.2f} (±{r.theta_block_se:.2f}b)"
        lines.append(f"{r.sweep:24s} {r.label:18s} {r.n_done:>2d}/{r.n_seeds:<2d} {theta:>16s} "
                     f"{pm(r.c_dmu, '.3f'):>16s} {pm(r.fs_net, '.1f'):>18s}  {r.status}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``python3 -m compare sweep`` (for :mod:`compare.cli`)."""
    parser.add_argument("sources", nargs="+", metavar="TABLE",
                        help="yade-batch table(s) (yade_scenes/batch/*.table), or sweep name(s) / .toml file(s), "
                             "converted to tables in OUT/tables")
    parser.add_argument("--engine", choices=ENGINES, required=True)
    parser.add_argument("--law", choices=("lee1993", "hertz-mindlin"),
                        help="contact law (default: the table's 'law' column; for a sweep TOML lee1993 with the "
                             "reference, hertz-mindlin with YADE)")
    parser.add_argument("--executor", default="local", metavar="local|yade-batch|dask[=ADDRESS]",
                        help="local: thread pool of subprocesses (default); yade-batch: YADE's batch runner "
                             "(engine yade); dask: a distributed scheduler at ADDRESS, or a loopback LocalCluster")
    parser.add_argument("--workers", type=int, default=2, help="parallel tasks / LocalCluster workers (default 2)")
    parser.add_argument("--out", type=Path, required=True,
                        help="sweep directory: runs/, packings/, logs/, tables/ and the results")
    parser.add_argument("--batch-size", type=int, metavar="K",
                        help="reference: at most K runs per vectorised batch (default: as many as fit 6000 discs); "
                             "a run that blows up fails its whole batch, so K = 1 confines failures to their point")
    parser.add_argument("--steps", type=int, default=0, help="driven steps per run (sweep TOML only; 0 = its own)")
    parser.add_argument("--seeds", type=int, nargs="+", help="run only these seeds")
    parser.add_argument("--points", type=int, nargs="+", help="run only these point indices")
    parser.add_argument("--x", help="label parameter on the plot's x axis (default: the first one that varies)")
    parser.add_argument("--collect-only", action="store_true", help="run nothing; collect what is complete")
    parser.add_argument("--allow-network", action="store_true",
                        help="yade-batch: run even where 'unshare -rn' is refused (it then listens on 0.0.0.0)")


def parse_executor(text: str) -> tuple[str, str | None]:
    name, _, address = text.partition("=")
    if name not in EXECUTORS:
        raise SweepError(f"unknown executor '{text}' (choose from local, yade-batch, dask, dask=ADDRESS)")
    if address and name != "dask":
        raise SweepError(f"executor '{name}' takes no address")
    return name, address or None


def main(args) -> int:
    """Run ``python3 -m compare sweep`` with parsed ``args``; returns the exit status."""
    try:
        executor, address = parse_executor(args.executor)
        if executor == "yade-batch" and args.engine != "yade":
            raise SweepError("--executor yade-batch runs YADE jobs only: use --engine yade, or --executor "
                             "local|dask for the reference")
        if args.workers < 1:
            raise SweepError("--workers must be >= 1")
        if args.batch_size is not None and args.batch_size < 1:
            raise SweepError("--batch-size must be >= 1")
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
    results = collect(sweep, args.out, report)
    law = results[0].law if results else (args.law or DEFAULT_LAW[args.engine])
    stem = Path(args.out) / f"sweep-{args.engine}-{law}"
    csv_path, npz_path = write_results(results, stem)
    png = plot_results(results, stem.with_suffix(".png"), args.x, f"{args.engine} / {law}")
    print(format_results(results))
    say(f"{execution.tasks_run} task(s) run in {execution.seconds:.0f} s; results {csv_path}, {npz_path}, plot {png}")
    return EXIT_OK if all(r.status == "complete" for r in results) else EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python3 -m compare.sweep", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return parser


def cli(argv=None) -> int:
    return main(build_parser().parse_args(argv))


if __name__ == "__main__":
    from compare import sweep as _module  # run the importable module's code, so dask pickles by reference
    sys.exit(_module.cli())
