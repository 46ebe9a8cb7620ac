"""What every study of the reproduction shares: engines, jobs, windows of ⟨θ⟩, formatting and verdicts.

A study module defines ``TITLE``, ``plan(quick) -> Plan`` (its runs, declared once: jobs under keys,
:mod:`compare.studies.shared.plan`) and ``analyse(ctx, runs) -> str`` (a markdown section, figures written into
``ctx.figures``). The reproduction runs the plan's jobs and hands ``analyse`` the :class:`~.plan.Runs` of that
same plan: the analysis reads runs by the plan's keys only, and a key the plan does not declare raises
:class:`~.plan.UndeclaredRun`. Adding a study is one module and one line in ``compare/studies/__init__.py``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.crossval import decision as dc
from compare.execution.jobs import Job
from compare.observables import diagnostics, heap, summary
from compare.observables.stats import Estimate, seed_mean, time_average
from reference.outputs import select_snapshots

from .plan import Plan, Runs

# engine key -> (engine, law, integrator, label used in tables and figures)
ENGINES = {
    "reference": ("reference", "lee1993", "gear5", "reference: Eq. (1), Gear"),
    "yade-hm": ("yade", "hertz-mindlin", "leapfrog", "YADE: native Hertz–Mindlin"),
    "yade-lee": ("yade", "lee1993", "leapfrog", "YADE: exact Eq. (1) hook"),
}
PAPER_WINDOW_STEPS = 5000  # "each angle is averaged over approximately 5000 points" (read as 5000 steps)


@dataclass
class Context:
    """Where a study writes figures (``figures``, linked relative to ``out``), and whether the runs are quick.
    Its runs come separately, as the :class:`~.plan.Runs` of its plan."""

    out: Path
    figures: Path
    quick: bool

    def figure(self, name: str) -> Path:
        self.figures.mkdir(parents=True, exist_ok=True)
        return self.figures / name

    def link(self, path: Path) -> str:
        return str(Path(path).relative_to(self.out))


def job(engine_key: str, scene: str, seed: int, overrides: dict | None = None, label: str = "base") -> Job:
    engine, law, integrator, _ = ENGINES[engine_key]
    return Job.make(engine, law, scene, seed, overrides or {}, integrator, label)


def label_of(engine_key: str) -> str:
    return ENGINES[engine_key][3]


def grouped(runs: Runs, analyse, keys=None) -> dict:
    """{key: [analyse(series, scene) of each finished run declared under key]} over ``keys`` (default: every
    declared key, in order); keys without a finished run are left out."""
    out: dict = {}
    for key in runs.keys() if keys is None else keys:
        for meta, series in runs.of(key):
            out.setdefault(key, []).append(analyse(series, meta["scene"]))
    return out


def single_scene_plan(scene: str, engines, seeds, common: dict, slow: dict) -> Plan:
    """The runs of a single-scene study, keyed by engine: every seed with the ``common`` overrides; the slow
    exact-Eq. (1) YADE hook only the first seed, with the ``slow`` overrides."""
    return Plan.of((e, job(e, scene, s, slow if e == "yade-lee" else common))
                   for e in engines for s in (seeds[:1] if e == "yade-lee" else seeds))


def theta_windows(series: dict, scene: dict) -> dict:
    """⟨θ⟩ of one run (degrees) over the paper's short window (the last 5000 steps) and over the scene's analysis
    window (the long window, :func:`compare.observables.summary.heap_estimate`), the drift of θ over the long
    window (deg/s, :func:`compare.observables.diagnostics.drift`), and the long-window mean with the scene's
    other surface estimator ("second")."""
    last = int(series["step"][-1])
    steps, theta = heap.theta_series(series, scene)
    long = summary.heap_estimate(series, scene)
    inside = (steps >= long.window[0]) & (steps <= long.window[1])
    other = "material" if scene["observables"]["surface"] == "highest" else "highest"
    return {"paper": time_average(steps, theta, max(scene["observables"]["transient_steps"],
                                                    last - PAPER_WINDOW_STEPS)),
            "long": long, "second": summary.heap_estimate(series, scene, other, False),
            "drift": diagnostics.drift(steps[inside] * scene["run"]["dt"], theta[inside])}


def over_seeds(values: list) -> Estimate | None:
    """The studies' seed mean (:func:`compare.observables.stats.seed_mean`): seeds without a finite value left
    out, one seed keeps its own (block or cycle) error, the error of K >= 2 seeds is their spread alone; None
    when no seed has a value."""
    est = seed_mean(values, keep_single=True, skip_missing=True)
    return None if math.isnan(est.mean) else est  # NaN: no seed left


def fmt(est: Estimate | None, digits: int = 1, unit: str = "") -> str:
    if est is None:
        return "—"
    if not math.isfinite(est.se):
        return f"{est.mean:.{digits}f}{unit} (1 seed)"
    return f"{est.mean:.{digits}f} ± {est.se:.{digits}f}{unit} (n={est.n})"


def theta_at(series: dict, scene: dict, step: int) -> float:
    """θ (degrees) of the last snapshot at or before ``step``."""
    k = max(int(np.searchsorted(series["snap_step"], step, side="right")) - 1, 0)
    walls = heap.snapshot_walls(series)[k]
    return heap.heap_angle(series["snap_pos"][k], series["radius"], walls, scene)


def final_snapshot(series: dict, scene: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """Positions (N, 2) of the last snapshot, the wall positions then (3, 2), and θ there (degrees)."""
    walls = heap.snapshot_walls(series)[-1]
    return series["snap_pos"][-1], walls, heap.heap_angle(series["snap_pos"][-1], series["radius"], walls, scene)


ZERO_FLOOR_DEG = 2.0  # a claimed zero angle: effects below the heap-angle floor of compare/crossval/tolerances.py (2°)


def effect(est: Estimate) -> dc.Difference:
    """An estimate over seeds as the effect the decision rule tests: mean ± se on the seeds' dof (K − 1; a single
    seed's own error keeps its blocks' or cycles' dof)."""
    return dc.Difference(est.mean, est.se, est.degrees)


