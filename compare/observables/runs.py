"""Complete runs as the observables read them: a run directory's meta.json and series, and its total weight.

The one loader of run directories for the analysis (:func:`load_runs`); everything else in
:mod:`compare.observables` works on the ``series`` dict and the resolved ``scene`` it holds.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reference.commandline import BadInput
from reference.outputs import RunIncomplete, load_run
from reference.particles import disc_masses


@dataclass
class Run:
    """One complete run: its directory, meta.json and series arrays."""

    path: Path
    meta: dict
    series: dict

    @property
    def scene(self) -> dict:
        return self.meta["scene"]

    @property
    def label(self) -> str:
        return run_label(self.meta)


def run_label(meta: dict) -> str:
    """``engine/law+integrator`` of a run's meta, e.g. ``yade/lee1993+leapfrog``."""
    integ = meta.get("integrator", {})
    name = integ.get("name", "?") if isinstance(integ, dict) else str(integ)
    return f"{meta.get('engine', '?')}/{meta.get('law', '?')}+{name.split()[0]}"


def load_runs(paths) -> list[Run]:
    """Load complete runs; raises RunIncomplete (with the directory named) for any that is not, BadInput for
    none at all."""
    runs = []
    for p in paths:
        p = Path(p)
        if not p.is_dir():
            raise RunIncomplete(f"{p}: not a run directory")
        meta, series = load_run(p)
        runs.append(Run(p, meta, series))
    if not runs:
        raise BadInput("no runs given")
    return runs


def total_weight(run: Run) -> float:
    """Σ m g of the discs in dyn (masses per the run's ``options.mass``)."""
    sc = run.scene
    m = disc_masses(np.asarray(run.series["radius"], float), sc["particles"]["density"], sc["options"]["mass"])
    return float(m.sum() * sc["gravity"])
