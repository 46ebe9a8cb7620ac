"""The benchmark's measured cost of YADE's exact-Eq. (1) hook against YADE's native law, and the measured speed of
a LAMMPS job, for the code that plans by them.

The numbers are in ``compare/bench/measured.json`` (:data:`MEASURED`), one entry per scene: the particle-steps/s
of ``yade-native`` and ``yade-lee`` (``python3 -m yade_scenes run --law hertz-mindlin|lee1993``, one core, the
same packing) and their ratio, with the date, machine and load of the run and where the numbers come from.
``python3 -m compare bench`` rewrites a scene's entry whenever a full-size run measures both cases on it
(:func:`record`, called by :mod:`compare.bench.suite`); compare/BENCHMARKS.md is the full report of such a run.

The file's ``lammps_jobs`` (:func:`lammps_cost`) are the particle-steps/s of whole LAMMPS jobs (``python3 -m compare
lammps run``: the job's wall-clock from its meta.json, LAMMPS's start and the conversion of its outputs included),
written by hand from the runs its ``source`` names; the benchmark keeps them (its LAMMPS case is a speed peer with
one radius class and nothing recorded, not a job). The scheduler weighs a LAMMPS task by them.

Every place that needs the hook's cost reads it through :func:`hook_cost`: the scheduling weight of a task
(:func:`compare.execution.jobs.task_cost`), the CPU minutes xval gives for a preset it does not run with the hook
(:func:`compare.crossval.xval.hook_cut`), and the reproduction's protocol (:mod:`compare.reproduce`). This module
imports none of compare's rooms, so that each of them may read it.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

MEASURED = Path(__file__).resolve().parent / "bench" / "measured.json"
NATIVE_CASE, HOOK_CASE = "yade-native", "yade-lee"  # the benchmark's case names (compare.bench.cases)
ABOUT = ("YADE's exact-Eq. (1) hook (yade_scenes/lee_hook.py, law lee1993) against YADE's native law "
         "(hertz-mindlin): particle-steps/s of the benchmark's yade-lee and yade-native cases on one core from the "
         "same packing, and yade-lee/yade-native. Read by compare.measured.hook_cost; rewritten per scene by "
         "'python3 -m compare bench' whenever a full-size run (no --quick, --scale 1, 3 repeats or more, settled "
         "packings) measures both cases on it.")


@dataclass(frozen=True)
class HookCost:
    """The hook's measured cost on one scene."""

    scene: str
    """The benchmarked scene the numbers are for."""
    n: int
    """Discs in that scene."""
    native: float
    """Particle-steps/s of YADE's native law (hertz-mindlin), one core."""
    hook: float
    """Particle-steps/s of YADE with the exact-Eq. (1) hook (lee1993), one core."""
    ratio: float
    """hook / native as measured (below 1: the hook is slower)."""
    date: str
    """When it was measured."""

    @property
    def slowdown(self) -> float:
        """How many times longer a step takes with the hook than with the native law (1 / ratio)."""
        return 1.0 / self.ratio


@dataclass(frozen=True)
class LammpsCost:
    """The measured speed of LAMMPS jobs on one scene."""

    scene: str
    """The scene (with the protocol overrides its entry names) the number is for."""
    n: int
    """Discs in that run."""
    rate: float
    """Particle-steps/s of a whole ``compare lammps run`` job (its meta.json's wall_clock_s), one core."""
    date: str
    """When it was measured."""


@lru_cache(maxsize=None)
def read(path: Path = MEASURED) -> dict:
    """The measured file (cached: it is read once per process)."""
    data = json.loads(Path(path).read_text())
    if not data.get("scenes"):
        raise ValueError(f"{path} holds no measured scene")
    return data


def hook_cost(scene: str | None = None, path: Path = MEASURED) -> HookCost:
    """The hook's cost on ``scene`` when the benchmark measured it there; for any other scene (or None) the
    costliest measured one, so that an estimate or a schedule never takes the hook for cheaper than measured."""
    entries = read(Path(path))["scenes"]
    name = scene if scene in entries else min(entries, key=lambda s: entries[s]["yade_lee_over_native"])
    e = entries[name]
    return HookCost(name, int(e["N"]), float(e["yade_native_particle_steps_per_s"]),
                    float(e["yade_lee_particle_steps_per_s"]), float(e["yade_lee_over_native"]), str(e["date"]))


def lammps_cost(scene: str | None = None, path: Path = MEASURED) -> LammpsCost:
    """LAMMPS's measured job speed on ``scene`` when measured there; for any other scene (or None) the slowest
    measured one (a schedule never takes LAMMPS for cheaper than measured)."""
    entries = read(Path(path))["lammps_jobs"]
    name = scene if scene in entries else min(entries, key=lambda s: entries[s]["particle_steps_per_s"])
    e = entries[name]
    return LammpsCost(name, int(e["N"]), float(e["particle_steps_per_s"]), str(e["date"]))


def entries_of(cases: list[dict], machine: dict) -> dict:
    """The file's entry of every scene whose ``cases`` (the benchmark's case entries) include both the native and
    the hook case."""
    by = {(c["case"], c["scene"]): c for c in cases}
    out = {}
    for (name, scene), native in by.items():
        hook = by.get((HOOK_CASE, scene))
        if name != NATIVE_CASE or hook is None:
            continue
        out[scene] = {"N": native["N"],
                      "yade_native_particle_steps_per_s": native["particle_steps_per_s"],
                      "yade_lee_particle_steps_per_s": hook["particle_steps_per_s"],
                      "yade_lee_over_native": hook["particle_steps_per_s"] / native["particle_steps_per_s"],
                      "steps": {NATIVE_CASE: native["steps"], HOOK_CASE: hook["steps"]},
                      "repeats": {NATIVE_CASE: native["repeats"], HOOK_CASE: hook["repeats"]},
                      "loadavg_1min_start_end": {NATIVE_CASE: native["loadavg"], HOOK_CASE: hook["loadavg"]},
                      "date": time.strftime("%Y-%m-%d"),
                      "machine": f"{machine['cpu']}, {machine['cores']} cores",
                      "source": "python3 -m compare bench (medians of the repeats)"}
    return out


def record(cases: list[dict], machine: dict, path: Path = MEASURED) -> list[str]:
    """Write the entries of the scenes these cases measured into ``path`` (other scenes' entries, and the file's
    other tables, are kept); the scenes written."""
    new = entries_of(cases, machine)
    if not new:
        return []
    path = Path(path)
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        old = {}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**old, "about": ABOUT, "scenes": {**old.get("scenes", {}), **new}}, indent=1) + "\n")
    read.cache_clear()
    return sorted(new)
