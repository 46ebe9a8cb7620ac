"""Run one scene in both engines from the same packings and compare them (tiers 1–2).

Steps of :func:`cross_validate` (it returns a :class:`compare.crossval.result.XvalResult`):
1. one packing per seed, ``RUNS_ROOT/packings/<digest>-s<seed>.npz`` (the digest of the scene parts that shape
   the packing: :meth:`compare.execution.jobs.Job.packing_file`); 2. from each packing, three runs: the reference
   with ``lee1993`` + ``gear5`` (the paper's model and integrator: the tier-2 target), the reference with the chosen law +
   ``leapfrog`` (YADE's scheme: code-to-code), and YADE with the chosen law — all through :mod:`compare.execution.jobs`
   (deterministic run directories under ``OUT/runs/``, reference seeds batched, two tasks at a time);
3. two comparisons with :func:`compare.crossval.comparison.compare_sets`: *engine* (reference law+leapfrog vs YADE law:
   only engine differences) and *tier 2* (reference lee1993+gear5 vs YADE law: integrator, and for
   ``hertz-mindlin`` the model); plus the trajectories of the first seed (engine pair; reported, not checked,
   as the tier-1 tolerances are derived for the 30-disc tier-1 box);
4. a markdown report with figures (:mod:`compare.crossval.report`).

Seeds by power (``power``): after the first batch, batches of as many seeds again are added (reference seeds
batched, YADE runs two at a time) until no row is inconclusive or the seed or time budget is spent; the report
lists each batch. :func:`cross_validate_all` runs tier 2 of every preset (:data:`ALL_PRESETS`) for both YADE laws
and :func:`compare.crossval.report.write_xval_table` writes the table (``compare/reproduction/XVAL.md``).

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

import resource
import sys
import time
from pathlib import Path

from compare.crossval import comparison
from compare.crossval.result import SeedBatch, XvalResult, XvalSettings
from reference.commandline import BadInput
from compare.execution.jobs import Job, execute
from compare.measured import hook_cost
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


def settings(scene_name: str, quick: bool, seeds: int | list[int] | None, steps: int | None,
             overrides: dict) -> XvalSettings:
    """Resolved overrides, steps, seeds and transient of a cross-validation; ``seeds``: how many (1, 2, …) or
    which.

    Every change to the scene's protocol that the user did not ask for is logged, one line each: the --quick
    settings, a transient cut to :data:`DEFAULT_TRANSIENT_FRACTION` of the run."""
    base = QUICK.get(scene_name, {"overrides": {}, "steps": 6000, "seeds": 2}) if quick else {"overrides": {}}
    over = {**base["overrides"], **overrides}
    if quick:
        log(quick_text(scene_name, base, overrides, steps, seeds))
    notes = []
    scene = load_scene(scene_name, over, notes)  # raises SceneError on bad input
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
    chosen = list(seeds) if isinstance(seeds, (list, tuple)) else \
        list(range(1, (seeds or base.get("seeds") or DEFAULT_SEEDS) + 1))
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


def run_sets(law: str, engine_table: bool = True) -> dict:
    """Names of the run sets: key -> (engine, law, integrator); without ``engine_table`` no ref-c2c set."""
    sets = {"ref-tier2": ("reference", TIER2_LAW, TIER2_INTEGRATOR),
            "ref-c2c": ("reference", law, "leapfrog"),
            "yade": ("yade", law, None)}
    return sets if engine_table else {k: v for k, v in sets.items() if k != "ref-c2c"}


def short_vibration(scene_name: str, cfg: XvalSettings) -> bool:
    """True for a vibrated scene run for fewer than HEAP_CYCLES cycles: its θ is not yet a heap angle."""
    scene = load_scene(scene_name, {**cfg.overrides, "run.steps": cfg.steps})
    f = max(scene["walls"][w]["frequency"] for w in ("bottom", "left", "right"))
    return f > 0 and cfg.steps * scene["run"]["dt"] * f < HEAP_CYCLES


def seed_jobs(scene_name: str, law: str, seeds: list[int], over: dict, engine_table: bool = True) -> dict:
    """The jobs of every run set for these seeds: key -> [Job] (see :func:`run_sets`)."""
    return {key: [Job.make(engine, run_law, scene_name, s, over, integ or "leapfrog", key) for s in seeds]
            for key, (engine, run_law, integ) in run_sets(law, engine_table).items()}


PACKING_READY = "packing ready"  # how compare.execution.jobs.execute tells its progress of each packing


class PackingClock:
    """The progress callback of :func:`compare.execution.jobs.execute`: logs each message and times the packings.
    execute settles every missing packing, telling of each once it is ready, before it starts any run, so the
    packings took from the call until the last of those messages (``seconds``; 0 when every job was complete)."""

    def __init__(self):
        self.start, self.seconds = time.perf_counter(), 0.0

    def __call__(self, text: str) -> None:
        log(text)
        if text.startswith(PACKING_READY):
            self.seconds = time.perf_counter() - self.start


def run_and_compare(scene_name: str, law: str, seeds: list[int], over: dict, root: Path, skip: tuple,
                    parallel: int, engine_table: bool = True) -> tuple[dict, dict, comparison.Comparison | None,
                                                                     comparison.Comparison, float]:
    """Run (or find complete) every set for these seeds under ``root``; (dirs, runs, engine or None, tier 2,
    seconds spent on packings)."""
    sets = seed_jobs(scene_name, law, seeds, over, engine_table)
    clock = PackingClock()
    outcome = execute([j for js in sets.values() for j in js], root, parallel, clock)
    if outcome.failed:
        first = outcome.failed[0]
        raise JobFailed(f"{len(outcome.failed)} run(s) failed; first: {first.job.engine} {first.job.law} seed "
                        f"{first.job.seed}: {first.message}", 1)
    dirs = {key: [j.run_dir(root) for j in js] for key, js in sets.items()}
    loaded = {k: comparison.load_runs(v) for k, v in dirs.items()}
    engine = comparison.compare_sets(loaded["ref-c2c"], loaded["yade"], skip=skip) if engine_table else None
    tier2 = comparison.compare_sets(loaded["ref-tier2"], loaded["yade"], skip=skip)
    return dirs, loaded, engine, tier2, clock.seconds


def packing_files(scene_name: str, law: str, seeds: list[int], over: dict, root: Path) -> list[Path]:
    """The packing file of each seed under ``root`` (every run set of a seed starts from the same one)."""
    return [j.packing_file(root) for j in seed_jobs(scene_name, law, seeds, over, engine_table=False)["yade"]]


def undecided(*tables: comparison.Comparison) -> list[str]:
    """Names of the rows still inconclusive in any of the tables."""
    return sorted({name for c in tables if c is not None for name in c.names("inconclusive")})


def cross_validate(scene_name: str, out: Path, law: str = "lee1993", seeds: int | list[int] | None = None,
                   quick: bool = False, steps: int | None = None, overrides: dict | None = None,
                   parallel: int = 2, power: dict | None = None, runs_root: Path | None = None,
                   engine_table: bool = True) -> XvalResult:
    """Run everything, write OUT/report.md and return the :class:`XvalResult`.

    power: None (the given seeds), or {'max_seeds': K, 'minutes': M}: after the first batch, add batches of as
    many seeds again until no row of either table is inconclusive, K seeds are reached, or M minutes have
    passed; ``result.power`` records each batch (seeds, undecided rows). runs_root: where packings and runs
    go (default ``out``; several cross-validations can share one root, and so the reference's tier-2 runs).
    engine_table: False skips the reference law+leapfrog set (``result.engine`` and the trajectories are
    then None), for scenes where tier 1 already shows the engines identical and the set is the costliest.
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
    seeds_now, batch, history, packings_s = list(cfg.seeds), len(cfg.seeds), [], 0.0
    while True:
        dirs, loaded, engine_cmp, tier2_cmp, batch_packings_s = run_and_compare(scene_name, law, seeds_now, over, root,
                                                                                skip, parallel, engine_table)
        packings_s += batch_packings_s
        open_rows = undecided(engine_cmp, tier2_cmp)
        history.append(SeedBatch(len(seeds_now), open_rows, (time.perf_counter() - t_start) / 60))
        if power is None or not open_rows:
            break
        if len(seeds_now) + batch > power["max_seeds"] or history[-1].minutes >= power["minutes"]:
            log(f"power budget spent at {len(seeds_now)} seeds; undecided: {', '.join(open_rows)}")
            break
        seeds_now += list(range(seeds_now[-1] + 1, seeds_now[-1] + 1 + batch))
        log(f"undecided: {', '.join(open_rows)}; adding seeds up to {seeds_now[-1]}")
    cfg.seeds = seeds_now
    t_runs = time.perf_counter() - t_start
    traj = None
    try:
        if engine_table:
            traj = comparison.compare_trajectories(loaded["ref-c2c"][0], loaded["yade"][0])
    except BadInput as err:
        log(f"trajectory comparison skipped: {err}")
    result = XvalResult(scene_name, law, cfg, dirs, loaded, engine_cmp, tier2_cmp, traj, quick,
                        packing_files(scene_name, law, seeds_now, over, root), history if power else None,
                        packings_s=packings_s, runs_s=t_runs - packings_s)
    from compare.crossval import report  # late import: matplotlib only when a report is written
    result.report = report.write_report(result, out)
    result.total_s = time.perf_counter() - t_start
    log(f"report {result.report} (total {result.total_s:.0f} s)")
    return result


# -- tier 2 on every preset ------------------------------------------------------------------------------------
SHEAR_FAST = {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0]}
SYM_FAST = {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, -10.0]}
BOTH_LAWS = ("lee1993", "hertz-mindlin")
NATIVE = ("hertz-mindlin",)


