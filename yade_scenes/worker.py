"""Child process that runs one YADE simulation: ``/usr/bin/python3 -m yade_scenes.worker < job.json``.

The CLI (:mod:`.runner`) starts this module in a subprocess, so that a C++ abort inside YADE (rc 134 and the
like) kills only the child and is reported by the parent. The job is a JSON object on stdin::

    {"scene": resolved scene, "packing": packing file, "law": "hertz-mindlin" | "lee1993", "out": run dir,
     "seed": int | null, "threads": int, "extra_meta": {...}}

Protocol lines on stdout start with :data:`MARK`: ``progress DONE TOTAL`` while running and ``done`` at the
end; everything else (YADE's own messages) is log. Exit status 0 = complete run, 1 = Python error (the run is
marked failed by the Recorder). Test hook: ``YADE_SCENES_TEST_ABORT=K`` calls ``os.abort()`` once step K is
sampled, to exercise the parent's crash handling.
"""
from __future__ import annotations

import json
import os
import sys
import traceback

MARK = "@@yade_scenes"
ABORT_ENV = "YADE_SCENES_TEST_ABORT"


def emit(*words) -> None:
    """One protocol line on stdout."""
    sys.stdout.write(" ".join([MARK, *map(str, words)]) + "\n")
    sys.stdout.flush()


def progress_reporter(abort_at: int | None):
    """progress(done, total) callback: a protocol line, and the abort test hook."""
    def progress(done: int, total: int) -> None:
        emit("progress", done, total)
        if abort_at is not None and done >= abort_at:
            sys.stderr.write(f"{ABORT_ENV}={abort_at}: aborting at step {done}\n")
            sys.stderr.flush()
            os.abort()
    return progress


def main() -> int:
    job = json.load(sys.stdin)
    from .yadeimport import import_yade
    yade = import_yade(job.get("threads", 1))
    from reference.packing import load_packing
    from .simulate import run_simulation

    abort_at = os.environ.get(ABORT_ENV)
    abort_at = int(abort_at) if abort_at else None
    try:
        packing = load_packing(job["packing"], job["scene"])
        run_simulation(yade, job["scene"], packing, job["law"], job["out"], seed=job.get("seed"),
                       progress=progress_reporter(abort_at), extra_meta=job.get("extra_meta"))
    except Exception:
        traceback.print_exc()
        return 1
    emit("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
