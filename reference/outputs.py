"""Run outputs: the one schema and the one writer that both engines use.

A run is a directory holding ``meta.json`` and ``series.npz``. ``meta.json`` is written first with
``status: running``; the series are written to a temporary file and moved into place, and only then is
``meta.json`` replaced (atomically) by one with ``status: complete``. A run that fails is marked
``status: failed`` with the error; one that is killed stays ``running``. Readers accept only ``complete``.

Series (T samples): ``t`` (T,), ``step`` (T,), ``phase`` (T,) NaN without vibration, ``wall_pos`` (T, 3, 2),
``wall_force`` (T, 3, 2) force of each wall (left, right, bottom) on the particles, ``coordination`` (T,)
particle–particle contacts per particle, ``n_contacts`` (T,) particle–particle contacts, ``kinetic_energy`` (T,)
erg; in a run whose scene has a ``schedule`` also ``schedule_value`` (T,), the scheduled parameter that
the sample's forces were computed with; in a run with an energy ledger (:mod:`reference.energy`) also, in erg,
``potential_energy`` (T,) Σ m g y, ``normal_elastic_energy`` (T,), ``tangential_elastic_energy`` (T,),
``damping_dissipation`` (T,) cumulative (≥ 0: taken out), ``wall_work`` (T, 3) cumulative work of each wall on the
particles (positive: fed in) and ``tangential_work`` (T, 2) cumulative work of the tangential spring-or-Coulomb
force below the cap and at the cap (negative: taken out); E_kin + E_pot + E_n - Σ wall_work + D - Σ
tangential_work is then constant up to the integration error. Snapshots (S): ``snap_step`` (S,), ``snap_pos`` (S, N, 2), ``snap_vel`` (S, N, 2);
and ``radius`` (N,). The writer records raw series and snapshots only: every observable (the heap angle
included) is computed from them in ``compare/observables/``. Standard library and numpy only, so that YADE's
Python imports it too.

Contacts of the snapshots (optional, :data:`CONTACT_KEYS`: all or none; runs written before them lack them): C
contacts in all, snapshot k's being rows ``contact_offsets[k]:contact_offsets[k + 1]`` of the flat arrays;
``contact_offsets`` (S + 1,) int64 from 0 to C; ``contact_i`` (C,) int32 the disc i; ``contact_j`` (C,) int32
the disc j of a disc pair, or -1 - w for wall w (-1 left, -2 right, -3 bottom); and float32: ``contact_fn``,
``contact_fs`` (C,) dyn, the force on i from j (or the wall) along n, unit vector from j (or from the wall,
the wall's normal into the box) to i, and along s, n turned clockwise by π/2, signed (the force on i is
F_n n + F_s s; j gets the opposite: the convention of :mod:`reference.laws`; naming a pair's discs the other
way round turns n and s over and leaves F_n and F_s as they are, and the engines do: the reference's i < j,
YADE's i > j); ``contact_overlap`` (C,) cm (> 0);
``contact_vn`` (C,) cm/s, (v_i - v_j)·n, the relative normal velocity that the law was given (NaN where the
engine does not expose it: YADE's native law). These are the contacts and forces of the force evaluation
that gave the snapshot's sample (its ``wall_force``, which they sum to), i.e. at the positions that
evaluation saw: the predictor's for gear5, those before the step's position update for leapfrog and YADE (the
snapshot's minus dt × its velocity), the starting state itself at step 0. Size: 24 bytes a contact; 1.9 contacts a disc in a sheared pile (asym-shear,
150 discs, measured), so 45 bytes a disc and snapshot, 1.4 times snap_pos and snap_vel; the floats hardly
compress, and the compressed series.npz of that run grew by 85 %.
"""
from __future__ import annotations

import io
import json
import os
import platform
import shutil
import socket
import sys
import time
import zipfile
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .scenes import CAP_VARIABLE

PROJECT_VERSION = "0.2.0"  # 0.2: no heap_angle series (computed from the snapshots by compare/)
SERIES_KEYS = ("t", "step", "phase", "wall_pos", "wall_force", "coordination", "n_contacts",
               "kinetic_energy")
