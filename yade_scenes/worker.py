"""Child process that runs one YADE simulation: ``/usr/bin/python3 -m yade_scenes.worker < job.json``.

The CLI (:mod:`.runner`) starts this module in a subprocess, so that a C++ abort inside YADE (rc 134 and the
like) kills only the child and is reported by the parent. The job is a JSON object on stdin::

    {"scene": resolved scene, "packing": packing file, "law": "hertz-mindlin" | "lee1993", "out": run dir,
     "seed": int | null, "threads": int, "extra_meta": {...}}

With ``"resume": true`` the run continues from ``out/checkpoint.npz`` when there is one.

Protocol lines on stdout start with :data:`MARK`: ``progress DONE TOTAL`` while running, ``failed WHY`` when the
run fails its check (blow-up), ``unwritable [ERRNO, STRERROR, FILENAME]`` (JSON) when a file of the run could not
be written (a full disk) and ``done`` at the end; everything else (YADE's own messages) is log. Exit status
0 = complete run, 1 = failed run, unwritable file or Python error (the run is marked failed by the Recorder
where the disk lets it).

The worker belongs to its parent: it ignores SIGINT (a Ctrl-C reaches the whole process group; the parent stops
the worker and keeps the run resumable) and dies with the parent (``PR_SET_PDEATHSIG``, requested by the parent
when it starts the worker), so that a killed ``run`` leaves its run directory ``running``, resumable from its
last checkpoint, as a killed reference run does. Test hook: ``YADE_SCENES_TEST_ABORT=K`` calls ``os.abort()`` once step K is
sampled, to exercise the parent's crash handling; ``YADE_SCENES_TEST_KILL_PARENT=K`` sends SIGKILL to the parent
once step K is sampled (``kill -9`` of a run at a known step; the worker then dies with it).
"""
from __future__ import annotations

import json
import os
import signal
import sys
import traceback

MARK = "@@yade_scenes"
ABORT_ENV = "YADE_SCENES_TEST_ABORT"
KILL_ENV = "YADE_SCENES_TEST_KILL_PARENT"


def emit(*words) -> None:
    """One protocol line on stdout; when the parent is gone (broken pipe), end here without a word."""
    try:
        sys.stdout.write(" ".join([MARK, *map(str, words)]) + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        os._exit(1)             # leaves the run 'running', resumable, like a kill


def leave_ctrl_c_to_parent() -> None:
    """Ignore SIGINT: the parent stops the worker on a Ctrl-C (and keeps the run resumable)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def progress_reporter(abort_at: int | None, kill_at: int | None):
    """progress(done, total) callback: a protocol line, and the abort and kill test hooks."""
    def progress(done: int, total: int) -> None:
        emit("progress", done, total)
        if abort_at is not None and done >= abort_at:
            sys.stderr.write(f"{ABORT_ENV}={abort_at}: aborting at step {done}\n")
            sys.stderr.flush()
            os.abort()
        if kill_at is not None and done >= kill_at:
            os.kill(os.getppid(), signal.SIGKILL)
            signal.pause()          # PR_SET_PDEATHSIG ends this process
    return progress


def step_from_env(name: str) -> int | None:
    """The step given in a test hook's environment variable, or None."""
    value = os.environ.get(name)
    return int(value) if value else None


def main() -> int:
    job = json.load(sys.stdin)
    leave_ctrl_c_to_parent()
    from .yadeimport import import_yade
    yade = import_yade(job.get("threads", 1))
    from reference.packing import load_packing
    from reference.forces import BlowUp
    from .simulate import run_simulation

    try:
        packing = load_packing(job["packing"], job["scene"])
        run_simulation(yade, job["scene"], packing, job["law"], job["out"], seed=job.get("seed"),
                       progress=progress_reporter(step_from_env(ABORT_ENV), step_from_env(KILL_ENV)), extra_meta=job.get("extra_meta"),
                       resume=job.get("resume", False))
    except BlowUp as err:
        emit("failed", err)
        return 1
    except OSError as err:      # a full disk: the parent reports it in one line, the run stays resumable
        emit("unwritable", json.dumps([err.errno, err.strerror or str(err), err.filename]))
        return 1
    except Exception:
        traceback.print_exc()
        return 1
    emit("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
