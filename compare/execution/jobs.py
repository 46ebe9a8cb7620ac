"""Jobs: one run of one scene point in one engine, with a deterministic run directory, executed in parallel.

A :class:`Job` names the engine, law, scene, overrides and seed. Its run directory and its packing file
follow from that spec alone, so a sweep or a reproduction that is interrupted and started again finds the
runs it already finished (``status: complete``) and skips them. Every engine starts from the same packing
file for the same (scene parameters, seed). Reference jobs that can share a vectorised step are batched.

Execution: :func:`execute` makes the missing packings, then runs the subprocess tasks of :func:`tasks` —
reference batches (``python3 -m reference batch``), YADE runs (``python3 -m yade_scenes run``) and LAMMPS runs
(``python3 -m compare lammps run``, law lee1993 with the truncated shear history, the one LAMMPS has) — ``workers``
at a time; a failed job is retried once, and failures are reported without losing the other jobs; a job that blew up
in an earlier invocation is reported failed again without running (a blow-up is deterministic). No child
outlives this process, and a Ctrl-C or SIGTERM stops them all at once, their runs resumable (:class:`Children`)
— except LAMMPS's: a LAMMPS run has no ``--resume``, so one that was stopped is marked failed, and the next
invocation clears its run directory and runs it again from its start (:func:`tasks`).
The sweep executors (:mod:`compare.execution.executors`) run the same tasks elsewhere (dask, yade-batch).
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from compare.measured import hook_cost, lammps_cost
from reference.commandline import child_dies_with_us
from reference.outputs import RunIncomplete, read_meta
from reference.scenes import CAP_VARIABLE, load_scene, unordered
from reference.scenes.schema import SCHEMA

PYTHON = "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable  # Debian's, with YADE
ROOT = Path(__file__).resolve().parents[2]  # the project root, above compare/execution/
MAX_BATCH_PARTICLES = 6000
ENGINES = ("reference", "yade", "lammps")  # the engine names a run directory's meta.json records
# Scene parts that shape the settled packing (walls are fixed while settling; run length does not matter).
PACKING_KEYS = ("box", "particles", "contact", "gravity", "packing", "options")
# Overrides inside PACKING_KEYS that do not shape it: settling uses the truncated shear spring whatever the scene
# says (reference.packing.SETTLE_SHEAR_HISTORY), so runs that differ in options.shear_history alone (a LAMMPS job
# and the reference's 'total' run of its scene point) share one packing file.
SETTLING_IGNORES = ("options.shear_history",)
LAMMPS_HISTORY = "truncated"  # LAMMPS's linear_history spring, reset at the Coulomb cap (compare/lammps/mapping.py)
BLOWUP = "BlowUp"  # how both engines' meta.json "error" starts when a run blew up (reference.outputs)


@dataclass(frozen=True)
class Job:
    """One run: ``engine`` is one of :data:`ENGINES`; ``overrides`` a sorted tuple of (dotted key, JSON value),
    those replaced by a later key of the same length dropped (:func:`reference.scenes.unordered`). A LAMMPS job
    carries ``options.shear_history = 'truncated'`` unless its overrides give it (LAMMPS's one history; 'total'
    is refused by ``compare lammps run``)."""

    engine: str
    law: str
    scene: str
    seed: int
    overrides: tuple = ()
    integrator: str = "gear5"
    label: str = "base"

    @staticmethod
    def make(engine, law, scene, seed, overrides=None, integrator="gear5", label="base") -> "Job":
        overrides = unordered(overrides or {})
        if engine == "lammps":
            overrides = {SETTLING_IGNORES[0]: LAMMPS_HISTORY, **overrides}
        items = tuple(sorted((k, json.dumps(v)) for k, v in overrides.items()))
        integrator = {"yade": "leapfrog", "lammps": "velocity-verlet"}.get(engine, integrator)
        return Job(engine, law, scene, int(seed), items, integrator, label)

    @property
    def override_dict(self) -> dict:
        return {k: json.loads(v) for k, v in self.overrides}

    @cached_property
    def _scene(self) -> dict:
        return load_scene(self.scene, self.override_dict)

    def resolved(self) -> dict:
        """The resolved scene (read once per Job; shared, so callers must not modify it). Raises SceneError."""
        return self._scene

    def key(self) -> str:
        spec = json.dumps([self.engine, self.law, self.integrator, self.scene, self.seed, self.overrides])
        return hashlib.sha256(spec.encode()).hexdigest()[:10]

    def run_dir(self, root: Path) -> Path:
        """``ROOT/runs/SCENE/ENGINE/LABEL-sSEED-KEY``, with ``-capped-STEPS`` when ``$LEE1993_MAX_STEPS`` cuts the
        run (:func:`reference.scenes.capped`): a capped run is never found where its full run belongs."""
        engine = f"{self.engine}-{self.law}" + (f"-{self.integrator}" if self.engine == "reference" else "")
        safe = "".join(c if c.isalnum() or c in "-_.=," else "_" for c in self.label)
        run = self.resolved()["run"]
        cap = f"-capped-{run['steps']}" if run.get("uncapped_steps") else ""
        return Path(root) / "runs" / Path(self.scene).stem / engine / f"{safe}-s{self.seed}-{self.key()}{cap}"

    def packing_file(self, root: Path) -> Path:
        """The packing file of this job's (packing-shaping scene parts, seed): those of :data:`PACKING_KEYS`, each
        key of :data:`SETTLING_IGNORES` counted at its schema default whatever the job gives."""
        scene = self.resolved()
        shaping = {k: scene[k] for k in PACKING_KEYS}
        for key in SETTLING_IGNORES:
            table, name = key.split(".")
            shaping[table] = {**shaping[table], name: SCHEMA[table][name].default}
        part = json.dumps(shaping, sort_keys=True)
        digest = hashlib.sha256(part.encode()).hexdigest()[:10]
        return Path(root) / "packings" / f"{digest}-s{self.seed}.npz"  # shared by scenes that settle alike

    def done(self, root: Path) -> bool:
        try:
            return read_meta(self.run_dir(root)).get("status") == "complete"
        except RunIncomplete:
            return False

    def earlier_blowup(self, root: Path) -> str:
        """The error an earlier run of this job recorded when it blew up, '' if it did not: runs are
        bit-reproducible (solo or batched, resumed or not), so a second try would spend the same steps to fail
        at the same one. Any other failure (killed, disk full) is retried."""
        try:
            meta = read_meta(self.run_dir(root))
        except RunIncomplete:
            return ""
        error = str(meta.get("error", ""))
        return error if meta.get("status") == "failed" and error.startswith(BLOWUP) else ""


@dataclass
class Outcome:
    job: Job
    ok: bool
    attempts: int = 0
    message: str = ""
    seconds: float = 0.0


@dataclass
class Report:
    outcomes: list = field(default_factory=list)
    tasks_run: int = 0  # subprocess tasks started, retries included

    @property
    def failed(self) -> list:
        return [o for o in self.outcomes if not o.ok]


def batch_signature(job: Job) -> tuple:
    """Reference jobs with equal signatures can share one vectorised step."""
    scene = job.resolved()
    run = scene["run"]
    return (job.law, job.integrator, run["dt"], run["steps"], run["sample_every"], run["snapshot_every"],
            run["checkpoint_every"], scene["options"]["normal"], scene["options"]["shear_history"],
            scene["gravity"])


def reference_batches(jobs: list[Job], batch_size: int | None = None) -> list[list[Job]]:
    """Group reference jobs into batches of equal signature, at most MAX_BATCH_PARTICLES discs each, and at
    most ``batch_size`` runs each when given (a run that blows up fails its whole batch, so small batches
    confine a failure to its own point)."""
    groups: dict = {}
    for job in jobs:
        groups.setdefault(batch_signature(job), []).append(job)
    batches = []
    for members in groups.values():
        current, size = [], 0
        for job in members:
            n = job.resolved()["box"]["n"]
            if current and size + n > MAX_BATCH_PARTICLES:
                batches.append(current)
                current, size = [], 0
            current.append(job)
            size += n
        batches.append(current)
    if batch_size:
        batches = [b[k:k + batch_size] for b in batches for k in range(0, len(b), batch_size)]
    return batches


def tasks(todo: list[Job], root: Path, batch_size: int | None = None) -> list[tuple[list[Job], list[str]]]:
    """The subprocess tasks that run ``todo``: (jobs, command), reference batches and one per YADE or LAMMPS job,
    longest first (keeps every worker busy to the end). A LAMMPS job's run directory left incomplete by an
    earlier invocation (stopped, hence marked failed: LAMMPS has no --resume) is cleared first
    (:func:`clear_failed`), so that its run starts again from the packing."""
    out = [(batch, batch_command(batch, root))
           for batch in reference_batches([j for j in todo if j.engine == "reference"], batch_size)]
    out += [([j], yade_command(j, root)) for j in todo if j.engine == "yade"]
    lammps = [j for j in todo if j.engine == "lammps"]
    clear_failed(lammps, root)
    out += [([j], lammps_command(j, root)) for j in lammps]
    out.sort(key=lambda t: -task_cost(t[0]))
    return out


def split_done(jobs: list[Job], root: Path) -> tuple[list[Job], Report]:
    """(the distinct jobs still to run, a Report of those already complete and of those that blew up in an
    earlier invocation: :meth:`Job.earlier_blowup`, reported failed again without running)."""
    unique = list(dict.fromkeys(jobs))
    blown = {j: j.earlier_blowup(root) for j in unique if not j.done(root)}
    blown = {j: error for j, error in blown.items() if error}
    todo = [j for j in unique if not j.done(root) and j not in blown]
    report = Report([Outcome(j, True, 0, "already complete") for j in unique if j.done(root)])
    report.outcomes += [Outcome(j, False, 0, f"blew up in an earlier run, kept (remove {j.run_dir(root)} to run it "
                                             f"again): {error}") for j, error in blown.items()]
    return todo, report


def batch_command(batch: list[Job], root: Path) -> list[str]:
    """Write the batch's JSON spec and return the command that runs it."""
    first = batch[0]
    digest = hashlib.sha256("".join(j.key() for j in batch).encode()).hexdigest()[:12]
    spec_dir = Path(root) / "batches"
    spec_dir.mkdir(parents=True, exist_ok=True)
    spec = {"law": first.law, "integrator": first.integrator, "checkpoint": str(spec_dir / f"{digest}.ckpt.npz"),
            "members": [{"scene": j.scene, "overrides": j.override_dict, "seed": j.seed,
                         "packing": str(j.packing_file(root)), "out": str(j.run_dir(root))} for j in batch]}
    path = spec_dir / f"{digest}.json"
    path.write_text(json.dumps(spec, indent=1))
    return [PYTHON, "-m", "reference", "batch", str(path), "--quiet"]


