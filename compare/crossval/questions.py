"""Tier 2 as questions: run sets from the same packings, and the tables that each compare two of them.

A *run set* (:class:`RunSet`) is one engine, law, integrator and time step, run on seeds 1..K, every seed from
the same packing file in every set (the file is settled at the scene's own dt, whatever the set steps at:
:func:`compare.execution.jobs.pack_command`); a *question* (:class:`Question`) is the table of two sets
(:func:`compare.crossval.comparison.compare_sets`, paired per packing). :func:`ask` runs the sets its questions
need and compares them; with a :class:`Budget` it sizes each question's seeds by power
(:mod:`compare.crossval.power`), in rounds, until its rows are decided, its seeds reach the most allowed, or the
budget of core-minutes is spent — questions are served in their order, so the first ones get the budget first.
A run that fails (a blow-up) is kept out of every later round and reported (:attr:`Answer.failed`); the tables
drop its packing's pair, so what they compare is the packings that survived in both sets, and they say so.

The questions asked of every preset (:data:`PRESET_QUESTIONS`, compare/reproduction/XVAL.md), from the six run sets
of :data:`PRESET_SETS`:

* *engine* — reference Eq. (1) + leapfrog against YADE Eq. (1) (the hook): the same law and integrator, which
  tier 1 shows to be the same dynamics to round-off; tier 2 must then agree;
* *law* — reference Eq. (1) + leapfrog against YADE's native Hertz–Mindlin: what a YADE user changes by running the
  fast native law (a different model: radius-dependent stiffness, δ^¼ damping, truncated incremental shear);
* *integrator* — the reference's Eq. (1) with Gear against leapfrog, at the paper's dt and at dt/2;
* *time step* — leapfrog at dt against dt/2, and Gear at dt against dt/2: is the paper's dt converged for each?

LAMMPS, the third engine, has questions of its own (:data:`LAMMPS_QUESTIONS`, asked on demand: ``compare xval-all
--questions``), from two more sets: ``lammps`` (LAMMPS's Eq. (1), ``compare lammps run``) and ``ref-lf-trunc`` (the
reference's Eq. (1) + leapfrog with ``options.shear_history = truncated``, the reading of Eq. (1) that LAMMPS's
``linear_history`` spring is):

* *lammps-engine* — ref-lf-trunc against lammps: the same model but for LAMMPS's radius classes (≤ 0.2 % in a pair's
  Hertz stiffness, ≤ 1 % at a wall) and velocity-Verlet for leapfrog (the same positions), so these must agree;
* *lammps-vs-yade-native* — lammps against YADE's native Hertz–Mindlin; with *law* (the reference against it) the
  three engines' view of each preset (XVAL.md, "Three engines").

Their cost: a LAMMPS job takes 4.2 s a seed at 'asym-shear, v_s = 10' (150 discs, 12 000 steps) and 25 s at
'vibrated-box' (240 discs, 40 000 steps), measured on this 2-core machine at a load of 7 (compare/bench/measured.json,
``lammps_jobs``): ~430 000 particle-steps/s, so ~21 s at sym-shear (60 000 steps) and ~3.5 min at 'asym-shear,
v_s = 0.2' (600 000 steps) — 2–4× a YADE native run and 3–10× a batched reference run of the same seed, ref-lf-trunc
costing what ref-lf does.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from compare.crossval import comparison, power
from compare.execution.jobs import Job, execute
from reference.scenes import load_scene


@dataclass(frozen=True)
class RunSet:
    """One engine, law, integrator and time step (``dt_factor`` × the scene's dt, same times: every step count
    scaled by 1/dt_factor)."""

    key: str
    engine: str
    law: str
    integrator: str = "leapfrog"
    dt_factor: float = 1.0
    overrides: tuple = ()
    """(dotted key, value) scene overrides of this set, e.g. (('options.shear_history', 'truncated'),)."""

    @property
    def label(self) -> str:
        """E.g. 'reference lee1993+gear5 at dt/2', 'YADE hertz-mindlin', 'LAMMPS lee1993, truncated shear history'."""
        name = {"yade": f"YADE {self.law}", "lammps": f"LAMMPS {self.law}"}.get(
            self.engine, f"reference {self.law}+{self.integrator}")
        history = dict(self.overrides).get("options.shear_history")
        return (name + ("" if self.dt_factor == 1 else f" at dt/{1 / self.dt_factor:g}")
                + (f", {history} shear history" if history else ""))


@dataclass(frozen=True)
class Question:
    """The table of run set ``a`` against run set ``b`` (keys of the run sets it is asked with); ``rows``: only
    these observables (None: every one both sides have)."""

    key: str
    title: str
    a: str
    b: str
    rows: tuple | None = None


TRUNCATED = (("options.shear_history", "truncated"),)  # LAMMPS's one shear history (compare/lammps/mapping.py)
PRESET_SETS = {s.key: s for s in (
    RunSet("ref-lf", "reference", "lee1993", "leapfrog"),
    RunSet("yade-lee", "yade", "lee1993"),
    RunSet("yade-hm", "yade", "hertz-mindlin"),
    RunSet("ref-gear", "reference", "lee1993", "gear5"),
    RunSet("ref-lf-half", "reference", "lee1993", "leapfrog", 0.5),
    RunSet("ref-gear-half", "reference", "lee1993", "gear5", 0.5),
    RunSet("ref-lf-trunc", "reference", "lee1993", "leapfrog", overrides=TRUNCATED),
    RunSet("lammps", "lammps", "lee1993", "velocity-verlet", overrides=TRUNCATED),
)}
PRESET_QUESTIONS = (
    Question("engine", "engine: reference Eq. (1) + leapfrog vs YADE Eq. (1)", "ref-lf", "yade-lee"),
    Question("law", "law: reference Eq. (1) + leapfrog vs YADE native Hertz–Mindlin", "ref-lf", "yade-hm"),
    Question("integrator", "integrator at the paper's dt: Gear vs leapfrog (reference Eq. (1))", "ref-gear", "ref-lf"),
    Question("integrator-half", "integrator at dt/2: Gear vs leapfrog (reference Eq. (1))", "ref-gear-half",
             "ref-lf-half"),
    Question("leapfrog-dt", "time step, leapfrog: dt vs dt/2 (reference Eq. (1))", "ref-lf", "ref-lf-half"),
    Question("gear-dt", "time step, Gear: dt vs dt/2 (reference Eq. (1))", "ref-gear", "ref-gear-half"),
)
LAMMPS_QUESTIONS = (
    Question("lammps-engine", "LAMMPS engine: reference Eq. (1) + leapfrog, truncated shear history, vs LAMMPS Eq. (1)",
             "ref-lf-trunc", "lammps"),
    Question("lammps-vs-yade-native", "three engines: LAMMPS Eq. (1) vs YADE native Hertz–Mindlin", "lammps",
             "yade-hm"),
)
QUESTIONS = {q.key: q for q in PRESET_QUESTIONS + LAMMPS_QUESTIONS}  # every question xval-all can ask, by key


@dataclass(frozen=True)
class Budget:
    """What seeds by power may spend: ``core_minutes`` of runs in all (the pilot included), at most ``max_seeds``
    seeds per question, at most ``caps[set key]`` seeds of a run set (a costly set, e.g. the hook at v_s = 0.2)."""

    core_minutes: float
    max_seeds: int
    caps: dict = field(default_factory=dict)

    def most(self, question: Question) -> int:
        """The most seeds ``question`` may have."""
        return min([self.max_seeds] + [self.caps[k] for k in (question.a, question.b) if k in self.caps])


@dataclass
class Answer:
    """One question's outcome: its table (None when a side has fewer than two complete runs), the seeds asked
    (1..seeds), the failed runs of either side ("set seed N: message"), for each undecided row the seeds it
    would need (:func:`compare.crossval.power.seeds_to_decide`) and why the seeds stopped where they did."""

    question: Question
    table: comparison.Comparison | None
    seeds: int
    failed: list[str] = field(default_factory=list)
    needs: dict = field(default_factory=dict)
    stop: str = ""


@dataclass(frozen=True)
class Round:
    """One round of :func:`ask`: the seeds of each question, its rows still undecided, the core-minutes of every
    run so far (NaN without a budget) and the wall-clock minutes since the start."""

    seeds: dict
    undecided: dict
    core_minutes: float
    minutes: float


@dataclass
class Asked:
    """Everything :func:`ask` produced: answers by question key, the rounds, the run directories and loaded runs
    per set (complete runs only, seeds in order), the failed runs (Job -> message) and the packings' wall-clock."""

    answers: dict
    rounds: list
    dirs: dict
    runs: dict
    failed: dict
    packings_s: float = 0.0

    def answer(self, key: str) -> Answer:
        return self.answers[key]


