"""A sweep as jobs: yade-batch tables (or sweep TOMLs, converted to tables) → one :class:`compare.execution.jobs.Job` per line.

A table (format and its one reader: :mod:`yade_scenes.batch.tables`) has one line per point × seed. Every
line becomes a Job: scene = the sweep's base, overrides = :func:`reference.scenes.point_overrides`
(the sweep's ``set``, the point's ``set``, then ``run.steps`` and a transient of half of it when the line's
``steps`` > 0), the line's seed
and label; the law is the one asked for, else the line's, else the engine's default (LAMMPS: lee1993, its one). The run directory and
packing follow from the job alone, so a sweep started again skips every finished run, whatever executor ran
it before. The table's ``out`` column is not used: run directories always live under the sweep directory.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from compare.execution.jobs import ENGINES, Job
from reference.scenes import SWEEPS, SceneError, load_sweep, point_overrides
from yade_scenes.batch.tables import TableError, format_table, read_table, table_rows

DEFAULT_LAW = {"reference": "lee1993", "yade": "hertz-mindlin", "lammps": "lee1993"}
ONE_LAW = {"lammps": "lee1993"}  # engines that run one law only (compare lammps run --law)


class SweepError(ValueError):
    """Bad input to a sweep (table, sweep, executor); the message says what and where."""


def say(message: str) -> None:
    """A progress line of the sweep on stderr."""
    print(f"sweep: {message}", file=sys.stderr, flush=True)


def is_table(source: str) -> bool:
    """A table is a file that is not a ``.toml``; anything else is a sweep name or a ``.toml`` path."""
    path = Path(source)
    return path.suffix != ".toml" and path.is_file()


def table_lines(path) -> list[dict]:
    """:func:`yade_scenes.batch.tables.read_table`, its errors as :class:`SweepError`."""
    try:
        return read_table(path)
    except TableError as err:
        raise SweepError(str(err)) from None


def sweep_table(source: str, law: str, steps: int = 0, out_dir=None) -> tuple[list[dict], Path | None]:
    """Convert a sweep (name or ``.toml``) to table rows; with ``out_dir`` also write ``out_dir/tables/NAME.table``.

    A sweep given as a path outside ``reference/scenes/sweeps`` keeps that (absolute) path in the ``sweep``
    column, so that the table's consumers (this module, yade-batch's job script) can load it.
    """
    try:
        rows = table_rows(source, law, steps)
    except (SceneError, ValueError, IndexError) as err:
        raise SweepError(f"sweep {source}: {err}") from None
    path = Path(source)
    if path.suffix == ".toml" and path.resolve().parent != SWEEPS.resolve():
        for row in rows:
            row["sweep"] = str(path.resolve())
    written = None
    if out_dir is not None:
        written = Path(out_dir) / "tables" / f"{path.stem}.table"
        written.parent.mkdir(parents=True, exist_ok=True)
        command = f"python3 -m compare sweep {source} --law {law}" + (f" --steps {steps}" if steps else "")
        written.write_text(format_table(rows, path.stem, command))
    return rows, written


@lru_cache(maxsize=None)
def sweep_of(name: str) -> dict:
    """The sweep definition ``name`` (read once per process; callers must not modify it)."""
    try:
        return load_sweep(name)
    except SceneError as err:
        raise SweepError(str(err)) from None


def row_job(row: dict, engine: str, law: str | None = None) -> Job:
    """The :class:`Job` of one table line (see the module docstring); its scene is resolved here, once."""
    sweep = sweep_of(row["sweep"])
    where = f"table line {row.get('description', row)}"
    try:
        index = int(row["point"])
        point = sweep["points"][index]
    except (IndexError, ValueError, TypeError):
        raise SweepError(f"{where}: sweep {row['sweep']} has no point {row['point']!r}") from None
    label = row.get("label", point["label"])
    if label != point["label"]:
        raise SweepError(f"{where}: label {label!r} is not point {index}'s label {point['label']!r} in sweep "
                         f"{row['sweep']}: regenerate the table")
    law = law or row.get("law") or DEFAULT_LAW[engine]
    if ONE_LAW.get(engine, law) != law:
        raise SweepError(f"{where}: law {law} cannot run in {engine}, which runs {ONE_LAW[engine]} only: give --law "
                         f"{ONE_LAW[engine]}")
    job = Job.make(engine, law, sweep["base"], int(row["seed"]),
                   point_overrides(sweep, index, int(row.get("steps", 0) or 0)), label=label)
    try:
        job.resolved()
    except SceneError as err:
        raise SweepError(f"{where}: {err}") from None
    return job


@dataclass
class Sweep:
    """The sweep as run: the table lines (``rows``), one Job per line (``jobs``, parallel to rows), and the
    table files read or written."""

    sources: list
    engine: str
    law: str | None
    rows: list = field(default_factory=list)
    jobs: list = field(default_factory=list)
    tables: list = field(default_factory=list)

    def points(self) -> list[tuple]:
        """(sweep name, point index, label) in first-seen order."""
        return list(dict.fromkeys((r["sweep"], int(r["point"]), j.label) for r, j in zip(self.rows, self.jobs)))

    def jobs_of(self, sweep: str, point: int) -> list[Job]:
        return [j for r, j in zip(self.rows, self.jobs) if r["sweep"] == sweep and int(r["point"]) == point]


def build_sweep(sources, engine: str, law: str | None = None, out_dir=None, steps: int = 0,
                seeds=None, points=None) -> Sweep:
    """Read every source (tables, or sweeps converted to tables) into a :class:`Sweep`; ``seeds``/``points``
    keep only those seeds / point indices."""
    if engine not in ENGINES:
        raise SweepError(f"unknown engine '{engine}' (choose from {', '.join(ENGINES)})")
    sweep = Sweep(list(sources), engine, law)
    for source in map(str, sources):
        if is_table(source):
            if steps:
                raise SweepError("--steps applies to a sweep TOML; a table carries its own 'steps' column")
            rows, table = table_lines(source), Path(source)
        else:
            rows, table = sweep_table(source, law or DEFAULT_LAW[engine], steps, out_dir)
        if seeds:
            rows = [r for r in rows if int(r["seed"]) in seeds]
        if points is not None:
            rows = [r for r in rows if int(r["point"]) in points]
        sweep.rows += rows
        sweep.tables.append(table)
    if not sweep.rows:
        raise SweepError("no table lines left to run (check --seeds / --points)")
    sweep.jobs = [row_job(r, engine, law) for r in sweep.rows]
    return sweep