SNAPSHOT_KEYS = ("snap_step", "snap_pos", "snap_vel")
LEDGER_KEYS = ("potential_energy", "normal_elastic_energy", "tangential_elastic_energy", "damping_dissipation",
               "wall_work", "tangential_work")  # optional: runs of engines without a ledger lack them
# Per-contact arrays of the snapshots (module docstring): name -> dtype, written all or none.
CONTACT_DTYPES = {"contact_offsets": np.int64, "contact_i": np.int32, "contact_j": np.int32,
                  "contact_fn": np.float32, "contact_fs": np.float32, "contact_overlap": np.float32,
                  "contact_vn": np.float32}
CONTACT_KEYS = tuple(CONTACT_DTYPES)
CONTACT_FIELDS = tuple(k[len("contact_"):] for k in CONTACT_KEYS[1:])  # what one snapshot's contacts hold
N_WALLS = 3  # contact_j = -1 - wall for wall 0, 1, 2 (left, right, bottom)
REQUIRED_META = ("engine", "engine_version", "law", "options", "integrator", "scene", "seed", "steps", "dt",
                 "wall_clock_s", "particle_steps_per_s", "status")


def cap_line(scene: dict) -> str | None:
    """The one line a run prints when ``$LEE1993_MAX_STEPS`` cut it (:func:`reference.scenes.capped`: the scene
    records ``run.uncapped_steps``), or None for a full run."""
    full = scene["run"].get("uncapped_steps", 0)
    if not full:
        return None
    return (f"capped: {CAP_VARIABLE} cut this {scene['name']} run to {scene['run']['steps']} of its {full} steps "
            "(transient and window scaled alike): not a full run")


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
        if self.scene["run"].get("uncapped_steps"):  # a capped run says so at the top of its meta.json
            self.meta["step_cap"] = {"variable": CAP_VARIABLE, "steps": self.scene["run"]["steps"],
                                     "uncapped_steps": self.scene["run"]["uncapped_steps"]}
        self.series = {key: [] for key in SERIES_KEYS}
        self.scheduled = []  # schedule_value per sample (runs with a schedule only)
        self.ledger = {key: [] for key in LEDGER_KEYS}  # per sample (runs with an energy ledger only)
        self.snaps = {key: [] for key in SNAPSHOT_KEYS}
        self.contacts = []  # per snapshot: a dict of CONTACT_FIELDS, (C_k,) each
        self.started = time.perf_counter()
        self.first_step = 0  # the step this process started from (a resumed run's checkpoint step)

    def start(self, resumed_from: int | None = None) -> None:
        """Create the directory and mark it as running (refuses to overwrite a complete run)."""
        meta_path = self.dir / "meta.json"
        # the object only, not the full check: that resolves the scene, which a standalone script cannot import
        if meta_path.exists() and meta_object(self.dir).get("status") == "complete":
            raise FileExistsError(f"{self.dir} already holds a complete run; choose another --out")
        self.dir.mkdir(parents=True, exist_ok=True)
        if resumed_from is not None:
            self.meta.setdefault("resumed_from_steps", []).append(resumed_from)
            self.first_step = resumed_from
        write_json_atomic(meta_path, self.meta)
        if cap_line(self.scene):
            print(cap_line(self.scene), file=sys.stderr, flush=True)
        self.started = time.perf_counter()

    def sample(self, step: int, t: float, phase: float, wall_pos: np.ndarray, wall_force: np.ndarray,
               n_contacts: int, kinetic_energy: float, schedule_value: float | None = None,
               ledger: dict | None = None) -> None:
        """Record one sample; wall_pos and wall_force (3, 2) in cm and dyn, kinetic_energy in erg;
        ``schedule_value`` the scheduled parameter of the forces (None without a schedule); ``ledger`` the
        :data:`LEDGER_KEYS` of the sample, erg (None without a ledger)."""
        values = dict(t=t, step=step, phase=phase, wall_pos=np.array(wall_pos, float),
                      wall_force=np.array(wall_force, float), coordination=2.0 * n_contacts / len(self.radius),
                      n_contacts=n_contacts, kinetic_energy=kinetic_energy)
        for key, value in values.items():
            self.series[key].append(value)
        if schedule_value is not None:
            self.scheduled.append(schedule_value)
        if ledger is not None:
            for key in LEDGER_KEYS:
                self.ledger[key].append(np.array(ledger[key], float))

    def snapshot(self, step: int, pos: np.ndarray, vel: np.ndarray, contacts: dict | None = None) -> None:
        """Record positions and velocities, each (N, 2), and the contacts of the sample's force evaluation:
        ``contacts`` a dict of :data:`CONTACT_FIELDS`, (C,) each (module docstring; None: not recorded). The
        contact arrays are written only when every snapshot has them."""
        self.snaps["snap_step"].append(step)
        self.snaps["snap_pos"].append(np.array(pos, float))
        self.snaps["snap_vel"].append(np.array(vel, float))
        if contacts is not None:
            self.contacts.append({key: np.array(contacts[key], CONTACT_DTYPES[f"contact_{key}"])
                                  for key in CONTACT_FIELDS})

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
        out.update({key: np.asarray(v, float) for key, v in self.ledger.items() if v})
        if self.contacts and len(self.contacts) == len(self.snaps["snap_step"]):
            out.update(contact_arrays(self.contacts))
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
        self.ledger = {key: list(state.get(f"rec_{key}", [])) for key in LEDGER_KEYS}
        self.contacts = snapshot_contacts({k: state[f"rec_{k}"] for k in CONTACT_KEYS}) \
            if "rec_contact_offsets" in state else []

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


