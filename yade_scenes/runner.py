"""The ``run`` command: validate the input here, run YADE in a child process, report.

Steps: resolve the scene (preset or .toml, ``--set`` overrides, ``--steps``), get the packing (``--packing``, the
scene's explicit particle list, or :func:`reference.packing.make_packing` with ``--seed``), check the law's
parameters; all before anything is written, so that bad input exits 2 with nothing on disk. Then write
``DIR/packing.npz`` (when made here), start ``python3 -m yade_scenes.worker`` with the job on stdin, show its
progress, and keep its log in ``DIR/yade.log``. A worker that dies (a C++ abort: rc 134 / SIGABRT, a kill, a
Python error) is reported with its exit status and the tail of its log, and the run directory is marked
failed (``status: failed`` in meta.json), so it never looks complete. A run that is killed (the parent or the
worker by a signal, or Ctrl-C, which exits 130) stays ``running`` and continues with ``--resume DIR`` from its
last checkpoint (:mod:`.checkpoint`), as a reference run does.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import zipfile
from collections import deque
from pathlib import Path

from reference.commandline import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, BadInput, child_dies_with_us, hint
from reference.outputs import RunIncomplete, cap_line, load_run, read_meta, write_json_atomic
from reference.ownership import OutputRefused, writer_lock
from reference.packing import (PackingError, explicit_packing, file_hash, load_packing, make_packing,
                               save_packing)
from reference.progress import Progress, settling_reporter
from reference.scenes import SceneError, load_scene, parse_override

from . import checkpoint
from .build import LAWS

DEFAULT_LAW = "hertz-mindlin"
from .worker import MARK

REPO = Path(__file__).resolve().parents[1]
LOG_TAIL_LINES = 25
KILLS = (signal.SIGKILL, signal.SIGTERM, signal.SIGINT, signal.SIGHUP)   # a worker stopped from outside


class RunFailed(RuntimeError):
    """The YADE worker did not produce a complete run."""


class RunKilled(RuntimeError):
    """The worker was stopped from outside by a signal; the run stays resumable."""


class Interrupted(RunKilled):
    """Ctrl-C (SIGINT) here: the worker was stopped; the run stays resumable."""


# -- input ------------------------------------------------------------------------------------------------
def resolve_scene(name: str, sets: list[str], steps: int | None) -> dict:
    """The resolved scene with ``KEY=VALUE`` overrides and ``--steps``; raises BadInput."""
    try:
        overrides = dict(parse_override(text) for text in sets)
        if steps is not None:
            overrides["run.steps"] = steps
        notes = []
        scene = load_scene(name, overrides, notes)
    except SceneError as err:
        raise BadInput(str(err)) from None
    for note in notes:  # what the run's length implied for its transient (reference.scenes.windows_of_run)
        print(f"note: {note}", file=sys.stderr)
    if scene.get("schedule"):  # YADE's friction lives in each interaction's physics, set when it is created
        raise BadInput(f"'schedule.key' = '{scene['schedule']['key']}': a scheduled parameter is run by the "
                       "reference engine only")
    return scene


def obtain_packing(scene: dict, packing_file: str | None, seed: int, progress=None) -> tuple[dict, bool]:
    """(packing, made_here): read ``packing_file``, or the explicit list, or settle a new one."""
    try:
        if packing_file and scene["particles"]["radii"] == "explicit":
            raise PackingError("--packing cannot be combined with explicit positions (particles.radii = "
                               "'explicit'): the scene gives the start")
        if packing_file:
            return load_packing(packing_file, scene), False
        if scene["particles"]["radii"] == "explicit":
            return explicit_packing(scene), True
        return make_packing(scene, seed, progress), True
    except PackingError as err:
        raise BadInput(str(err)) from None
    except (zipfile.BadZipFile, EOFError) as err:       # a truncated or corrupt .npz
        raise BadInput(f"{packing_file}: not a packing file ({err})") from None


def check_law(scene: dict, law: str) -> None:
    """The hertz-mindlin mapping must exist for the scene's parameters; raises BadInput."""
    if law not in LAWS:
        raise BadInput(f"unknown law '{law}' (choose from {', '.join(LAWS)})")
    if law == "hertz-mindlin":
        from reference.mapping import mindlin_materials
        try:
            mindlin_materials(scene)
        except ValueError as err:
            raise BadInput(f"law hertz-mindlin: {err}") from None


def check_out_dir(out: Path) -> None:
    """Refuse a directory that already holds a complete run, or a path that is a file."""
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out} exists and is not a directory")
    parent = next(p for p in [out, *out.absolute().parents] if p.exists())
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise BadInput(f"--out {out}: cannot write in {parent}")
    if (out / "meta.json").exists():
        try:
            status = read_meta(out).get("status")
        except RunIncomplete:
            status = None
        if status == "complete":
            raise BadInput(f"{out} already holds a complete run; choose another --out")