def set_overrides(run_set: RunSet, scene_name: str, over: dict) -> dict:
    """The overrides of ``run_set``: ``over`` (which gives run.steps) with the set's own, and at dt_factor ≠ 1 the
    time step scaled with every step count that keeps the same times (run length, sampling, snapshots, checkpoints,
    transient and window in steps: the same series at the same times, with 1/dt_factor as many steps between
    samples)."""
    over = {**over, **dict(run_set.overrides)}
    if run_set.dt_factor == 1:
        return dict(over)
    scene = load_scene(scene_name, over, uncapped=True)  # the full run's counts: its jobs are capped alike
    scale = 1.0 / run_set.dt_factor
    if abs(scale - round(scale)) > 1e-9:
        raise ValueError(f"dt_factor {run_set.dt_factor} is not 1/integer: the step counts would not scale")
    scale = int(round(scale))
    run, obs = scene["run"], scene["observables"]
    return {**over, "run.dt": run["dt"] * run_set.dt_factor, "run.steps": run["steps"] * scale,
            "run.sample_every": run["sample_every"] * scale, "run.snapshot_every": run["snapshot_every"] * scale,
            "run.checkpoint_every": run["checkpoint_every"] * scale,
            "observables.transient_steps": obs["transient_steps"] * scale,
            "observables.window_steps": obs["window_steps"] * scale}


