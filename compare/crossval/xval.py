"""Run one scene in both engines from the same packings and compare them (tiers 1–2).

Steps of :func:`cross_validate` (it returns a :class:`compare.crossval.result.XvalResult`):
1. one packing per seed, ``RUNS_ROOT/packings/<digest>-s<seed>.npz`` (the digest of the scene parts that shape
   the packing: :meth:`compare.execution.jobs.Job.packing_file`); 2. from each packing, three runs
   (:func:`run_sets`): the reference with ``lee1993`` + ``gear5`` (the paper's model and integrator: the tier-2
   target), the reference with the chosen law + ``leapfrog`` (YADE's scheme: code-to-code), and YADE with the
   chosen law — all through :func:`compare.crossval.questions.ask` (deterministic run directories under
   ``OUT/runs/``, reference seeds batched, two tasks at a time; a failed run is left out with its packing's pair);
3. two tables (:func:`xval_questions`, :func:`compare.crossval.comparison.compare_sets`): *engine* (reference
   law+leapfrog vs YADE law: only engine differences) and *tier 2* (reference lee1993+gear5 vs YADE law:
   integrator, and for ``hertz-mindlin`` the model); plus the trajectories of the first seed (engine pair;
   reported, not checked, as the tier-1 tolerances are derived for the 30-disc tier-1 box);
4. a markdown report with figures (:mod:`compare.crossval.report`).

Seeds by power (``power``): after the first batch the seeds grow in rounds, each row's need estimated from the
runs so far (:mod:`compare.crossval.power`), until no row is inconclusive or the seeds or core-minutes allowed
are spent; the report lists each round. Every preset's questions (``xval-all``, XVAL.md):
:mod:`compare.crossval.presets`.

Quick settings (:data:`QUICK`), chosen to finish in a few minutes on 2 cores and to be stationary:
* shear scenes: v_s = 10 cm/s instead of 0.2. At v_s = 0.2 θ drifts over 10⁶ steps; at v_s = 10 the
  heap is stationary with a small seed spread. The heap builds over ~2 cm of wall travel (1.5–2×10⁵ steps at
  0.2 cm/s), i.e. ~4 000 steps at 10 cm/s: transient 4 000 steps, window 4 000–12 000.
* vibrated scenes: a 4 cm wide box with 240 discs (same layer depth as Fig. 2's 10 cm / 800), 4 seeds of 8
  cycles, the first cycle excluded: c(φ) and f_s(φ) over 7 cycles (with so few seeds most rows are
  inconclusive: their equivalence bounds exceed the floors). A vibrated pile needs ~16 cycles to heap
  (Fig. 2), so runs shorter than :data:`HEAP_CYCLES` cycles do not check ⟨θ⟩ (it is pure noise there).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from compare.crossval import comparison
from compare.crossval.questions import Budget, Question, RunSet, ask, failure_reason, set_jobs
from compare.crossval.result import XvalResult, XvalSettings
from reference.commandline import BadInput
from reference.scenes import TRANSIENT, given, load_scene
from reference.scenes.schema import given_key

TIER2_LAW, TIER2_INTEGRATOR = "lee1993", "gear5"

SHEAR_QUICK = {"overrides": {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0],
                             "observables.transient_steps": 4000}, "steps": 12000, "seeds": 3}
VIBRATED_QUICK = {"overrides": {"box.width": 4.0, "box.n": 240, "observables.transient_steps": 1000},
                  "steps": 8000, "seeds": 4}
HEAP_CYCLES = 16  # a vibrated heap needs this many cycles (Fig. 2); shorter runs do not check ⟨θ⟩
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


def log(msg: str) -> None:
    print(f"[xval {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def settings(scene_name: str, quick: bool, seeds: int | None, steps: int | None, overrides: dict) -> XvalSettings:
    """Resolved overrides, steps, seeds (1..``seeds``) and transient of a cross-validation.

    Every change to the scene's protocol that the user did not ask for is logged, one line each: the --quick
    settings, a transient cut to :data:`DEFAULT_TRANSIENT_FRACTION` of the run."""
    base = QUICK.get(scene_name, {"overrides": {}, "steps": 6000, "seeds": 2}) if quick else {"overrides": {}}
    over = {**base["overrides"], **overrides}
    if quick:
        log(quick_text(scene_name, base, overrides, steps, seeds))
    notes = []
    scene = load_scene(scene_name, over, notes, uncapped=True)  # SceneError on bad input; the runs are capped
    for note in notes:
        log(note)
    n_steps = steps or base.get("steps") or scene["run"]["steps"]
    transient = scene["observables"]["transient_steps"]
    if ("observables.transient_steps" not in over and transient == 0) or transient >= n_steps:
        why = "the scene has none" if transient == 0 else f"the scene's {transient} steps leave nothing of it"
        transient = int(DEFAULT_TRANSIENT_FRACTION * n_steps)
        over["observables.transient_steps"] = transient
        log(f"transient cut to {transient} steps, the first {DEFAULT_TRANSIENT_FRACTION:.0%} of the {n_steps}-step "
            f"run: {why}")
    elif not given(over, TRANSIENT) and n_steps != scene["run"]["steps"]:
        key = given_key(scene, TRANSIENT)  # the scene's transient as it gives it, not scaled with the run
        over[f"observables.{key}"] = scene["observables"][key]
    load_scene(scene_name, {**over, "run.steps": n_steps})
    chosen = list(range(1, (seeds or base.get("seeds") or DEFAULT_SEEDS) + 1))
    return XvalSettings(over, n_steps, chosen, transient, scene["box"]["n"])


def quick_text(scene_name: str, base: dict, overrides: dict, steps: int | None, seeds) -> str:
    """The line that says what --quick changes in ``scene_name``: its overrides not given by the user, and
    the steps and seeds unless given."""
    changes = [f"{k} = {v}" for k, v in base["overrides"].items() if k not in overrides]
    if not steps and base.get("steps"):
        changes.append(f"{base['steps']} steps")
    if not seeds and base.get("seeds"):
        changes.append(f"{base['seeds']} seeds")
    return f"--quick changes {scene_name}'s protocol: {', '.join(changes) or 'nothing'}"


def run_sets(law: str, engine_table: bool = True) -> dict[str, RunSet]:
    """The run sets of a cross-validation by key: ``ref-tier2`` (reference lee1993+gear5), ``ref-c2c`` (reference
    law+leapfrog; absent without ``engine_table``) and ``yade`` (YADE with the law)."""
    sets = {"ref-tier2": RunSet("ref-tier2", "reference", TIER2_LAW, TIER2_INTEGRATOR),
            "ref-c2c": RunSet("ref-c2c", "reference", law, "leapfrog"),
            "yade": RunSet("yade", "yade", law)}
    return sets if engine_table else {k: v for k, v in sets.items() if k != "ref-c2c"}


def xval_questions(engine_table: bool = True) -> tuple[Question, ...]:
    """The tables of a cross-validation: *engine* (ref-c2c vs yade, unless not ``engine_table``), then *tier2*
    (ref-tier2 vs yade); with seeds by power the engine table is served first."""
    engine = Question("engine", "engine: reference law+leapfrog vs YADE law", "ref-c2c", "yade")
    tier2 = Question("tier2", "tier 2: reference lee1993+gear5 vs YADE law", "ref-tier2", "yade")
    return (engine, tier2) if engine_table else (tier2,)


def short_vibration(scene_name: str, cfg: XvalSettings) -> bool:
    """True for a vibrated scene run for fewer than HEAP_CYCLES cycles: its θ is not yet a heap angle."""
    scene = load_scene(scene_name, {**cfg.overrides, "run.steps": cfg.steps})
    f = max(scene["walls"][w]["frequency"] for w in ("bottom", "left", "right"))
    return f > 0 and cfg.steps * scene["run"]["dt"] * f < HEAP_CYCLES


def cross_validate(scene_name: str, out: Path, law: str = "lee1993", seeds: int | None = None,
                   quick: bool = False, steps: int | None = None, overrides: dict | None = None,
                   parallel: int = 2, power: dict | None = None, runs_root: Path | None = None,
                   engine_table: bool = True) -> XvalResult:
    """Run everything, write OUT/report.md and return the :class:`XvalResult`.

    power: None (the given seeds), or {'max_seeds': K, 'minutes': M}: after the first batch, add seeds by power
    (:func:`compare.crossval.questions.ask`) until every row of both tables is decided, K seeds are reached or
    the runs have taken M core-minutes; ``result.power`` records each round. A run that fails is left out with
    its packing's pair, and the report lists it; fewer than two complete runs on a side of a table is a failure
    (:class:`JobFailed`). runs_root: where packings and runs go (default ``out``; several cross-validations can
    share one root, and so the reference's tier-2 runs). engine_table: False skips the reference law+leapfrog set
    (``result.engine`` and the trajectories are then None), for scenes where tier 1 already shows the engines
    identical and the set is the costliest.
    """
    cfg = settings(scene_name, quick, seeds, steps, overrides or {})
    out = Path(out)
    root = Path(runs_root) if runs_root is not None else out
    if (out / "report.md").exists():
        raise FileExistsError(f"{out} already holds a cross-validation; choose another --out")
    log(f"{scene_name}: {cfg.n} discs, {cfg.steps} steps, seeds {cfg.seeds}, transient {cfg.transient}"
        f", law {law}; output {out}")
    t_start = time.perf_counter()
    over = {**cfg.overrides, "run.steps": cfg.steps}
    skip = ("heap_angle",) if short_vibration(scene_name, cfg) else ()
    if skip:
        log(f"heap angle not compared: a run of {cfg.steps} steps is shorter than the {HEAP_CYCLES} cycles a "
            "vibrated heap needs")
    budget = Budget(power["minutes"], power["max_seeds"]) if power else None
    sets, questions = run_sets(law, engine_table), xval_questions(engine_table)
    asked = ask(scene_name, sets, questions, over, root, len(cfg.seeds), parallel, skip, budget, log)
    missing = [a for a in asked.answers.values() if a.table is None]
    if missing:
        raise JobFailed(f"{len(asked.failed)} run(s) failed, leaving fewer than two complete runs on a side of the "
                        f"{missing[0].question.key} table; first: {next(iter(asked.failed.values()), '?')}", 1)
    cfg.seeds = list(range(1, max(a.seeds for a in asked.answers.values()) + 1))
    t_runs = time.perf_counter() - t_start
    engine_cmp = asked.answer("engine").table if engine_table else None
    traj = None
    try:
        if engine_table:
            traj = comparison.compare_trajectories(asked.runs["ref-c2c"][0], asked.runs["yade"][0])
    except BadInput as err:
        log(f"trajectory comparison skipped: {err}")
    packings = [j.packing_file(root) for j in set_jobs(sets["yade"], scene_name, len(cfg.seeds), over)]
    result = XvalResult(scene_name, law, cfg, asked.dirs, asked.runs, engine_cmp, asked.answer("tier2").table,
                        traj, quick, packings, asked.rounds if power else None, packings_s=asked.packings_s,
                        runs_s=t_runs - asked.packings_s, failed=[f"{j.label} seed {j.seed}: {failure_reason(m)}"
                                                               for j, m in asked.failed.items()])
    from compare.crossval import report  # late import: matplotlib only when a report is written
    result.report = report.write_report(result, out)
    result.total_s = time.perf_counter() - t_start
    log(f"report {result.report} (total {result.total_s:.0f} s)")
    return result