def yade_command(job: Job, root: Path) -> list[str]:
    """The command that runs one YADE job from its packing file."""
    return [PYTHON, "-m", "yade_scenes", "run", job.scene, "--law", job.law, "--seed", str(job.seed),
            "--packing", str(job.packing_file(root)), "--out", str(job.run_dir(root)), "--quiet"] + set_options(job)


def lammps_command(job: Job, root: Path) -> list[str]:
    """The command that runs one LAMMPS job from its packing file (``compare lammps run``; law lee1993)."""
    return [PYTHON, "-m", "compare", "lammps", "run", job.scene, "--law", job.law, "--seed", str(job.seed),
            "--packing", str(job.packing_file(root)), "--out", str(job.run_dir(root)), "--quiet"] + set_options(job)


def pack_command(job: Job, root: Path) -> list[str]:
    """The command that settles ``job``'s packing file, from the overrides that shape it only (those of
    :data:`PACKING_KEYS` but :data:`SETTLING_IGNORES`, the file's digest): runs that share the file settle it
    alike whichever of them makes it, e.g. at the scene's own dt when one of them steps at half of it."""
    return [PYTHON, "-m", "reference", "pack", job.scene, "--seed", str(job.seed), "--out",
            str(job.packing_file(root))] + set_options(job, PACKING_KEYS, SETTLING_IGNORES)


