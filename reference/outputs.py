"""Run outputs: the one schema and the one writer that both engines use.

A run is a directory holding ``meta.json`` and ``series.npz``. ``meta.json`` is written first with
``status: running``; the series are written to a temporary file and moved into place, and only then is
``meta.json`` replaced (atomically) by one with ``status: complete``. A run that fails is marked
``status: failed`` with the error; one that is killed stays ``running``. Readers accept only ``complete``.

Series (T samples): ``t`` (T,), ``step`` (T,), ``phase`` (T,) NaN without vibration, ``wall_pos`` (T, 3, 2),
``wall_force`` (T, 3, 2) force of each wall (left, right, bottom) on the particles, ``coordination`` (T,)
particle–particle contacts per particle, ``n_contacts`` (T,) particle–particle contacts, ``kinetic_energy`` (T,)
erg; in a run whose scene has a ``schedule`` also ``schedule_value`` (T,), the scheduled parameter that
the sample's forces were computed with. Snapshots (S): ``snap_step`` (S,), ``snap_pos`` (S, N, 2), ``snap_vel`` (S, N, 2);
and ``radius`` (N,). The writer records raw series and snapshots only: every observable (the heap angle
included) is computed from them in ``compare/observables/``. Standard library and numpy only, so that YADE's
Python imports it too.
"""
from __future__ import annotations

import io
import json
import os
import platform
import shutil
import socket
import time
import zipfile
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np

PROJECT_VERSION = "0.2.0"  # 0.2: no heap_angle series (computed from the snapshots by compare/)
SERIES_KEYS = ("t", "step", "phase", "wall_pos", "wall_force", "coordination", "n_contacts",
               "kinetic_energy")
SNAPSHOT_KEYS = ("snap_step", "snap_pos", "snap_vel")
REQUIRED_META = ("engine", "engine_version", "law", "options", "integrator", "scene", "seed", "steps", "dt",
                 "wall_clock_s", "particle_steps_per_s", "status")


class RunIncomplete(RuntimeError):
    """A run directory that is missing, not a run, or not marked complete."""


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON to ``path`` through a temporary file and an atomic rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=1, sort_keys=True, default=float)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_npz_atomic(path: Path, arrays: dict, compressed: bool = False) -> None:
    """Write ``arrays`` as an ``.npz`` file through a hidden temporary file and an atomic rename; a failed
    write (a full disk) raises OSError and leaves ``path`` as it was and no temporary file. The archive is
    built in memory first, so that numpy's zip writer never meets the failing disk (it would leave an
    unclosed archive that complains again when collected)."""
    buffer = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buffer, **arrays)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    try:
        with open(tmp, "wb") as fh:
            fh.write(buffer.getbuffer())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


class Recorder:
    """Collects samples and snapshots during a run and writes the run directory.

    ``meta`` must hold the engine-side fields (engine, engine_version, law, options, integrator, scene, seed,
    dt, steps and anything else worth recording); the recorder adds timing, status and the series.
    """

    def __init__(self, out_dir: str | os.PathLike, meta: dict, radius: np.ndarray):
        self.dir = Path(out_dir)
        self.scene = meta["scene"]
        self.radius = np.asarray(radius, float)
        self.meta = {**meta, "project_version": PROJECT_VERSION, "host": socket.gethostname(),
                     "python": platform.python_version(), "numpy": np.__version__, "status": "running"}
        self.series = {key: [] for key in SERIES_KEYS}
        self.scheduled = []  # schedule_value per sample (runs with a schedule only)
        self.snaps = {key: [] for key in SNAPSHOT_KEYS}
        self.started = time.perf_counter()
        self.first_step = 0  # the step this process started from (a resumed run's checkpoint step)

    def start(self, resumed_from: int | None = None) -> None:
        """Create the directory and mark it as running (refuses to overwrite a complete run)."""
        meta_path = self.dir / "meta.json"
        if meta_path.exists() and read_meta(self.dir).get("status") == "complete":
            raise FileExistsError(f"{self.dir} already holds a complete run; choose another --out")
        self.dir.mkdir(parents=True, exist_ok=True)
        if resumed_from is not None:
            self.meta.setdefault("resumed_from_steps", []).append(resumed_from)
            self.first_step = resumed_from
        write_json_atomic(meta_path, self.meta)
        self.started = time.perf_counter()

    def sample(self, step: int, t: float, phase: float, wall_pos: np.ndarray, wall_force: np.ndarray,
               n_contacts: int, kinetic_energy: float, schedule_value: float | None = None) -> None:
        """Record one sample; wall_pos and wall_force (3, 2) in cm and dyn, kinetic_energy in erg;
        ``schedule_value`` the scheduled parameter of the forces (None without a schedule)."""
        values = dict(t=t, step=step, phase=phase, wall_pos=np.array(wall_pos, float),
                      wall_force=np.array(wall_force, float), coordination=2.0 * n_contacts / len(self.radius),
                      n_contacts=n_contacts, kinetic_energy=kinetic_energy)
        for key, value in values.items():
            self.series[key].append(value)
        if schedule_value is not None:
            self.scheduled.append(schedule_value)

    def snapshot(self, step: int, pos: np.ndarray, vel: np.ndarray) -> None:
        """Record positions and velocities, each (N, 2)."""
        self.snaps["snap_step"].append(step)
        self.snaps["snap_pos"].append(np.array(pos, float))
        self.snaps["snap_vel"].append(np.array(vel, float))

    def arrays(self) -> dict:
        n = len(self.radius)
        out = {key: np.asarray(v, float) for key, v in self.series.items()}
        out["step"] = out["step"].astype(np.int64)
        out["n_contacts"] = out["n_contacts"].astype(np.int64)
        out["wall_pos"] = out["wall_pos"].reshape(-1, 3, 2)
        out["wall_force"] = out["wall_force"].reshape(-1, 3, 2)
        out["snap_step"] = np.asarray(self.snaps["snap_step"], np.int64)
        out["snap_pos"] = np.asarray(self.snaps["snap_pos"], float).reshape(-1, n, 2)
        out["snap_vel"] = np.asarray(self.snaps["snap_vel"], float).reshape(-1, n, 2)
        out["radius"] = self.radius
        if self.scheduled:
            out["schedule_value"] = np.asarray(self.scheduled, float)
        return out

    def state(self) -> dict:
        """The series so far as arrays, for a checkpoint."""
        return {f"rec_{k}": v for k, v in self.arrays().items() if k != "radius"}

    def restore(self, state: dict) -> None:
        """Continue from a checkpoint's series (the inverse of :meth:`state`)."""
        for key in SERIES_KEYS:
            self.series[key] = list(state[f"rec_{key}"])
        for key in SNAPSHOT_KEYS:
            self.snaps[key] = list(state[f"rec_{key}"])
        self.scheduled = list(state.get("rec_schedule_value", []))

    def finish(self, steps_done: int, extra: dict | None = None) -> dict:
        """Write ``series.npz`` then mark the run complete; returns the final meta. ``wall_clock_s`` and
        ``particle_steps_per_s`` are those of the steps run in this process (``steps_this_process``: all of
        them, or those after the checkpoint a resumed run started from)."""
        wall = time.perf_counter() - self.started
        steps_here = steps_done - self.first_step
        write_npz_atomic(self.dir / "series.npz", self.arrays(), compressed=True)
        self.meta.update(extra or {})
        self.meta.update(status="complete", steps_done=steps_done, steps_this_process=steps_here,
                         wall_clock_s=wall, particle_steps_per_s=steps_here * len(self.radius) / max(wall, 1e-12))
        write_json_atomic(self.dir / "meta.json", self.meta)
        return self.meta

    def fail(self, error: str) -> None:
        """Mark the run failed (series are not written, so nothing looks complete)."""
        self.meta.update(status="failed", error=error, wall_clock_s=time.perf_counter() - self.started)
        if self.dir.exists():
            write_json_atomic(self.dir / "meta.json", self.meta)


