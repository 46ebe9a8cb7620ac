"""yade-batch job script: one line of a sweep table -> one complete run directory.

Run by ``yade-batch TABLE yade_scenes/batch/sweep_job.py`` (better: ``python3 -m yade_scenes batch TABLE``,
which isolates the network), i.e. under the ``yade`` launcher with ``YADE_BATCH=TABLE:LINE``. Parameters come
from ``utils.readParamsFromTable`` (columns of :mod:`yade_scenes.batch.tables`): sweep, point, label, seed,
law, steps (0 = the sweep's run.steps) and out. The scene is the sweep's base with the sweep's and the point's
overrides (:func:`reference.scenes.point_overrides`); the packing is ``out/packing.npz`` when it is
already there (``compare sweep`` puts the shared one there), else it is made by
:func:`reference.packing.obtain_packing` for that scene and seed and saved there. The run uses the same build/sampler/Recorder code as the
CLI. Exit status 0 = complete run, 1 = error (the run directory is then marked failed).
"""
import os
import sys
import traceback
from pathlib import Path


def find_repo() -> Path:
    """The repository root: $YADE_SCENES_REPO (set by our launcher), this file's location when the launcher
    sets ``__file__`` to it (the yade launcher may set it to itself), else the working directory."""
    if os.environ.get("YADE_SCENES_REPO"):
        return Path(os.environ["YADE_SCENES_REPO"])
    here = Path(globals().get("__file__", "")).resolve()
    if here.name == "sweep_job.py":
        return here.parents[2]
    return Path(os.getcwd())


REPO = find_repo()
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import yade  # noqa: E402  (the launcher has imported it already)
from yade import utils  # noqa: E402


def job_parameters() -> dict:
    """This job's table line (defaults when run by hand without YADE_BATCH)."""
    utils.readParamsFromTable(sweep="sweep-mu-pw", point=0, label="", seed=1, law="hertz-mindlin", steps=0,
                              out="", noTableOk=True)
    from yade.params import table
    return {k: getattr(table, k) for k in ("sweep", "point", "label", "seed", "law", "steps", "out")}


def tag(name: str) -> str:
    """One of O.tags ('' when absent)."""
    try:
        return str(yade.Omega().tags[name])
    except (KeyError, IndexError, RuntimeError):
        return ""


def run_job(p: dict) -> dict:
    """Resolve the scene of the table line, make or reuse the packing, run; returns the run's meta."""
    from reference.packing import load_packing, obtain_packing, save_packing
    from reference.scenes import load_scene, load_sweep, point_overrides
    from yade_scenes.simulate import run_simulation

    if not p["out"]:
        raise ValueError("the table line has no 'out' directory")
    sweep = load_sweep(p["sweep"])
    point = sweep["points"][int(p["point"])]
    scene = load_scene(sweep["base"], point_overrides(sweep, int(p["point"]), int(p["steps"])))
    out = Path(p["out"])
    packing_file = out / "packing.npz"
    if not packing_file.exists():
        save_packing(packing_file, obtain_packing(scene, None, int(p["seed"])))
    packing = load_packing(packing_file, scene)
    extra = {"batch": {"sweep": p["sweep"], "point": int(p["point"]), "label": point["label"],
                       "table_line": tag("line"), "description": tag("description"),
                       "table": os.environ.get("YADE_BATCH", "")}}
    return run_simulation(yade, scene, packing, p["law"], out, seed=int(p["seed"]), extra_meta=extra)


def main() -> int:
    params = job_parameters()
    print(f"yade_scenes sweep job: {params}", flush=True)
    try:
        meta = run_job(params)
    except Exception:
        traceback.print_exc()
        sys.stdout.flush()
        return 1
    print(f"complete: {meta['steps_done']} steps in {meta['wall_clock_s']:.1f} s -> {params['out']}", flush=True)
    return 0


sys.exit(main())