def set_options(job: Job, tables: tuple | None = None, leave_out: tuple = ()) -> list[str]:
    """``--set KEY=VALUE`` for each of the job's overrides (only those of these scene ``tables`` when given; none
    of the keys ``leave_out``)."""
    return [word for key, value in job.override_dict.items()
            if (tables is None or key.split(".")[0] in tables) and key not in leave_out
            for word in ("--set", f"{key}={toml_value(value)}")]


def toml_value(value) -> str:
    """A value as TOML text for ``--set`` (lists, numbers, quoted strings)."""
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def run_task(jobs: list[Job], command: list[str], root: Path, log_dir: Path) -> list[Outcome]:
    """Run one subprocess task (a reference batch, one YADE or one LAMMPS job). Jobs left undone are retried once; the
    members of a failed batch are retried one by one, so that one diverging system cannot sink the others."""
    started = time.perf_counter()
    rc, log = run_logged(command, log_dir / f"{jobs[0].key()}.log")
    messages = {j: f"exit {rc}; log {log}: {tail(log)}" for j in jobs if not j.done(root)}
    for j in jobs_to_retry(jobs, root, attempt=1):
        retry = batch_command([j], root) if j.engine == "reference" else command
        rc, log = run_logged(retry, log_dir / f"{j.key()}.retry.log")
        if not j.done(root):
            messages[j] = f"exit {rc}; log {log}: {tail(log)}"
    elapsed = time.perf_counter() - started
    return [Outcome(j, j.done(root), 2 if j in messages else 1, "" if j.done(root) else messages[j], elapsed)
            for j in jobs]


