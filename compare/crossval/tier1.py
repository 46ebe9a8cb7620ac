"""Tier 1 at full size: every preset, both laws, reference ``--integrator leapfrog`` against ``yade_scenes``.

For each preset and law: a packing of the preset's own (``python3 -m reference pack``), the chaotic
amplification of the reference (two in-process leapfrog runs whose initial states differ by 1e-12 cm in one
disc), the horizon it allows (:func:`compare.crossval.tolerances.chaotic_horizon`), the 1 %-change signal (the reference
with k_n of the particles × 1.01 against the unchanged reference) and the engines' difference over that horizon
(``compare runs A B --trajectory`` on the CLI runs). :func:`run_table` writes the table
``compare/reproduction/TIER1.md`` and keeps the file's notes below it (from its first ``## `` heading on)::

    /usr/bin/python3 -c "from compare.crossval.tier1 import run_table; run_table('/tmp/tier1')"
"""
from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.crossval import comparison
from compare.crossval import tolerances as tol
from compare.execution.jobs import PYTHON, ROOT, child_env
from reference.engine import Simulation
from reference.packing import load_packing
from reference.scenes import load_scene

PRESETS = ("asym-shear", "sym-shear", "mono-shear", "vibrated-bottom", "vibrated-box")
LAWS = ("lee1993", "hertz-mindlin")
SAMPLING = ("run.sample_every=10", "run.snapshot_every=50", "observables.transient_steps=0")
SIGNAL_CHANGE = "contact.particle.kn"
TABLE = ROOT / "compare" / "reproduction" / "TIER1.md"


@dataclass
class Row:
    """One (preset, law) of the table; lengths in cm, forces in units of the weight W."""

    preset: str
    law: str
    amplification: np.ndarray    # (K,) chaotic amplification G after 100, 200, ... steps
    horizon: int
    signal_dx: float
    signal_df: float
    engine_dx: float
    engine_df: float

    # a scene's tolerance: geometric_tolerance of its own signal, never looser than the 30-disc box's
    @property
    def position_tol(self) -> float:
        return min(tol.geometric_tolerance(self.signal_dx), tol.POSITION)

    @property
    def force_tol(self) -> float:
        return min(tol.geometric_tolerance(self.signal_df), tol.TRAJECTORY_FORCE)

    @property
    def agree(self) -> bool:
        return self.engine_dx <= self.position_tol and self.engine_df <= self.force_tol


def call(args: list[str], log: Path) -> None:
    """Run one CLI command; raise with the log's tail when it fails."""
    with open(log, "w") as f:
        rc = subprocess.call(args, cwd=ROOT, env=child_env(), stdout=f, stderr=subprocess.STDOUT)
    if rc != 0:
        raise RuntimeError(f"{' '.join(args)} failed (exit {rc}); see {log}")


def corner_disc(pos: np.ndarray, width: float) -> int:
    """The disc nearest the lower right corner, (W, 0): where a moving wall meets a sidewall, the region whose
    divergence grew fastest in the measurements (compare/reproduction/TIER1.md)."""
    return int(np.argmin((pos[:, 0] - width) ** 2 + pos[:, 1] ** 2))