def verdict(est: Estimate | None, expected: str, paper: float | None = None, floor: float = ZERO_FLOOR_DEG) -> str:
    """The reproduction's word for one claim about an estimate (mean ± se over seeds), by the project's one
    decision rule (:func:`compare.crossval.decision.claim_verdict`, Student-t on the seeds' dof).

    expected '>0' / '<0': reproduced when the sign is shown one-sided at ALPHA_SIGN = 2.5 %; not reproduced when
    the opposite sign is shown, when |effect| < ``floor`` is shown (TOST at 5 %), or, with ``paper`` (the paper's
    value), when an effect as large as the paper's is excluded one-sided at 2.5 %; inconclusive otherwise, with
    the smallest effect the runs could have shown (t_{0.975,ν} se). A reproduced effect that differs from the
    paper's value at 5 % two-sided is "reproduced but weaker/stronger (by how much)".
    expected '=0' (an equivalence test against ``floor``, the size below which an effect does not matter, in
    the estimate's unit): reproduced when |effect| < floor is shown (TOST at 5 %), not reproduced when
    |effect| > floor is shown one-sided at 2.5 %, inconclusive in between.
    """
    if est is None or not math.isfinite(est.mean):
        return "not run"
    d = effect(est)
    if not d.usable:
        return "inconclusive (1 seed: no error bar)"
    word = dc.claim_verdict(d, expected, floor)
    reach = dc.t_quantile(1 - dc.ALPHA_SIGN, d.dof) * d.se
    if expected == "=0":
        return {"reproduced": f"reproduced (|value| < {floor:g} shown, TOST at {dc.ALPHA_EQUIVALENCE:.0%})",
                "not reproduced": f"not reproduced (beyond {floor:g}, one-sided {dc.ALPHA_SIGN:.1%})"}.get(
            word, f"inconclusive (zero within {floor:g} neither shown nor excluded; t se = {reach:.2g})")
    sign = 1.0 if expected == ">0" else -1.0
    if word == "reproduced":
        if paper is not None and dc.zero_p_value(dc.Difference(d.value - paper, d.se, d.dof)) <= 2 * dc.ALPHA_SIGN:
            word = "weaker" if abs(est.mean) < abs(paper) else "stronger"
            return f"reproduced but {word} (by {abs(est.mean - paper):.2g})"
        return "reproduced"
    if word == "not reproduced":
        return word
    if paper is not None and dc.sign_p_value(dc.Difference(d.value - paper, d.se, d.dof), -sign) <= dc.ALPHA_SIGN:
        return "not reproduced"  # an effect as large as the paper's is excluded
    return f"inconclusive (smallest effect it could show: {reach:.2g})"


def truncated(series: dict, last_step: int) -> dict:
    """The series as if the run had stopped at ``last_step`` (samples and snapshots after it dropped)."""
    keep = series["step"] <= last_step
    out = select_snapshots(series, series["snap_step"] <= last_step)
    for k in ("t", "step", "phase", "wall_pos", "wall_force", "coordination", "n_contacts", "kinetic_energy"):
        out[k] = series[k][keep]
    return out


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