def contact_arrays(per_snapshot: list[dict]) -> dict:
    """The flat :data:`CONTACT_KEYS` arrays of the snapshots' contacts (a dict of :data:`CONTACT_FIELDS` each)."""
    counts = [len(c["i"]) for c in per_snapshot]
    out = {"contact_offsets": np.concatenate(([0], np.cumsum(counts, dtype=np.int64))).astype(np.int64)}
    for key in CONTACT_FIELDS:
        dtype = CONTACT_DTYPES[f"contact_{key}"]
        out[f"contact_{key}"] = np.concatenate([np.asarray(c[key], dtype) for c in per_snapshot] or [np.zeros(0, dtype)])
    return out


def snapshot_contacts(series: dict) -> list[dict]:
    """The contacts of each snapshot, a dict of :data:`CONTACT_FIELDS` each, from the flat arrays (the inverse
    of :func:`contact_arrays`)."""
    offsets = series["contact_offsets"]
    return [{key: series[f"contact_{key}"][a:b] for key in CONTACT_FIELDS} for a, b in zip(offsets[:-1], offsets[1:])]


def select_snapshots(series: dict, index) -> dict:
    """A shallow copy of ``series`` keeping the snapshots ``index`` (indices or a boolean mask over the S
    snapshots) and, where it has them, their contacts."""
    out = dict(series)
    for key in SNAPSHOT_KEYS:
        out[key] = series[key][index]
    if has_contacts(series):
        per_snapshot = snapshot_contacts(series)
        out.update(contact_arrays([per_snapshot[k] for k in np.arange(len(per_snapshot))[index]]))
    return out


def has_contacts(series: dict) -> bool:
    """Whether a run's series hold the snapshots' contacts (runs written before them do not)."""
    return "contact_offsets" in series


# The fields of meta.json and their JSON types, by status: what the writer records when a run starts
# (:class:`Recorder`'s ``meta``) and what it adds when the run completes; a run to resume (running, or failed)
# also needs its packing. A field that is present has its type whatever the status.
NUMBER = (int, float)
META_AT_START = {"engine": (str,), "engine_version": (str,), "law": (str,), "options": (dict,),
                 "integrator": (dict,), "scene": (dict,), "seed": (int, type(None)), "steps": (int,),
                 "dt": NUMBER, "status": (str,)}
META_OF = {"complete": {**META_AT_START, "wall_clock_s": NUMBER, "particle_steps_per_s": NUMBER, "steps_done": (int,)},
           "running": {**META_AT_START, "packing": (dict,)},
           "failed": {**META_AT_START, "packing": (dict,)}}
META_TYPES = {"packing": (dict,), **META_OF["complete"]}


