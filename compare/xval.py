"""Run one scene in both engines from the same packings and compare them (DESIGN §8, tiers 1–2).

Steps of :func:`cross_validate`:
1. one packing per seed with :mod:`reference.packing` (``python3 -m reference pack``), in ``OUT/packings/``;
2. from each packing, three runs: the reference with ``lee1993`` + ``gear5`` (the paper's model and integrator:
   the tier-2 target), the reference with the chosen law + ``leapfrog`` (YADE's scheme: code-to-code), and YADE
   with the chosen law (``python3 -m yade_scenes run``), each a subprocess; two at a time (this machine has two
   cores), the slow YADE jobs first;
3. two comparisons with :func:`compare.comparison.compare_sets`: *engine* (reference law+leapfrog vs YADE law:
   only engine differences) and *tier 2* (reference lee1993+gear5 vs YADE law: integrator, and for
   ``hertz-mindlin`` the model); plus the trajectories of the first seed (engine pair; reported, not checked,
   as the tier-1 tolerances are derived for the 30-disc tier-1 box);
4. a markdown report with figures (:mod:`compare.report`).

Quick settings (:data:`QUICK`), chosen to finish in a few minutes on 2 cores and to be stationary:
* shear scenes: v_s = 10 cm/s instead of 0.2. DESIGN §8: at v_s = 0.2 θ drifts over 10⁶ steps; at v_s = 10 the
  heap is stationary with a small seed spread. The heap builds over ~2 cm of wall travel (1.5–2×10⁵ steps at
  0.2 cm/s), i.e. ~4 000 steps at 10 cm/s: transient 4 000 steps, window 4 000–12 000.
* vibrated scenes: a 4 cm wide box with 240 discs (same layer depth as Fig. 2's 10 cm / 800), 6 cycles, the
  first cycle excluded: c(φ) and f_s(φ) over 5 cycles.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from compare import comparison
from reference.scenes import load_scene

PY = "/usr/bin/python3"
REPO = Path(__file__).resolve().parents[1]
TIER2_LAW, TIER2_INTEGRATOR = "lee1993", "gear5"

SHEAR_QUICK = {"overrides": {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0],
                             "observables.transient_steps": 4000}, "steps": 12000, "seeds": 3}
VIBRATED_QUICK = {"overrides": {"box.width": 4.0, "box.n": 240, "observables.transient_steps": 1000},
                  "steps": 6000, "seeds": 2}
QUICK = {"asym-shear": SHEAR_QUICK, "mono-shear": SHEAR_QUICK,
         "sym-shear": {"overrides": {"observables.transient_steps": 4000}, "steps": 12000, "seeds": 3},
         "vibrated-bottom": VIBRATED_QUICK, "vibrated-box": VIBRATED_QUICK}
DEFAULT_SEEDS = 4
DEFAULT_TRANSIENT_FRACTION = 0.4  # without --quick and a scene transient: the first 40 % of the run


class JobFailed(RuntimeError):
    """A packing or run subprocess failed; exit status 1 (2 when it rejected its input)."""

    def __init__(self, message, rc):
        super().__init__(message)
        self.rc = rc


@dataclass
class Job:
    label: str
    cmd: list
    out: Path
    log: Path
    cost: float = 1.0  # relative expected run time, for ordering


def log(msg: str) -> None:
    print(f"[xval {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def child_env() -> dict:
    env = dict(os.environ, PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def run_jobs(jobs: list[Job], parallel: int = 2) -> None:
    """Run jobs as subprocesses, ``parallel`` at a time, most expensive first; raise JobFailed on any failure."""
    pending = sorted(jobs, key=lambda j: -j.cost)
    running: list[tuple[Job, subprocess.Popen, float, object]] = []
    failed = None
    done = 0
    while pending or running:
        while pending and len(running) < parallel and failed is None:
            job = pending.pop(0)
            job.log.parent.mkdir(parents=True, exist_ok=True)
            fh = open(job.log, "w")
            proc = subprocess.Popen(job.cmd, cwd=REPO, env=child_env(), stdout=fh, stderr=subprocess.STDOUT)
            running.append((job, proc, time.perf_counter(), fh))
        if failed is not None and not running:
            break
        time.sleep(0.2)
        for item in list(running):
            job, proc, t0, fh = item
            rc = proc.poll()
            if rc is None:
                continue
            fh.close()
            running.remove(item)
            done += 1
            if rc != 0 and failed is None:
                tail = job.log.read_text().strip().splitlines()[-5:]
                failed = JobFailed(f"{job.label} failed (exit {rc}); log {job.log}:\n  " + "\n  ".join(tail), rc)
            log(f"{job.label}: {'done' if rc == 0 else f'FAILED rc={rc}'} in {time.perf_counter() - t0:.1f} s "
                f"({done}/{len(jobs)})")
        if failed is not None:
            pending.clear()
    if failed is not None:
        raise failed


def settings(scene_name: str, quick: bool, seeds: int | None, steps: int | None, overrides: dict) -> dict:
    """Resolved overrides, steps, seeds and transient of a cross-validation."""
    base = QUICK.get(scene_name, {"overrides": {}, "steps": 6000, "seeds": 2}) if quick else {"overrides": {}}
    over = {**base["overrides"], **overrides}
    scene = load_scene(scene_name, over)  # raises SceneError on bad input
    n_steps = steps or base.get("steps") or scene["run"]["steps"]
    transient = scene["observables"]["transient_steps"]
    if "observables.transient_steps" not in over and transient == 0:
        transient = int(DEFAULT_TRANSIENT_FRACTION * n_steps)
        over["observables.transient_steps"] = transient
    elif transient >= n_steps:
        transient = int(DEFAULT_TRANSIENT_FRACTION * n_steps)
        over["observables.transient_steps"] = transient
    load_scene(scene_name, {**over, "run.steps": n_steps})
    return {"overrides": over, "steps": n_steps, "seeds": list(range(1, (seeds or base.get("seeds") or DEFAULT_SEEDS) + 1)),
            "transient": transient, "n": scene["box"]["n"]}


def set_args(overrides: dict) -> list[str]:
    return [arg for k, v in overrides.items() for arg in ("--set", f"{k}={json.dumps(v)}")]


def run_sets(law: str) -> dict:
    """Names of the run sets: key -> (engine, law, integrator)."""
    return {"ref-tier2": ("reference", TIER2_LAW, TIER2_INTEGRATOR),
            "ref-c2c": ("reference", law, "leapfrog"),
            "yade": ("yade", law, None)}


def cross_validate(scene_name: str, out: Path, law: str = "lee1993", seeds: int | None = None,
                   quick: bool = False, steps: int | None = None, overrides: dict | None = None,
                   parallel: int = 2) -> dict:
    """Run everything and return {'settings', 'dirs', 'engine': Comparison, 'tier2': Comparison, 'trajectory'}."""
    cfg = settings(scene_name, quick, seeds, steps, overrides or {})
    out = Path(out)
    if (out / "report.md").exists():
        raise FileExistsError(f"{out} already holds a cross-validation; choose another --out")
    sargs = set_args(cfg["overrides"])
    log(f"{scene_name}: {cfg['n']} discs, {cfg['steps']} steps, seeds {cfg['seeds']}, transient {cfg['transient']}"
        f", law {law}; output {out}")
    t_start = time.perf_counter()
    packs = {s: out / "packings" / f"seed{s}.npz" for s in cfg["seeds"]}
    jobs = [Job(f"packing seed {s}", [PY, "-m", "reference", "pack", scene_name, "--seed", str(s), *sargs,
                                      "--out", str(p)], p, out / "logs" / f"pack-seed{s}.log")
            for s, p in packs.items() if not p.exists()]
    run_jobs(jobs, parallel)
    t_pack = time.perf_counter() - t_start
    dirs: dict[str, list[Path]] = {}
    jobs = []
    yade_cost = 30.0 if law == "lee1993" else 1.5
    for key, (engine, run_law, integ) in run_sets(law).items():
        dirs[key] = []
        for s in cfg["seeds"]:
            d = out / "runs" / f"{key}-{run_law}" / f"seed{s}"
            dirs[key].append(d)
            if (d / "meta.json").exists():
                continue
            common = [scene_name, "--law", run_law, "--steps", str(cfg["steps"]), "--seed", str(s), *sargs,
                      "--packing", str(packs[s]), "--quiet", "--out", str(d)]
            if engine == "reference":
                cmd = [PY, "-m", "reference", "run", *common, "--integrator", integ]
                cost = 2.0 if integ == "gear5" else 1.0
            else:
                cmd = [PY, "-m", "yade_scenes", "run", *common]
                cost = yade_cost
            jobs.append(Job(f"{key} {run_law} seed {s}", cmd, d, out / "logs" / f"{key}-seed{s}.log", cost))
    run_jobs(jobs, parallel)
    t_runs = time.perf_counter() - t_start - t_pack
    loaded = {k: comparison.load_runs(v) for k, v in dirs.items()}
    engine_cmp = comparison.compare_sets(loaded["ref-c2c"], loaded["yade"])
    tier2_cmp = comparison.compare_sets(loaded["ref-tier2"], loaded["yade"])
    try:
        traj = comparison.compare_trajectories(loaded["ref-c2c"][0], loaded["yade"][0])
    except comparison.BadInput as err:
        traj = None
        log(f"trajectory comparison skipped: {err}")
    result = {"scene": scene_name, "law": law, "settings": cfg, "dirs": dirs, "runs": loaded, "engine": engine_cmp,
              "tier2": tier2_cmp, "trajectory": traj, "quick": quick,
              "timing": {"packings_s": t_pack, "runs_s": t_runs}}
    from compare import report  # late import: matplotlib only when a report is written
    result["report"] = report.write_report(result, out)
    result["timing"]["total_s"] = time.perf_counter() - t_start
    log(f"report {result['report']} (total {result['timing']['total_s']:.0f} s)")
    return result