def hook_cut(scene_name: str, seeds: int, steps: int, n: int) -> str:
    """Why YADE lee1993 is not run on a preset: its cost at the hook's measured speed
    (:func:`compare.measured.hook_cost`), and what stands in for it."""
    cost = hook_cost(scene_name)
    minutes = seeds * steps * n / cost.hook / 60
    return (f"YADE lee1993 not run: its hook runs ~{cost.hook:.1e} particle-steps/s (native ~{cost.native:.1e}, "
            f"compare/BENCHMARKS.md), so {seeds} seeds x {steps} steps x {n} discs would take ~{minutes:.0f} "
            "CPU-min; tier 1 "
            "(compare/reproduction/TIER1.md) shows the hook replicates Eq. (1) per contact on every preset, and "
            "asym-shear at v_s = 10 decides its tier-2 rows")


# (label, preset, overrides, {YADE law: seeds}, engine table, what was cut and why). Windows are the scenes' own
# (3 cm of travel after a 3 cm transient), and power comes from seeds: the seed spread of a time mean is a property
# of the packing, not noise of the window (⟨θ⟩: 2.3° per seed at asym-shear, v_s = 10, over 3 or 21 cm alike), so
# agreeing on ⟨θ⟩ at its 2° floor needs t_0.95 · 2.3°·sqrt(2/K) well below 2°, K ≈ 30 unpaired (fewer paired); the seed counts
# below are what the CPU budget held. How these protocols were measured and chosen: compare/crossval/HISTORY.md.
SMALL_VIBRATED = {"box.width": 4.0, "box.n": 240}  # Fig. 2's layer depth in a 4 cm box; the preset's 40 cycles
SURVIVORS = [1, 2, 3, 4, 6, 7, 10]  # vibrated-bottom seeds of 1-10 whose reference Eq. (1) + Gear run does not blow up
ALL_PRESETS = (
    ("asym-shear, v_s = 0.2", "asym-shear", {}, {"hertz-mindlin": 4}, False,
     "the scene's own 6 cm of travel (600 000 steps), window the last 3 cm; no engine table (the reference "
     "hertz-mindlin+leapfrog set is the costliest, ~11 CPU-min, and tier 1 and the v_s = 10 engine table show "
     "the engines equal); " + hook_cut("asym-shear", 4, 600000, 150)),
    ("asym-shear, v_s = 10", "asym-shear", SHEAR_FAST, {"hertz-mindlin": 18, "lee1993": 8}, True,
     "v_s = 10 cm/s: the scene's 6 cm of travel in 12 000 steps, window the last 3 cm; 18 seeds: of 32 run, YADE "
     "hertz-mindlin seed 19 blew up (overlap 1.03 radii at step 8800, bound 0.9), so the table stops at seed 18; "
     "YADE lee1993 on the first 8 (run with the earlier two-pass hook, ~1e5 particle-steps/s: ~2.5 CPU-min)"),
    ("mono-shear, v_s = 10", "mono-shear", SHEAR_FAST, {"hertz-mindlin": 12, "lee1993": 12}, True,
     "v_s = 10 cm/s: 6 cm of travel in 12 000 steps, window the last 3 cm; 12 seeds, both YADE laws"),
    ("sym-shear", "sym-shear", {"run.travel": 3.0, "observables.transient_travel": 1.5},
     {"hertz-mindlin": 6, "lee1993": 6}, True, "the scene's 1 cm/s, 3 cm of travel (60 000 steps), window the last 1.5 cm; 6 seeds: of 12 run, seed 7 "
     "blew up in both engines with the native law (overlap 0.91 radii at step 55 700, bound 0.9: the same packing "
     "fails in both, as tier 1 predicts), so the table stops at seed 6; both YADE laws"),
    ("vibrated-bottom", "vibrated-bottom", SMALL_VIBRATED, {"hertz-mindlin": SURVIVORS, "lee1993": SURVIVORS}, True,
     "4 cm box of 240 discs (Fig. 2's layer depth), the preset's 40 cycles, the first 10 excluded; 7 seeds: of 10 "
     "run, seeds 5, 8 and 9 blew up in the reference with Eq. (1) and Gear (overlaps of 0.97 radii and more after "
     "39 000 steps, the corner wedge of the Fig. 2 parameters, README departures), so they are left out of both "
     "engines (a selection: the table compares the packings that survive); both YADE laws"),
    ("vibrated-box", "vibrated-box", SMALL_VIBRATED, {"hertz-mindlin": 10, "lee1993": 10}, True,
     "4 cm box of 240 discs, the preset's 40 cycles, the first 10 excluded; 10 seeds; both YADE laws"),
)


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and of every finished child process (the runs)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def cross_validate_all(out: Path, parallel: int = 2, only: list[str] | None = None, done=None) -> list[XvalResult]:
    """Tier 2 (and the engine table) of every preset in :data:`ALL_PRESETS`, each with its YADE laws; one run root per
    preset so that the reference's lee1993+gear5 runs serve both laws. ``only``: preset labels to run;
    ``done(results)`` is called after each (preset, law), so that a table of what is finished can be written."""
    results = []
    for label, preset, over, laws, engine_table, note in ALL_PRESETS:
        if only and label not in only:
            continue
        root = Path(out) / label.replace(" ", "").replace(",", "_").replace("=", "")
        for law, seeds in laws.items():
            t0, cpu0 = time.perf_counter(), cpu_seconds()
            r = cross_validate(preset, root / law, law, seeds, overrides=over, parallel=parallel, runs_root=root,
                               engine_table=engine_table)
            r.label, r.note = label, note
            r.minutes, r.cpu_minutes = (time.perf_counter() - t0) / 60, (cpu_seconds() - cpu0) / 60
            results.append(r)
            if done is not None:
                done(results)
    return results
