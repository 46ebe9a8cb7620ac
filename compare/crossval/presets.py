"""Tier 2 of every preset (``compare xval-all``, compare/reproduction/XVAL.md): the questions of
:data:`compare.crossval.questions.PRESET_QUESTIONS` (or those ``--questions`` names, e.g. the LAMMPS ones of
:data:`compare.crossval.questions.LAMMPS_QUESTIONS`) on each of :data:`PRESETS`, seeds sized by power within each
preset's budget.

Protocols. Power comes from seeds, not from longer windows: the seed spread of a time mean is a property of the
packing (⟨θ⟩ at asym-shear, v_s = 10: 2.3° per seed over 3 cm of travel and over 21 cm alike,
compare/crossval/HISTORY.md). So the sheared presets run at v_s = 10 cm/s (stationary; the scenes' 6 cm of travel in
12 000 steps, window the last 3 cm), asym-shear also at the paper's v_s = 0.2 (600 000 steps; its costly sets
capped); sym-shear at its own 1 cm/s over 3 cm (window the last 1.5 cm); the vibrated presets in a 4 cm box of 240
discs (Fig. 2's layer depth; the 10 cm box of 800 discs is 3.3× the cost per seed) over the preset's 40 cycles,
the first 10 excluded. Each preset starts from a pilot of a few seeds and grows by
:func:`compare.crossval.questions.ask`; its :class:`~compare.crossval.questions.Budget` (core-minutes of runs,
most seeds, caps per set) is what it may spend in all (runs found in ``--out`` count), chosen so that the engine
question, served first, reaches the seeds its heap-angle and phase rows need where the exact-Eq. (1) hook makes
that affordable (mono-shear and the vibrated presets: 21–99 core-minutes each; the whole table 255 core-minutes,
about 2.5 hours on 2 free cores); sym-shear's engine question would need ~185 seeds (~140 core-minutes) and keeps
a smaller budget. Runs found complete in ``--out`` are reused, so a second invocation with the same
``--out`` only adds what the first could not.

The LAMMPS questions are not among the default six: they add two sets, ``lammps`` and ``ref-lf-trunc``. Measured
on their committed run (compare/reproduction/three-engines/XVAL.md; both cores busy with its own runs only), a
LAMMPS seed takes 0.4-0.9 core-s at the v_s = 10 presets, 3.4 s in the vibrated boxes, 4.4 s at sym-shear and 43 s
at 'asym-shear, v_s = 0.2'; ref-lf-trunc costs what ref-lf does (0.3-2 core-s a seed batched, 19 s at v_s = 0.2)
and YADE's native law 0.6-5 s (58 s at v_s = 0.2). So these questions are cheap where the hook is not: their
report is asked with ``--max-seeds 128`` (every preset's most seeds; core-minutes as each preset's), which only
the v_s = 0.2 preset's core-minutes bound.
"""
from __future__ import annotations

import resource
import time
from dataclasses import dataclass, replace
from pathlib import Path

from compare.crossval.questions import PRESET_QUESTIONS, PRESET_SETS, Asked, Budget, Question, ask
from compare.crossval.result import XvalSettings
from compare.crossval.xval import HEAP_CYCLES, log, settings, short_vibration
from compare.measured import hook_cost

SHEAR_FAST = {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0]}
SMALL_VIBRATED = {"box.width": 4.0, "box.n": 240}  # Fig. 2's layer depth in a 4 cm box; the preset's 40 cycles


@dataclass(frozen=True)
class Preset:
    """One table of XVAL.md: a preset scene with overrides, its pilot seeds, budget and protocol note."""

    label: str
    scene: str
    overrides: dict
    pilot: int
    budget: Budget
    note: str


def hook_minutes(scene_name: str, seeds: int, steps: int, n: int) -> float:
    """CPU-minutes of ``seeds`` YADE lee1993 runs at the hook's measured speed (:func:`compare.measured.hook_cost`)."""
    return seeds * steps * n / hook_cost(scene_name).hook / 60


