"""``compare demo``: one question decided in a few minutes — do YADE and the reference, running the same law with
the same integrator from the same packings, agree on the heap angle and the phase-resolved wall forces?

Its protocol was chosen for that, on 2 cores within ~5 minutes:
* the vibrated bottom of Fig. 2 in a 4 cm box of 240 discs (Fig. 2's layer depth), 20 cycles of the plate, the
  first 5 excluded: a heap forms within ~16 cycles (:data:`compare.crossval.xval.HEAP_CYCLES`), and each cycle
  adds phase samples to c(φ) and f_s(φ);
* YADE's native Hertz–Mindlin law in both engines (the reference implements it too, and tier 1 shows the two
  step alike to round-off): the exact Eq. (1) in YADE (the hook) runs ~10× slower, which would not fit; that
  question is the engine table of compare/reproduction/XVAL.md;
* seeds by power (:func:`compare.crossval.questions.ask`): a pilot of 12 seeds, grown within :data:`BUDGET`.
  The per-packing differences of ⟨θ⟩ spread by ~4.6° per seed (measured: 16 seeds, r = −0.04: the same packing
  gives no common heap after 20 cycles), so agreeing within its 2° floor takes ~45 seeds, f_s(φ) ~30;
* the rows: the heap angle, the mean coordination, the phase profiles c(φ) and f_s(φ) (20 bins each) and the
  cycle summaries of f_s; Holm's rule runs across these rows only.
"""
from __future__ import annotations

from pathlib import Path

from compare.crossval.questions import Asked, Budget, Question, RunSet, ask
from compare.crossval.xval import log, settings

SCENE = "vibrated-bottom"
OVERRIDES = {"box.width": 4.0, "box.n": 240, "run.cycles": 20.0, "observables.transient_cycles": 5.0}
SETS = {s.key: s for s in (RunSet("reference", "reference", "hertz-mindlin", "leapfrog"),
                           RunSet("yade", "yade", "hertz-mindlin"))}
ROWS = ("heap_angle", "coordination", "c(phi)", "f_s(phi)", "fs_net", "fs_cos")
QUESTION = Question("engine", "engine: reference hertz-mindlin+leapfrog vs YADE hertz-mindlin", "reference", "yade",
                    ROWS)
PILOT = 12
BUDGET = Budget(6.0, 64)  # core-minutes of runs (~7 s a seed for both engines), most seeds


def run_demo(out: Path, parallel: int = 2) -> Asked:
    """Run (or find complete) the demo's runs under ``out`` and answer its question."""
    cfg = settings(SCENE, False, PILOT, None, OVERRIDES)
    log(f"demo: {SCENE}, {cfg.n} discs in a 4 cm box, {cfg.steps} steps (20 cycles), YADE hertz-mindlin against "
        f"the reference's; pilot {PILOT} seeds, at most {BUDGET.max_seeds} within {BUDGET.core_minutes:g} "
        f"core-minutes -> {out}")
    return ask(SCENE, SETS, (QUESTION,), {**cfg.overrides, "run.steps": cfg.steps}, Path(out), PILOT, parallel,
               budget=BUDGET, progress=log)