# -- worker -------------------------------------------------------------------------------------------------
def describe_status(rc: int) -> str:
    """'exit code 134 (SIGABRT)' for a signal death (Popen gives -6), 'exit code 1' otherwise."""
    if rc < 0:
        try:
            name = signal.Signals(-rc).name
        except ValueError:
            name = f"signal {-rc}"
        return f"exit code {128 - rc} (killed by {name})"
    return f"exit code {rc}"


def mark_failed(out: Path, error: str, job: dict) -> None:
    """Recorder.fail semantics for a worker that could not mark its own run: status 'failed' in meta.json."""
    meta_path = out / "meta.json"
    try:
        meta = read_meta(out)
    except RunIncomplete:
        meta = {"engine": "yade", "law": job["law"], "scene": job["scene"], "seed": job["seed"]}
    if meta.get("status") == "complete":
        meta["status_note"] = "worker exited abnormally after completing"
    if meta.get("status") == "failed" and meta.get("error"):
        meta["worker_error"] = error            # keep the Recorder's own error message
    else:
        meta["error"] = error
    meta["status"] = "failed"
    write_json_atomic(meta_path, meta)


def run_worker(job: dict, out: Path, label: str, quiet: bool = False) -> None:
    """Run the worker on ``job``; raises RunFailed (after marking the run failed) unless it completes, OSError
    when a file of the run could not be written (a full disk; the worker marked the run failed where the disk
    let it). The worker dies with this process and never outlives this function; the temporary files of a
    checkpoint it was writing when stopped are removed."""
    log_path = out / "yade.log"
    env = {**os.environ, "OMP_NUM_THREADS": str(job["threads"]), "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    tail: deque[str] = deque(maxlen=LOG_TAIL_LINES)
    bar = None if quiet else Progress(job["scene"]["run"]["steps"], label)
    done_seen = False
    failure = unwritable = None
    with open(log_path, "ab" if job.get("resume") else "wb", buffering=0) as log:  # unbuffered: see log_line
        proc = subprocess.Popen([sys.executable, "-m", "yade_scenes.worker"], cwd=str(REPO), env=env,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                preexec_fn=child_dies_with_us(signal.SIGKILL))
        try:
            proc.stdin.write(json.dumps(job))
            proc.stdin.close()
            for line in proc.stdout:
                if line.startswith(MARK):
                    words = line.split()
                    if words[1] == "progress" and bar is not None:
                        bar.update(int(words[2]))
                    elif words[1] == "done":
                        done_seen = True
                    elif words[1] == "failed":
                        failure = line.split(None, 2)[2].strip()
                    elif words[1] == "unwritable":
                        unwritable = OSError(*json.loads(line.split(None, 2)[2]))
                    continue
                log = log_line(log, line)
                tail.append(line.rstrip("\n"))
            rc = proc.wait()
        except KeyboardInterrupt:
            raise Interrupted("interrupted") from None
        finally:
            if proc.poll() is None:
                proc.kill()         # checkpoints are written atomically: any moment will do
                proc.wait()
            checkpoint.remove_stale(out)
            if bar is not None:
                bar.close()
    if unwritable is not None:
        raise unwritable
    if rc < 0 and -rc in KILLS:
        raise RunKilled(f"the YADE worker was killed by {signal.Signals(-rc).name}")
    if failure is not None:
        kept = read_meta(out).get("checkpoint_step")
        raise RunFailed(f"run failed: {failure}" + (f" (last checkpoint: step {kept}, kept)" if kept else ""))
    if rc == 0 and done_seen:
        try:
            load_run(out)
            return
        except RunIncomplete as err:
            problem = f"worker exited normally but the run is incomplete: {err}"
    else:
        problem = f"YADE worker failed with {describe_status(rc)}"
    error = problem + ("; log tail:\n" + "\n".join(tail) if tail else "")
    mark_failed(out, error, job)
    raise RunFailed(f"{problem} (log: {log_path})\n--- last lines of the log ---\n" + "\n".join(tail))


def log_line(log, line: str):
    """Append ``line`` to the worker's log (an unbuffered binary file); returns the log, or None from the first
    line that cannot be written on (a full disk: the log loses its lines, the run and its tail go on)."""
    if log is not None:
        try:
            log.write(line.encode())
        except OSError:
            return None
    return log


# -- the command ------------------------------------------------------------------------------------------------
def new_job(args) -> tuple[dict, Path]:
    """Validate a new run's input, write its packing when made here; returns (job, out). Raises BadInput."""
    if args.scene is None or args.out is None:
        raise BadInput("run needs a SCENE and --out DIR (or --resume DIR)")
    law, seed = args.law or DEFAULT_LAW, 1 if args.seed is None else args.seed
    scene = resolve_scene(args.scene, args.set or [], args.steps)
    check_law(scene, law)
    out = Path(args.out)
    check_out_dir(out)
    packing, made = obtain_packing(scene, args.packing, seed,
                                   None if args.quiet else settling_reporter(f"settling {scene['name']} (seed {seed})"))
    if made and not args.quiet and scene["particles"]["radii"] != "explicit":
        sys.stderr.write("\n")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise BadInput(f"--out {out}: {err.strerror}") from None
    if made:
        save_packing(out / "packing.npz", packing)
        packing_file = str((out / "packing.npz").resolve())
    else:
        packing_file = str(Path(args.packing).resolve())
    job = {"scene": scene, "packing": packing_file, "law": law, "out": str(out.resolve()),
           "seed": packing.get("seed") if not made or scene["particles"]["radii"] == "explicit" else seed,
           "threads": args.threads, "extra_meta": {"cli": " ".join(sys.argv)}}
    return job, out


def resume_job(args) -> tuple[dict, Path]:
    """The job that continues the run in ``args.resume`` (its own scene, law, seed, packing). Raises BadInput."""
    given = [name for name, value in (("SCENE", args.scene), ("--steps", args.steps), ("--set", args.set),
                                      ("--packing", args.packing), ("--seed", args.seed), ("--law", args.law),
                                      ("--out", args.out)) if value is not None]
    if given:
        raise BadInput(f"--resume continues the run with its own settings; drop {', '.join(given)}")
    out = Path(args.resume)
    try:
        meta = read_meta(out)
    except RunIncomplete as err:
        raise BadInput(str(err)) from None
    if meta.get("status") == "complete":
        raise BadInput(f"{out} is already complete; nothing to resume")
    if meta.get("engine") != "yade" or "packing" not in meta:
        raise BadInput(f"{out} is not a run of yade_scenes (engine '{meta.get('engine')}')")
    packing_file, digest = meta["packing"].get("file"), meta["packing"].get("hash")
    try:
        same = file_hash(packing_file) == digest
    except (OSError, TypeError):
        raise BadInput(f"{out}: its packing file {packing_file} is missing") from None
    if not same:
        raise BadInput(f"{out}: its packing file {packing_file} has changed since the run started")
    extra = {"cli": meta.get("cli", ""), "resume_cli": " ".join(sys.argv)}
    job = {"scene": meta["scene"], "packing": packing_file, "law": meta["law"], "out": str(out.resolve()),
           "seed": meta["seed"], "threads": meta.get("threads", args.threads), "extra_meta": extra, "resume": True}
    return job, out


def run_command(args) -> int:
    """``run``: returns the exit status. The run directory's writer lock is held from before its checks to the
    end, so that a second ``run`` of the same directory is refused at once."""
    target, option = (args.resume, "--resume") if args.resume is not None else (args.out, "--out")
    if target is None or (args.resume is None and args.scene is None):
        sys.stderr.write("error: run needs a SCENE and --out DIR (or --resume DIR)\n")
        return EXIT_BAD_INPUT
    try:
        with writer_lock(Path(target), option):
            return run_locked(args)
    except OutputRefused as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_BAD_INPUT


def run_locked(args) -> int:
    """``run`` once its writer lock is held."""
    try:
        job, out = resume_job(args) if args.resume is not None else new_job(args)
    except BadInput as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_BAD_INPUT
    except OSError as err:      # the packing could not be saved (a full disk)
        return unwritable(err, None)
    label = f"{job['scene']['name']} yade/{job['law']}"
    if cap_line(job["scene"]):  # the worker's own line goes to its log
        print(cap_line(job["scene"]), file=sys.stderr, flush=True)
    try:
        run_worker(job, out, label, quiet=args.quiet)
    except OSError as err:
        return unwritable(err, out)
    except RunKilled as err:
        sys.stderr.write(f"{err}: {out} stays resumable ({hint('yade_scenes', 'run', '--resume', out)})\n")
        return EXIT_INTERRUPTED if isinstance(err, Interrupted) else EXIT_FAILED
    except RunFailed as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_FAILED
    meta, _ = load_run(out)
    print(f"{label}: {meta['steps_done']} steps in {meta['wall_clock_s']:.1f} s ({meta['particle_steps_per_s']:.0f} "
          f"particle-steps/s) -> {out} (observables: {hint('compare', 'summary', out)})")
    return 0


def unwritable(err: OSError, out: Path | None) -> int:
    """One line for a file that could not be written (a full disk), saying how to go on; exit status 2."""
    where = f"{err.filename}: " if err.filename else ""
    if out is not None and (out / "meta.json").exists():
        then = f"the run is kept; continue it with: {hint('yade_scenes', 'run', '--resume', out)}"
    else:
        then = "choose a writable output"
    sys.stderr.write(f"error: {where}{err.strerror or err}; {then}\n")
    return EXIT_BAD_INPUT