PRESETS = (
    Preset("asym-shear, v_s = 10", "asym-shear", SHEAR_FAST, 8, Budget(16.0, 48),
           "v_s = 10 cm/s: the scene's 6 cm of travel in 12 000 steps, window the last 3 cm"),
    Preset("mono-shear, v_s = 10", "mono-shear", SHEAR_FAST, 8, Budget(32.0, 96),
           "v_s = 10 cm/s: 6 cm of travel in 12 000 steps, window the last 3 cm"),
    Preset("vibrated-box", "vibrated-box", SMALL_VIBRATED, 6, Budget(56.0, 64),
           "4 cm box of 240 discs (Fig. 2's layer depth), the preset's 40 cycles, the first 10 excluded"),
    Preset("vibrated-bottom", "vibrated-bottom", SMALL_VIBRATED, 6, Budget(40.0, 64),
           "4 cm box of 240 discs (Fig. 2's layer depth), the preset's 40 cycles, the first 10 excluded"),
    Preset("sym-shear", "sym-shear", {"run.travel": 3.0, "observables.transient_travel": 1.5}, 6, Budget(20.0, 32),
           "the scene's 1 cm/s, 3 cm of travel (60 000 steps), window the last 1.5 cm"),
    Preset("asym-shear, v_s = 0.2", "asym-shear", {}, 4,
           Budget(30.0, 16, {"yade-lee": 2, "ref-lf-half": 4, "ref-gear-half": 4}),
           "the paper's v_s = 0.2 cm/s: the scene's 6 cm of travel (600 000 steps), window the last 3 cm; YADE "
           f"lee1993 capped at 2 seeds (the hook's ~{hook_minutes('asym-shear', 1, 600000, 150):.0f} CPU-min a "
           "seed) and the dt/2 sets at 4"),
)


@dataclass
class PresetResult:
    """One preset's questions answered: its settings (seeds: the most any question ran), what :func:`ask`
    returned, and the wall-clock and CPU minutes of this invocation on it."""

    preset: Preset
    settings: XvalSettings
    asked: Asked
    heap_compared: bool
    minutes: float = 0.0
    cpu_minutes: float = 0.0

    @property
    def label(self) -> str:
        return self.preset.label


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and of every finished child process (the runs)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def run_root(out: Path, label: str) -> Path:
    """The preset's directory of packings and runs under ``out`` (every question's sets share it)."""
    return Path(out) / label.replace(" ", "").replace(",", "_").replace("=", "")


def answer_preset(preset: Preset, out: Path, parallel: int = 2,
                  questions: tuple[Question, ...] = PRESET_QUESTIONS) -> PresetResult:
    """Run and compare the ``questions`` of one preset (seeds by power within its budget)."""
    t0, cpu0 = time.perf_counter(), cpu_seconds()
    cfg = settings(preset.scene, False, preset.pilot, None, preset.overrides)
    over = {**cfg.overrides, "run.steps": cfg.steps}
    skip = ("heap_angle",) if short_vibration(preset.scene, cfg) else ()
    if skip:
        log(f"{preset.label}: heap angle not compared (fewer than {HEAP_CYCLES} cycles)")
    log(f"{preset.label}: pilot {preset.pilot} seeds; budget {preset.budget.core_minutes:g} core-min, at most "
        f"{preset.budget.max_seeds} seeds")
    asked = ask(preset.scene, PRESET_SETS, questions, over, run_root(out, preset.label), preset.pilot,
                parallel, skip, preset.budget, log)
    cfg.seeds = list(range(1, max(a.seeds for a in asked.answers.values()) + 1))
    return PresetResult(preset, cfg, asked, not skip, (time.perf_counter() - t0) / 60,
                        (cpu_seconds() - cpu0) / 60)


def with_budget(preset: Preset, max_seeds: int | None = None, core_minutes: float | None = None) -> Preset:
    """``preset`` with its budget's most seeds and core-minutes replaced where given (its caps per set kept)."""
    given = {k: v for k, v in (("max_seeds", max_seeds), ("core_minutes", core_minutes)) if v is not None}
    return replace(preset, budget=replace(preset.budget, **given)) if given else preset


def cross_validate_all(out: Path, parallel: int = 2, only: list[str] | None = None, done=None,
                       questions: tuple[Question, ...] = PRESET_QUESTIONS, max_seeds: int | None = None,
                       core_minutes: float | None = None) -> list[PresetResult]:
    """The ``questions`` of every preset of :data:`PRESETS` (``only`` these labels), in order, each within its
    budget (``max_seeds``, ``core_minutes``: every preset's instead, where given); ``done(results)`` after each,
    so that the table of what is finished can be written."""
    results = []
    for preset in PRESETS:
        if only and preset.label not in only:
            continue
        results.append(answer_preset(with_budget(preset, max_seeds, core_minutes), out, parallel, questions))
        if done is not None:
            done(results)
    return results
