"""The ``run`` command: validate the input here, run YADE in a child process, report.

Steps: resolve the scene (preset or .toml, ``--set`` overrides, ``--steps``), get the packing (``--packing``, the
scene's explicit particle list, or :func:`reference.packing.make_packing` with ``--seed``), check the law's
parameters; all before anything is written, so that bad input exits 2 with nothing on disk. Then write
``DIR/packing.npz`` (when made here), start ``python3 -m yade_scenes.worker`` with the job on stdin, show its
progress, and keep its log in ``DIR/yade.log``. A worker that dies (a C++ abort: rc 134 / SIGABRT, a kill, a
Python error) is reported with its exit status and the tail of its log, and the run directory is marked
failed (``status: failed`` in meta.json), so it never looks complete.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

from reference.outputs import RunIncomplete, load_run, read_meta, write_json_atomic
from reference.packing import PackingError, explicit_packing, load_packing, make_packing, save_packing
from reference.scenes import SceneError, load_scene, parse_override

from .build import LAWS
from .worker import MARK

REPO = Path(__file__).resolve().parents[1]
EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 1
LOG_TAIL_LINES = 25


class BadInput(ValueError):
    """Input that the CLI refuses (exit status 2, nothing written)."""


class RunFailed(RuntimeError):
    """The YADE worker did not produce a complete run."""


# -- input ------------------------------------------------------------------------------------------------
def resolve_scene(name: str, sets: list[str], steps: int | None) -> dict:
    """The resolved scene with ``KEY=VALUE`` overrides and ``--steps``; raises BadInput."""
    try:
        overrides = dict(parse_override(text) for text in sets)
        if steps is not None:
            overrides["run.steps"] = steps
        return load_scene(name, overrides)
    except SceneError as err:
        raise BadInput(str(err)) from None


def obtain_packing(scene: dict, packing_file: str | None, seed: int, progress=None) -> tuple[dict, bool]:
    """(packing, made_here): read ``packing_file``, or the explicit list, or settle a new one."""
    try:
        if packing_file:
            return load_packing(packing_file, scene), False
        if scene["particles"]["radii"] == "explicit":
            return explicit_packing(scene), True
        return make_packing(scene, seed, progress), True
    except PackingError as err:
        raise BadInput(str(err)) from None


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
    if (out / "meta.json").exists():
        try:
            status = read_meta(out).get("status")
        except RunIncomplete:
            status = None
        if status == "complete":
            raise BadInput(f"{out} already holds a complete run; choose another --out")


# -- progress -------------------------------------------------------------------------------------------------
class Progress:
    """A progress bar on stderr: tqdm when installed, else one rewritten line."""

    def __init__(self, total: int, label: str):
        self.total, self.label, self.done = total, label, 0
        self.started = time.perf_counter()
        try:
            from tqdm import tqdm
            self.bar = tqdm(total=total, desc=label, unit="step", file=sys.stderr, dynamic_ncols=True,
                            disable=None)
        except ImportError:
            self.bar = None

    def update(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.done)
        else:
            rate = done / max(time.perf_counter() - self.started, 1e-9)
            sys.stderr.write(f"\r{self.label}: {done}/{self.total} steps ({rate:.0f} steps/s)")
            sys.stderr.flush()
        self.done = done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        else:
            sys.stderr.write("\n")


def settle_progress():
    """progress(step, ke) for make_packing: one rewritten line on stderr."""
    def show(step, ke):
        sys.stderr.write(f"\rsettling the packing: {step} steps, kinetic energy per disc {ke:.2e} erg")
        sys.stderr.flush()
    return show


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
    """Run the worker on ``job``; raises RunFailed (after marking the run failed) unless it completes."""
    log_path = out / "yade.log"
    env = {**os.environ, "OMP_NUM_THREADS": str(job["threads"]), "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    tail: deque[str] = deque(maxlen=LOG_TAIL_LINES)
    bar = None if quiet else Progress(job["scene"]["run"]["steps"], label)
    done_seen = False
    with open(log_path, "w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "yade_scenes.worker"], cwd=str(REPO), env=env,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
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
                    continue
                log.write(line)
                log.flush()
                tail.append(line.rstrip("\n"))
            rc = proc.wait()
        except KeyboardInterrupt:
            proc.kill()
            proc.wait()
            mark_failed(out, "interrupted (KeyboardInterrupt)", job)
            raise
        finally:
            if bar is not None:
                bar.close()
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


# -- the command ------------------------------------------------------------------------------------------------
def run_command(args) -> int:
    """``run``: returns the exit status."""
    try:
        scene = resolve_scene(args.scene, args.set or [], args.steps)
        check_law(scene, args.law)
        out = Path(args.out)
        check_out_dir(out)
        packing, made = obtain_packing(scene, args.packing, args.seed,
                                       None if args.quiet else settle_progress())
        if made and not args.quiet and scene["particles"]["radii"] != "explicit":
            sys.stderr.write("\n")
    except BadInput as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_BAD_INPUT
    out.mkdir(parents=True, exist_ok=True)
    if made:
        save_packing(out / "packing.npz", packing)
        packing_file = str((out / "packing.npz").resolve())
    else:
        packing_file = str(Path(args.packing).resolve())
    job = {"scene": scene, "packing": packing_file, "law": args.law, "out": str(out.resolve()),
           "seed": packing.get("seed") if not made or scene["particles"]["radii"] == "explicit" else args.seed,
           "threads": args.threads, "extra_meta": {"cli": " ".join(sys.argv)}}
    label = f"{scene['name']} yade/{args.law}"
    try:
        run_worker(job, out, label, quiet=args.quiet)
    except RunFailed as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_RUN_FAILED
    meta, _ = load_run(out)
    print(f"{label}: {meta['steps_done']} steps in {meta['wall_clock_s']:.1f} s ({meta['particle_steps_per_s']:.0f} "
          f"particle-steps/s) -> {out} (observables: python3 -m compare summary {out})")
    return 0