def read_meta(run_dir: str | os.PathLike) -> dict:
    path = Path(run_dir) / "meta.json"
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, json.JSONDecodeError) as err:
        raise RunIncomplete(f"{run_dir}: no readable meta.json ({err})") from None


def load_run(run_dir: str | os.PathLike) -> tuple[dict, dict]:
    """Read a complete run: returns ``(meta, series)``; raises :class:`RunIncomplete` otherwise."""
    meta = read_meta(run_dir)
    if meta.get("status") != "complete":
        raise RunIncomplete(f"{run_dir}: run is not complete (status: {meta.get('status')!r})")
    try:
        with np.load(Path(run_dir) / "series.npz") as data:
            series = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as err:
        raise RunIncomplete(f"{run_dir}: marked complete but its series.npz is unreadable ({type(err).__name__}: "
                            f"{err}); run it again") from None
    missing = [k for k in SERIES_KEYS + SNAPSHOT_KEYS + ("radius",) if k not in series]
    if missing:
        raise RunIncomplete(f"{run_dir}: series.npz lacks {', '.join(missing)}")
    return meta, series


# What identifies the runs of one set (seeds of one experiment): members must agree on these.
SET_KEYS = ("engine", "law", "scene", "steps")


def set_differences(metas: list[dict]) -> list[str]:
    """How the runs of one set differ in :data:`SET_KEYS` (the scene compared as a whole, and named by its
    first differing dotted key): one text per key, empty when they are alike."""
    out = []
    for key in SET_KEYS:
        values = [m.get(key) for m in metas]
        if any(v != values[0] for v in values[1:]):
            if key == "scene":
                out.append("scene: " + ", ".join(sorted({first_difference(values[0], v) for v in values[1:]
                                                          if v != values[0]})))
            else:
                out.append(f"{key}: " + ", ".join(sorted({json.dumps(v) for v in values})))
    return out


def first_difference(a, b, prefix: str = "") -> str:
    """The first dotted key where nested dicts ``a`` and ``b`` differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                return first_difference(a.get(key), b.get(key), f"{prefix}{key}.")
    return f"{prefix.rstrip('.')} {json.dumps(a)} vs {json.dumps(b)}"


@contextmanager
def removed_on_error(path: str | os.PathLike, keep=lambda: False):
    """Remove what this block created at ``path`` (a file or directory, and any missing parents it made)
    when the block raises, unless ``keep()`` says it holds something worth keeping (a resumable run).
    Whatever existed before the block is left alone."""
    path = Path(path).absolute()
    first_new = next((p for p in [path, *path.parents][::-1] if not p.exists()), None)
    try:
        yield
    except BaseException:
        if first_new is not None and first_new.exists() and not keep():
            if first_new.is_dir():
                shutil.rmtree(first_new, ignore_errors=True)
            else:
                first_new.unlink(missing_ok=True)
        raise
