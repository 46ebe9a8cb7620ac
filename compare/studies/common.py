"""What every study of the reproduction shares: engines, jobs, windows of ⟨θ⟩, formatting and verdicts.

A study module defines ``TITLE``, ``jobs(quick) -> list[Job]`` and ``analyse(ctx) -> str`` (a markdown
section, figures written into ``ctx.figures``). Adding a study is one module and one line in
``compare/studies/__init__.py``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.jobs import Job
from compare.observables.stats import Estimate, heap_angle_average, seed_mean
from reference.outputs import RunIncomplete, load_run

# engine key -> (engine, law, integrator, label used in tables and figures)
ENGINES = {
    "reference": ("reference", "lee1993", "gear5", "reference: Eq. (1), Gear"),
    "yade-hm": ("yade", "hertz-mindlin", "leapfrog", "YADE: native Hertz–Mindlin"),
    "yade-lee": ("yade", "lee1993", "leapfrog", "YADE: exact Eq. (1) hook"),
}
PAPER_WINDOW_STEPS = 5000  # "each angle is averaged over approximately 5000 points" (read as 5000 steps)


@dataclass
class Context:
    """Where a study finds its runs (``root``) and writes figures (``figures``, linked relative to ``out``)."""

    root: Path
    out: Path
    figures: Path
    quick: bool
    missing: list = field(default_factory=list)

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


def load(ctx: Context, j: Job):
    """(meta, series) of a finished job, or None (recorded in ``ctx.missing``)."""
    try:
        return load_run(j.run_dir(ctx.root))
    except (RunIncomplete, OSError):
        ctx.missing.append(j)
        return None


def runs_by_engine(ctx: Context, scene: str, engines, seeds, common: dict, slow: dict) -> dict:
    """{engine: [(meta, series), ...]} of a single-scene study; the slow exact-Eq. (1) YADE hook ran only the
    first seed, with the ``slow`` overrides."""
    out = {}
    for e in engines:
        wanted = [(seeds[0], slow)] if e == "yade-lee" else [(s, common) for s in seeds]
        out[e] = [r for r in (load(ctx, job(e, scene, s, o)) for s, o in wanted) if r]
    return out


def single_scene_jobs(scene: str, engines, seeds, common: dict, slow: dict) -> list:
    """The jobs that :func:`runs_by_engine` reads."""
    return [job(e, scene, s, slow if e == "yade-lee" else common)
            for e in engines for s in (seeds[:1] if e == "yade-lee" else seeds)]


def theta_windows(series: dict, scene: dict) -> dict[str, Estimate]:
    """⟨θ⟩ of one run over the paper's short window (the last 5000 steps) and over everything after the
    scene's transient (the long window); block-averaged errors, degrees."""
    last = int(series["step"][-1])
    transient = scene["observables"]["transient_steps"]
    return {"paper": heap_angle_average(series, max(transient, last - PAPER_WINDOW_STEPS)),
            "long": heap_angle_average(series, transient)}


def over_seeds(values: list) -> Estimate | None:
    """Mean over seeds with the seed-to-seed standard error (None without values)."""
    means = [float(v.mean if isinstance(v, Estimate) else v) for v in values if v is not None]
    means = [m for m in means if math.isfinite(m)]
    if not means:
        return None
    if len(means) == 1:
        return Estimate(means[0], math.nan, 1)
    return seed_mean(means)


def fmt(est: Estimate | None, digits: int = 1, unit: str = "") -> str:
    if est is None:
        return "—"
    if not math.isfinite(est.se):
        return f"{est.mean:.{digits}f}{unit} (1 seed)"
    return f"{est.mean:.{digits}f} ± {est.se:.{digits}f}{unit} (n={est.n})"


def sign_verdict(est: Estimate | None, expected: str, z: float = 2.0) -> str:
    """'agrees' when the estimate has the expected sign ('>0', '<0', '=0') at z standard errors."""
    if est is None:
        return "not run"
    se = est.se if math.isfinite(est.se) else 0.0
    if expected == ">0":
        return "agrees" if est.mean - z * se > 0 else "does not agree"
    if expected == "<0":
        return "agrees" if est.mean + z * se < 0 else "does not agree"
    return "agrees" if abs(est.mean) <= max(z * se, 2.0) else "does not agree"


def final_snapshot(series: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """Positions (N, 2) of the last snapshot, the wall positions then (3, 2), and θ there."""
    step = int(series["snap_step"][-1])
    k = min(int(np.searchsorted(series["step"], step)), len(series["step"]) - 1)
    return series["snap_pos"][-1], series["wall_pos"][k], float(series["heap_angle"][k])


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