def read_meta(run_dir: str | os.PathLike) -> dict:
    """The meta.json of a run directory, checked by :func:`check_meta`; raises :class:`RunIncomplete` naming
    the file (and the field) for a missing, unreadable or malformed one."""
    meta = meta_object(Path(run_dir))
    check_meta(Path(run_dir) / "meta.json", meta)
    return meta


def meta_object(run_dir: Path) -> dict:
    """The JSON object of ``run_dir/meta.json`` with a ``status`` of :data:`META_OF`; raises
    :class:`RunIncomplete` naming the file."""
    path = run_dir / "meta.json"
    try:
        with open(path, "rb") as fh:
            meta = json.loads(fh.read().decode("utf-8"))
    except (OSError, ValueError) as err:  # ValueError: JSON, UTF-8
        raise RunIncomplete(f"{run_dir}: no readable meta.json ({err})") from None
    if not isinstance(meta, dict):
        raise RunIncomplete(f"{path}: not a run's meta.json (a JSON {type(meta).__name__}, not an object); "
                            "run it again")
    if not isinstance(meta.get("status"), str) or meta["status"] not in META_OF:
        raise RunIncomplete(f"{path}: field 'status' is {json.dumps(meta.get('status'))}, not one of "
                            f"{', '.join(META_OF)}; run it again")
    return meta


def check_meta(path: Path, meta: dict) -> None:
    """Raise :class:`RunIncomplete` naming ``path`` and the field unless ``meta`` holds every field that its
    status needs (:data:`META_OF`), each field of :data:`META_TYPES` has its type, and the scene has the shape of
    a resolved one (:func:`reference.scenes.schema.recorded_scene_problem`)."""
    for key in META_OF[meta["status"]]:
        if key not in meta:
            raise RunIncomplete(f"{path}: a {meta['status']} run's meta.json lacks the field '{key}'; run it again")
    for key, types in META_TYPES.items():
        value = meta.get(key)
        if key in meta and (not isinstance(value, types) or (isinstance(value, bool) and bool not in types)):
            raise RunIncomplete(f"{path}: field '{key}' is {json.dumps(value)[:60]}, not of type "
                                f"{' or '.join('null' if t is type(None) else t.__name__ for t in types)}; "
                                "run it again")
    from .scenes.schema import recorded_scene_problem
    problem = recorded_scene_problem(meta["scene"])
    if problem:
        raise RunIncomplete(f"{path}: field 'scene' is not a recorded scene ({problem}); run it again")


def load_run(run_dir: str | os.PathLike) -> tuple[dict, dict]:
    """Read a complete run: returns ``(meta, series)`` with the series checked by :func:`check_series`;
    raises :class:`RunIncomplete` otherwise."""
    meta = meta_object(Path(run_dir))
    if meta["status"] != "complete":
        raise RunIncomplete(f"{run_dir}: run is not complete (status: {meta['status']!r})")
    check_meta(Path(run_dir) / "meta.json", meta)
    path = Path(run_dir) / "series.npz"
    try:
        with np.load(path) as data:
            series = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, AttributeError, TypeError, zipfile.BadZipFile, zlib.error) as err:
        # AttributeError, TypeError: a single .npy array, which is no archive
        raise RunIncomplete(f"{run_dir}: marked complete but its series.npz is unreadable ({type(err).__name__}: "
                            f"{err}); run it again") from None
    check_series(path, series)
    return meta, series


# Shape of every array of series.npz in the module docstring's letters: T samples, S snapshots, N discs.
SERIES_SHAPES = {"t": ("T",), "step": ("T",), "phase": ("T",), "wall_pos": ("T", 3, 2), "wall_force": ("T", 3, 2),
                 "coordination": ("T",), "n_contacts": ("T",), "kinetic_energy": ("T",), "schedule_value": ("T",),
                 "potential_energy": ("T",), "normal_elastic_energy": ("T",), "tangential_elastic_energy": ("T",),
                 "damping_dissipation": ("T",), "wall_work": ("T", 3), "tangential_work": ("T", 2),
                 "snap_step": ("S",), "snap_pos": ("S", "N", 2), "snap_vel": ("S", "N", 2), "radius": ("N",),
                 "contact_offsets": ("S+1",), **{k: ("C",) for k in CONTACT_KEYS[1:]}}