def set_jobs(run_set: RunSet, scene_name: str, seeds: int, over: dict) -> list[Job]:
    """The jobs of seeds 1..``seeds`` of ``run_set`` (run directories labelled by the set's key)."""
    set_over = set_overrides(run_set, scene_name, over)
    return [Job.make(run_set.engine, run_set.law, scene_name, s, set_over, run_set.integrator, run_set.key)
            for s in range(1, seeds + 1)]


def seeds_per_set(questions, seeds: dict) -> dict:
    """Seeds each run set needs: the most of the questions that compare it."""
    out: dict = {}
    for q in questions:
        for key in (q.a, q.b):
            out[key] = max(out.get(key, 0), seeds[q.key])
    return out


def ask(scene_name: str, sets: dict, questions, over: dict, root: Path, first_seeds: int, parallel: int = 2,
        skip: tuple = (), budget: Budget | None = None, progress: Callable[[str], None] | None = None) -> Asked:
    """Run the sets the ``questions`` compare, seeds 1..``first_seeds`` (capped by the budget), compare them,
    and with a ``budget`` add seeds by power in rounds (see the module docstring). ``over``: the scene overrides
    (with run.steps) of every set at dt_factor 1. Returns :class:`Asked`."""
    t0 = time.perf_counter()
    seeds = {q.key: min(first_seeds, budget.most(q)) if budget else first_seeds for q in questions}
    failed: dict = {}
    rounds, observed, loaded, packings_s = [], {}, {}, 0.0
    while True:
        jobs = {k: set_jobs(sets[k], scene_name, n, over) for k, n in seeds_per_set(questions, seeds).items()}
        clock = PackingClock(progress)
        outcome = execute([j for js in jobs.values() for j in js if j not in failed], root, parallel, clock)
        packings_s += clock.seconds
        failed.update({o.job: o.message for o in outcome.failed})
        dirs = {k: [j.run_dir(root) for j in js if j not in failed] for k, js in jobs.items()}
        runs = {k: load_once(v, loaded) for k, v in dirs.items()}
        tables = {q.key: question_table(q, runs, seeds[q.key], skip, observed) for q in questions}
        spent = power.core_minutes([d for ds in dirs.values() for d in ds]) if budget else math.nan
        rounds.append(Round(dict(seeds), {k: t.names("inconclusive") if t else [] for k, t in tables.items()},
                            spent, (time.perf_counter() - t0) / 60))
        new, needs, stops = seeds, {}, {}
        if budget is not None:
            ready = {k: ready_seeds(sets[k], scene_name, over, root, budget.max_seeds, failed) for k in jobs}
            new, needs, stops = plan(questions, seeds, tables, budget, dirs, spent, ready)
        if new == seeds:
            answers = {q.key: Answer(q, tables[q.key], seeds[q.key], failures(q, jobs, failed),
                                     needs.get(q.key, {}), stops.get(q.key, "")) for q in questions}
            return Asked(answers, rounds, dirs, runs, failed, packings_s)
        if progress:
            progress("seeds by power: " + ", ".join(f"{k} {seeds[k]}->{new[k]}" for k in new if new[k] != seeds[k]))
        seeds = new


def load_once(run_dirs: list, loaded: dict) -> list:
    """The complete runs of ``run_dirs``, each read from disk once per :func:`ask` (``loaded``: path -> Run)."""
    new = [d for d in run_dirs if d not in loaded]
    if new:
        loaded.update(zip(new, comparison.load_runs(new)))
    return [loaded[d] for d in run_dirs]


PACKING_READY = "packing ready"  # how compare.execution.jobs.execute tells its progress of each packing


class PackingClock:
    """The progress callback of :func:`compare.execution.jobs.execute`: passes each message on to ``say`` and
    times the packings. execute settles every missing packing, telling of each once it is ready, before it
    starts any run, so the packings took from the call until the last of those messages (``seconds``; 0 when
    every job was complete)."""

    def __init__(self, say: Callable[[str], None] | None = None):
        self.say, self.start, self.seconds = say, time.perf_counter(), 0.0

    def __call__(self, text: str) -> None:
        if self.say:
            self.say(text)
        if text.startswith(PACKING_READY):
            self.seconds = time.perf_counter() - self.start


