"""A study's runs, declared once: the :class:`Plan` (jobs under keys) is what the reproduction runs, and the
:class:`Runs` built from that same plan is all its analysis can read.

A key names what the analysis groups by (an engine, a sweep point, a variant); several jobs may share a key
(the seeds of a point), in the order declared. Asking :class:`Runs` for a key the plan does not declare raises
:class:`UndeclaredRun`: an analysis that drifted from its plan fails loudly instead of showing runs as missing.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Hashable, Iterable

from compare.execution.jobs import Job
from reference.outputs import RunIncomplete, load_run, read_meta
from reference.scenes import SceneError


class UndeclaredRun(LookupError):
    """A study's analysis asked for runs under a key its plan does not declare."""


@dataclass(frozen=True)
class Plan:
    """The runs of one study: ``entries`` (key, Job) in order; ``refused`` (key, Job, why): declared runs that the
    scene checks refuse (e.g. a time step beyond the stability bound), which never run."""

    entries: tuple[tuple[Hashable, Job], ...] = ()
    refused: tuple[tuple[Hashable, Job, str], ...] = ()

    @staticmethod
    def of(pairs: Iterable[tuple[Hashable, Job]], check: bool = False) -> "Plan":
        """A plan of (key, job) pairs; with ``check`` each job's scene is resolved first and a refused one is kept
        in ``refused`` with the reason."""
        entries, refused = [], []
        for key, job in pairs:
            why = refusal(job) if check else None
            if why is None:
                entries.append((key, job))
            else:
                refused.append((key, job, why))
        return Plan(tuple(entries), tuple(refused))

    def __add__(self, other: "Plan") -> "Plan":
        return Plan(self.entries + other.entries, self.refused + other.refused)

    @property
    def jobs(self) -> list[Job]:
        """The jobs to run, in order."""
        return [job for _, job in self.entries]


def refusal(job: Job) -> str | None:
    """Why a job cannot run (its scene fails a check), or None."""
    try:
        job.resolved()
    except SceneError as err:
        return str(err)
    return None


class Runs:
    """The runs of one :class:`Plan` under the reproduction's ``root``, read by key only (see the module
    docstring); ``missing``: the declared jobs asked for that have no complete run."""

    def __init__(self, plan: Plan, root: Path):
        self.root, self.missing = Path(root), []
        self._jobs: dict = {}
        for key, job in plan.entries:
            self._jobs.setdefault(key, []).append(job)
        self._refused = {key: why for key, _, why in plan.refused}

    def keys(self) -> list:
        """The declared keys that have jobs to run, in the order declared."""
        return list(self._jobs)

    def jobs(self, key: Hashable) -> list[Job]:
        """The jobs declared under ``key`` (none if all were refused); raises :class:`UndeclaredRun`."""
        if key not in self._jobs and key not in self._refused:
            raise UndeclaredRun(f"the analysis asked for runs under {key!r}, which its plan does not declare "
                                f"(declared: {', '.join(map(repr, self.keys())) or 'none'})")
        return self._jobs.get(key, [])

    def of(self, key: Hashable) -> list[tuple[dict, dict]]:
        """(meta, series) of each finished run declared under ``key``, in order; the others go to ``missing``."""
        out = []
        for job in self.jobs(key):
            try:
                out.append(load_run(job.run_dir(self.root)))
            except (RunIncomplete, OSError):
                self.missing.append(job)
        return out

    def failures(self, key: Hashable) -> list[str]:
        """The error of each run declared under ``key`` that ran and failed (e.g. a blow-up), in order."""
        out = []
        for job in self.jobs(key):
            try:
                meta = read_meta(job.run_dir(self.root))
            except RunIncomplete:
                continue
            if meta.get("status") == "failed":
                out.append(meta.get("error", "failed"))
        return out

    def refused(self, key: Hashable) -> str | None:
        """Why the scene checks refused a run declared under ``key``, or None; raises :class:`UndeclaredRun`."""
        self.jobs(key)
        return self._refused.get(key)