WHAT = {"T": "samples", "S": "snapshots", "N": "discs", "C": "contacts"}
MAY_BE_EMPTY = ("C",)  # a run may have no contact at all


def check_series(path, series: dict) -> None:
    """Raise :class:`RunIncomplete` naming ``path`` and the array unless ``series`` holds every array of the
    module docstring (``schedule_value``, :data:`LEDGER_KEYS` and :data:`CONTACT_KEYS` optional) with the shape
    of :data:`SERIES_SHAPES` (a letter with ``+1``: one more than that letter), one T, S, N and C for all, at
    least one sample, one snapshot and one disc, of real numeric dtype, with radii finite and > 0, and the
    contacts as :func:`check_contacts` wants them."""
    missing = [k for k in SERIES_KEYS + SNAPSHOT_KEYS + ("radius",) if k not in series]
    if missing:
        raise RunIncomplete(f"{path.parent}: series.npz lacks {', '.join(missing)}; run it again")
    sizes = {}
    for key, dims in SERIES_SHAPES.items():
        if key not in series:
            continue
        a = series[key]
        if a.dtype.kind not in "iuf":
            raise RunIncomplete(f"{path}: array '{key}' has dtype {a.dtype}, not a real number; run it again")
        if a.ndim != len(dims) or any(size != want for size, want in zip(a.shape, dims) if isinstance(want, int)):
            raise RunIncomplete(f"{path}: array '{key}' has shape {a.shape}, not ({', '.join(map(str, dims))}); "
                                "run it again")
        for size, dim in zip(a.shape, dims):
            if not isinstance(dim, str):
                continue
            letter, extra = (dim[:-2], 1) if dim.endswith("+1") else (dim, 0)
            if sizes.setdefault(letter, (size - extra, key))[0] != size - extra:
                raise RunIncomplete(f"{path}: array '{key}' has {dim} = {size} but '{sizes[letter][1]}' has "
                                    f"{letter} = {sizes[letter][0]}; run it again")
    empty = [f"{WHAT[letter]} ('{key}')" for letter, (size, key) in sizes.items()
             if size <= 0 and letter not in MAY_BE_EMPTY]
    if empty:
        raise RunIncomplete(f"{path}: no {empty[0]}: nothing to analyse; run it again")
    radius = series["radius"]
    if not np.all(np.isfinite(radius) & (radius > 0)):
        raise RunIncomplete(f"{path}: array 'radius' holds a radius that is not finite and > 0; run it again")
    check_contacts(path, series)


def check_contacts(path, series: dict) -> None:
    """Raise :class:`RunIncomplete` naming ``path`` and the array unless the series hold all of
    :data:`CONTACT_KEYS` or none, the offsets and indices being integers, the offsets rising from 0 to the
    number of contacts, each ``contact_i`` a disc and each ``contact_j`` another disc or a wall (-1, -2, -3).
    Shapes are :func:`check_series`'s."""
    present = [k for k in CONTACT_KEYS if k in series]
    if not present:
        return
    if len(present) < len(CONTACT_KEYS):
        lacking = [k for k in CONTACT_KEYS if k not in series]
        raise RunIncomplete(f"{path}: series.npz has {present[0]} but lacks {', '.join(lacking)} (the contact "
                            "arrays come all or none); run it again")
    for key in ("contact_offsets", "contact_i", "contact_j"):
        if series[key].dtype.kind not in "iu":
            raise RunIncomplete(f"{path}: array '{key}' has dtype {series[key].dtype}, not an integer; run it again")
    offsets, n = series["contact_offsets"], len(series["radius"])
    if offsets[0] != 0 or offsets[-1] != len(series["contact_i"]) or np.any(np.diff(offsets) < 0):
        raise RunIncomplete(f"{path}: array 'contact_offsets' does not rise from 0 to the {len(series['contact_i'])} "
                            "contacts; run it again")
    i, j = series["contact_i"], series["contact_j"]
    if np.any((i < 0) | (i >= n)) or np.any((j < -N_WALLS) | (j >= n)) or np.any(i == j):
        raise RunIncomplete(f"{path}: array 'contact_i' or 'contact_j' holds an index that is no disc of the {n} "
                            f"(nor a wall, -1 to -{N_WALLS}, for contact_j); run it again")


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