def question_table(q: Question, runs: dict, seeds: int, skip: tuple, observed: dict):
    """The table of ``q`` over seeds 1..``seeds`` of its two sets (their complete runs), or None when a side has
    fewer than two."""
    a = [r for r in runs[q.a] if int(r.meta.get("seed", 0)) <= seeds]
    b = [r for r in runs[q.b] if int(r.meta.get("seed", 0)) <= seeds]
    if len(a) < 2 or len(b) < 2:
        return None
    return comparison.compare_sets(a, b, only=list(q.rows) if q.rows else None, skip=skip, observed=observed)


def failures(q: Question, jobs: dict, failed: dict) -> list[str]:
    """The failed runs of either side of ``q``: 'set-key seed N: why' (:func:`failure_reason`)."""
    return [f"{key} seed {j.seed}: {failure_reason(failed[j])}" for key in (q.a, q.b) for j in jobs[key]
            if j in failed]


def failure_reason(message: str) -> str:
    """What went wrong in a failed run's message, without the log and run-directory paths around it: the text
    after its last ': ' that names the failure (an overlap, positions beyond bounds), else the message."""
    parts = message.split(": ")
    for k in range(len(parts) - 1, -1, -1):
        if parts[k].startswith(("overlap", "positions", "non-finite")):
            return ": ".join(parts[k:]).split("; reduce")[0]
    return message


def ready_seeds(run_set: RunSet, scene_name: str, over: dict, root: Path, most: int, failed: dict) -> int:
    """How many of seeds 1, 2, … of ``run_set`` (up to ``most``) are there already: complete, or failed in this
    invocation — runs an earlier invocation into the same root left, which a round reuses at no cost."""
    for job in set_jobs(run_set, scene_name, most, over):
        if job not in failed and not job.done(root):
            return job.seed - 1
    return most


def plan(questions, seeds: dict, tables: dict, budget: Budget, dirs: dict, spent: float, ready: dict | None = None):
    """The next round's seeds per question, with each undecided row's seeds needed and why a question stops.

    Questions are served in order: each gets the seeds its undecided rows need (:func:`compare.crossval.power.
    next_seeds`: rows needing more than the question may have are not chased) as far as the budget left allows,
    a set's cost per seed being what its finished runs took; seeds whose runs exist already (``ready``: set key ->
    seeds 1..n there, :func:`ready_seeds`) cost nothing."""
    per_seed = {k: power.core_minutes(ds) / len(ds) for k, ds in dirs.items() if ds}
    granted = seeds_per_set(questions, seeds)
    for key, n in (ready or {}).items():
        granted[key] = max(granted.get(key, 0), n)
    left = budget.core_minutes - spent
    new, needs, stops = dict(seeds), {}, {}
    for q in questions:
        table, most = tables[q.key], budget.most(q)
        if table is None:
            needs[q.key], stops[q.key] = {}, "fewer than two complete runs on a side"
            continue
        open_rows = [r for r in table.rows if r.verdict == "inconclusive"]
        pairs = min(r.pairs or seeds[q.key] for r in table.rows)
        lost = seeds[q.key] - pairs  # seeds whose run failed on a side
        needs[q.key] = {r.name: power.seeds_to_decide(r.test, pairs, len(table.rows)) + lost
                        for r in open_rows if r.test is not None}
        if not open_rows:
            stops[q.key] = "every row decided"
            continue
        want = power.next_seeds(seeds[q.key], list(needs[q.key].values()), most)
        while want > seeds[q.key] and growth_cost(q, want, granted, per_seed) > max(left, 0.0):
            want -= 1  # free growth (runs on disk) even past the budget: a regenerated table keeps its seeds
        left -= growth_cost(q, want, granted, per_seed)
        for key in (q.a, q.b):
            granted[key] = max(granted[key], want)
        new[q.key] = want
        stops[q.key] = stop_reason(needs[q.key], seeds[q.key], want, most)
    return new, needs, stops


def growth_cost(q: Question, seeds: int, granted: dict, per_seed: dict) -> float:
    """Core-minutes of growing ``q``'s two sets to ``seeds`` beyond the seeds already granted to them."""
    return sum(max(0, seeds - granted.get(k, 0)) * per_seed.get(k, 0.0) for k in {q.a, q.b})


def stop_reason(needs: dict, seeds: int, want: int, most: int) -> str:
    """Why a question with undecided rows (``needs``: row -> seeds it needs) has the seeds it has: '' while it
    grows (``want`` > ``seeds``)."""
    if want > seeds:
        return ""
    if all(k > most for k in needs.values()):
        return f"its undecided rows need more than the {most} seeds allowed"
    if seeds >= most:  # the estimate (80 % power) was met and the row is still open: no more seeds allowed
        return f"it has the {most} seeds allowed, and its undecided rows were estimated to need no more"
    return "the budget of core-minutes is spent"