def child_env(cap: dict | None = None) -> dict:
    """Environment of the job subprocesses: one thread each (the pool runs ``workers`` of them), unbuffered;
    ``cap``: the submitting process's :func:`cap_env`, for a child on another host (a Dask worker)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    if cap is not None:  # the submitter's cap decides, not this host's
        env.pop(CAP_VARIABLE, None)
        env.update(cap)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def cap_env() -> dict:
    """``{LEE1993_MAX_STEPS: value}`` when this process caps its runs, else {}: what a task sent to another host
    carries, so that its run is cut as its job's run directory (:meth:`Job.run_dir`) says."""
    return {CAP_VARIABLE: os.environ[CAP_VARIABLE]} if os.environ.get(CAP_VARIABLE, "").strip() else {}


class Children:
    """The job subprocesses running now. Each dies with this process (SIGTERM: it cleans up as on a Ctrl-C,
    and ends its own children). A Ctrl-C or SIGTERM here reaches the main thread only, while pool threads wait
    for their children: :meth:`stopped_on_interrupt` then ends those children and refuses new ones, so that
    the pool shuts down at once and no job is retried or cleared (an interrupted run stays resumable)."""

    def __init__(self):
        self.lock, self.running, self.stopping = threading.Lock(), set(), False

    def run(self, command: list[str], out) -> int:
        """Run ``command`` (stdout and stderr to the file ``out``) and wait for it; raises KeyboardInterrupt
        when the jobs are being stopped."""
        with self.lock:
            if self.stopping:
                raise KeyboardInterrupt
            proc = subprocess.Popen(command, cwd=ROOT, env=child_env(), stdout=out, stderr=subprocess.STDOUT,
                                    preexec_fn=child_dies_with_us())
            self.running.add(proc)
        try:
            rc = proc.wait()
        except KeyboardInterrupt:  # waiting in the main thread: the child goes too
            proc.terminate()
            proc.wait()
            raise
        finally:
            with self.lock:
                self.running.discard(proc)
        if self.stopping:
            raise KeyboardInterrupt
        return rc

    @contextmanager
    def stopped_on_interrupt(self):
        """A block (inside a pool's ``with``) whose KeyboardInterrupt stops every running child first."""
        self.stopping = False
        try:
            yield
        except KeyboardInterrupt:
            with self.lock:
                self.stopping = True
                for proc in self.running:
                    proc.terminate()
            raise


CHILDREN = Children()


def run_logged(command: list[str], log: Path) -> tuple[int, Path]:
    """Run ``command`` with its output in ``log`` (see :class:`Children`); (exit status, log)."""
    with open(log, "w") as fh:
        return CHILDREN.run(command, fh), log


MAX_ATTEMPTS = 2  # every executor runs a job left undone once more: a second failure is the job's, not a fluke


def jobs_to_retry(jobs: list[Job], root: Path, attempt: int) -> list[Job]:
    """The retry policy of every executor: after try number ``attempt`` (1-based) of a task, the jobs to run
    again — those left undone, their incomplete run directories cleared (:func:`clear_failed`) — or none once
    :data:`MAX_ATTEMPTS` tries have run."""
    if attempt >= MAX_ATTEMPTS:
        return []
    undone = [j for j in jobs if not j.done(root)]
    clear_failed(undone, root)
    return undone