def amplification(scene: dict, packing: dict, law: str, steps: int) -> np.ndarray:
    """Chaotic amplification G(n) = max_i |x_i - x'_i| / 1e-12 cm at n = 100, 200, ..., ``steps``: two
    reference leapfrog runs, the second with one disc (:func:`corner_disc`) moved by 1e-12 cm in x."""
    moved = packing["pos"].copy()
    moved[corner_disc(moved, scene["box"]["width"]), 0] += tol.CHAOS_SEED
    a = Simulation(scene, packing["radius"], packing["pos"], packing["vel"], law, "leapfrog")
    b = Simulation(scene, packing["radius"], moved, packing["vel"], law, "leapfrog")
    out = []
    for _ in range(steps // 100):
        a.advance(100)
        b.advance(100)
        out.append(np.abs(a.integrator.pos - b.integrator.pos).max() / tol.CHAOS_SEED)
    return np.array(out)


def one_row(preset: str, law: str, seed: int, work: Path) -> Row:
    """Packing, chaos pair, horizon, reference runs (base and 1 % k_n) and the YADE run of one table row."""
    work.mkdir(parents=True, exist_ok=True)
    pack = work / f"{preset}-{seed}.npz"
    if not pack.exists():
        call([PYTHON, "-m", "reference", "pack", preset, "--seed", str(seed), "--out", str(pack)], work / "pack.log")
    scene = load_scene(preset)
    gain = amplification(scene, load_packing(pack, scene), law, tol.MAX_HORIZON)
    horizon = tol.chaotic_horizon(100 * np.arange(1, len(gain) + 1), gain)
    sets = [x for s in SAMPLING for x in ("--set", s)]
    common = [preset, "--packing", str(pack), "--seed", str(seed), "--law", law, "--steps", str(horizon), *sets]
    runs = {}
    for tag, extra in (("ref", []), ("ref-kn", ["--set", f"{SIGNAL_CHANGE}={1.01 * scene['contact']['particle']['kn']}"])):
        runs[tag] = work / f"{law}-{tag}"
        call([PYTHON, "-m", "reference", "run", *common, *extra, "--integrator", "leapfrog", "--quiet",
              "--out", str(runs[tag])], work / f"{law}-{tag}.log")
    runs["yade"] = work / f"{law}-yade"
    call([PYTHON, "-m", "yade_scenes", "run", *common, "--quiet", "--out", str(runs["yade"])],
         work / f"{law}-yade.log")
    ref, ref_kn, yade = comparison.load_runs([runs["ref"], runs["ref-kn"], runs["yade"]])
    signal = comparison.compare_trajectories(ref, ref_kn, horizon).rows
    engine = comparison.compare_trajectories(ref, yade, horizon).rows
    return Row(preset, law, gain, horizon, signal[0].difference, signal[1].difference,
               engine[0].difference, engine[1].difference)


def format_table(rows: list[Row], seed: int) -> str:
    """The markdown table of TIER1.md."""
    lines = ["# Tier 1 at full size", "",
             f"Reference (`--integrator leapfrog`) against `yade_scenes`, the same law and the same packing "
             f"(`python3 -m reference pack PRESET --seed {seed}`), over the horizon H of each scene "
             "(compare/crossval/tolerances.py, tier 1). G(n): chaotic amplification of a 1e-12 cm displacement of the disc "
             "nearest the lower right corner after n steps (reference, the same law). Signal: the reference with "
             "the particles' k_n × 1.01 against the reference. Tolerance: sqrt(ε_e/ε_p) of the signal, at most "
             "the 30-disc box's. Written by `compare.crossval.tier1.run_table`.", "",
             "| preset | law | G(100) | G(H) | H (steps) | 1 % signal dx (cm) | dF (W) | engines dx (cm) | "
             "dF (W) | tol dx (cm) | tol dF (W) | agree |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        g_h = r.amplification[r.horizon // 100 - 1]
        lines.append(f"| {r.preset} | {r.law} | {r.amplification[0]:.3g} | {g_h:.3g} | {r.horizon} | "
                     f"{r.signal_dx:.2e} | {r.signal_df:.2e} | {r.engine_dx:.2e} | {r.engine_df:.2e} | "
                     f"{r.position_tol:.1e} | {r.force_tol:.1e} | {'yes' if r.agree else 'NO'} |")
    return "\n".join(lines) + "\n"


def notes_of(path: Path) -> str:
    """The written part of an existing table file: from its first ``## `` heading on, after a blank line ('' if
    the file or the heading is missing)."""
    text = Path(path).read_text() if Path(path).exists() else ""
    start = text.find("\n## ")
    return "" if start < 0 else "\n" + text[start + 1:]


def run_table(work: Path, seed: int = 1, presets=PRESETS, laws=LAWS, out: Path = TABLE) -> list[Row]:
    """Run every (preset, law) row under ``work`` and write the table to ``out``, keeping its notes; returns
    the rows."""
    rows = [one_row(p, law, seed, Path(work) / p) for p in presets for law in laws]
    Path(out).write_text(format_table(rows, seed) + notes_of(out))
    return rows
