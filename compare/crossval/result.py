"""What one cross-validation (:func:`compare.crossval.xval.cross_validate`) returns: :class:`XvalResult`, with its
resolved :class:`XvalSettings` and, with ``power``, one :class:`compare.crossval.questions.Round` per round of
seeds.

Read by :mod:`compare.crossval.report` (``report.md``, ``XVAL.md``) and :mod:`compare.cli` (the printed tables,
the exit status). Units: steps of the scene's dt, seconds and minutes of wall-clock unless a field says CPU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from compare.crossval.comparison import Comparison, Run


@dataclass
class XvalSettings:
    """The resolved settings of a cross-validation, the same for every engine."""

    overrides: dict
    """Scene overrides (dotted key -> value) given to both engines, the transient included; without ``run.steps``."""
    steps: int
    """Driven steps per run."""
    seeds: list[int]
    """The packing seeds run (after ``power``: every seed of every batch)."""
    transient: int
    """Steps excluded from the time averages (observables.transient_steps)."""
    n: int
    """Discs per run (box.n)."""


@dataclass
class XvalResult:
    """A finished cross-validation: its settings, run directories and loaded runs, the three comparisons, timings
    and the report written. The run sets (keys of :attr:`dirs` and :attr:`runs`) are those of
    :func:`compare.crossval.xval.run_sets`: ``ref-tier2`` (reference lee1993+gear5), ``ref-c2c`` (reference
    law+leapfrog; absent without the engine table) and ``yade`` (YADE with the law)."""

    scene: str
    """Preset name or scene file, as given."""
    law: str
    """YADE's law: 'lee1993' or 'hertz-mindlin' (the reference's ref-c2c set runs it too)."""
    settings: XvalSettings
    dirs: dict[str, list[Path]]
    """Run directories per run set, one per seed in the order of ``settings.seeds``."""
    runs: dict[str, list[Run]]
    """The loaded runs per run set, as :attr:`dirs`."""
    engine: Comparison | None
    """Engine table: reference law+leapfrog against YADE law (code-to-code); None without the engine table."""
    tier2: Comparison
    """Tier-2 table: reference lee1993+gear5 against YADE law."""
    trajectory: Comparison | None
    """Trajectories of the first seed (engine pair; reported, not checked); None without the engine table or when
    they could not be compared."""
    quick: bool
    """Whether the quick settings (:data:`compare.crossval.xval.QUICK`) were used."""
    packings: list[Path]
    """The packing file of each seed (order of ``settings.seeds``), shared by every engine."""
    power: list | None = None
    """One :class:`compare.crossval.questions.Round` per round when seeds were chosen by power; None otherwise."""
    packings_s: float = 0.0
    """Wall-clock seconds spent making the packings (0 when every packing existed already)."""
    runs_s: float = 0.0
    """Wall-clock seconds of running and comparing every batch, the packings excluded."""
    total_s: float = math.nan
    """Wall-clock seconds of the whole cross-validation, the report included (set once the report is written)."""
    report: Path | None = None
    """The report.md written."""
    failed: list[str] = field(default_factory=list)
    """The runs that failed, 'set-key seed N: message'; the tables compare the packings that survived in both
    sides."""

    def tables(self) -> list[Comparison]:
        """The checked tables that exist: the engine table (when run) and tier 2."""
        return [c for c in (self.engine, self.tier2) if c is not None]