def clear_failed(jobs: list[Job], root: Path) -> None:
    """Before a retry: remove the incomplete run directories of these jobs (the runners refuse to overwrite a
    run directory) — only those whose meta.json one of the engines wrote; anything else is left alone."""
    for j in jobs:
        d = j.run_dir(root)
        if d.exists() and not j.done(root) and written_by_an_engine(d):
            shutil.rmtree(d)


def written_by_an_engine(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a meta.json that one of the engines wrote."""
    try:
        meta = read_meta(run_dir)
    except RunIncomplete:
        return False
    return isinstance(meta, dict) and meta.get("engine") in ENGINES


def tail(path: Path, lines: int = 5) -> str:
    try:
        return " | ".join(Path(path).read_text().strip().splitlines()[-lines:])
    except OSError:
        return ""


def execute(jobs: list[Job], root: Path, workers: int = 2, progress=None, batch_size: int | None = None) -> Report:
    """Run every job that is not done yet, ``workers`` tasks at a time (reference batches of at most
    ``batch_size`` runs when given); returns a :class:`Report` (finished jobs count as ok, jobs that blew up in an
    earlier invocation as failed, not run again: :func:`split_done`). ``progress(text)``
    is told of each packing and task."""
    root = Path(root).absolute()  # the children run in the project's root: a relative root would land there
    todo, report = split_done(jobs, root)
    if not todo:
        return report
    log_dir = root / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    packing_jobs = list({j.packing_file(root): j for j in todo}.values())
    with ThreadPoolExecutor(workers) as pool, CHILDREN.stopped_on_interrupt():
        for path in pool.map(lambda j: pack_in_subprocess(j, root, log_dir), packing_jobs):
            if progress:
                progress(f"packing ready: {path}")
    todo_tasks = tasks(todo, root, batch_size)
    with ThreadPoolExecutor(workers) as pool, CHILDREN.stopped_on_interrupt():
        futures = {pool.submit(run_task, batch, cmd, root, log_dir): batch for batch, cmd in todo_tasks}
        for k, future in enumerate(as_completed(futures), 1):
            outcomes = task_outcomes(future, futures[future], root)
            report.outcomes += outcomes
            if progress:
                bad = sum(not o.ok for o in outcomes)
                first = outcomes[0].job
                progress(f"[{k}/{len(todo_tasks)}] {first.engine} {first.label} s{first.seed} "
                         f"{len(outcomes)} run(s) in {outcomes[0].seconds:.0f} s" + (f", {bad} FAILED" if bad else ""))
    report.tasks_run = len(todo_tasks) + sum(1 for o in report.outcomes if o.attempts == 2)
    return report


def task_outcomes(future, batch: list[Job], root: Path) -> list[Outcome]:
    """The outcomes of a finished task; a task that could not even run (its log or run directory could not
    be written: a full or read-only disk) fails its own jobs only, and its finished runs still count."""
    try:
        return future.result()
    except OSError as err:
        return [Outcome(j, j.done(root), 1, "" if j.done(root) else f"{type(err).__name__}: {err}") for j in batch]


def task_cost(jobs: list[Job]) -> float:
    """Rough relative cost of a task, for scheduling, a YADE native run weighing 1 per step and sqrt(disc): a YADE
    lee1993 run weighs the exact-Eq. (1) hook's measured slowdown against the native law
    (:func:`compare.measured.hook_cost`, compare/BENCHMARKS.md), a LAMMPS run the native law's speed over LAMMPS's
    measured job speed (:func:`compare.measured.lammps_cost`)."""
    first = jobs[0]
    return engine_weight(first) * first.resolved()["run"]["steps"] * sum(j.resolved()["box"]["n"] for j in jobs) ** 0.5


def engine_weight(job: Job) -> float:
    """The cost of a step of ``job``'s engine and law relative to YADE's native law (the reference counts as 1)."""
    if job.engine == "yade" and job.law == "lee1993":
        return hook_cost(job.scene).slowdown
    if job.engine == "lammps":
        return hook_cost(job.scene).native / lammps_cost(job.scene).rate
    return 1.0


def pack_in_subprocess(job: Job, root: Path, log_dir: Path) -> Path:
    """Settle a packing in a child process (keeps both cores busy; the parent only waits)."""
    path = job.packing_file(root)
    if path.exists():
        return path
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        run_logged(pack_command(job, root), log_dir / f"pack-{path.stem}.log")
    except OSError:  # cannot write here: the run task makes the packing itself, or fails and is reported
        pass
    return path
