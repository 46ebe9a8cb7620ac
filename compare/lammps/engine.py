"""One LAMMPS run: scene + packing -> LAMMPS files -> ``lmp`` -> the run directory, through the one writer.

:func:`run` maps the scene (:mod:`.mapping`), writes the data file and the input into ``DIR/lammps/``
(:mod:`.inputs`), starts the run directory with :class:`reference.outputs.Recorder` (``status: running``), runs
Debian's ``lmp`` there serially, then converts LAMMPS's outputs — ``samples.txt`` (kinetic energy, contacts, wall
forces) and ``snapshots.dump`` (positions, velocities) — into the Recorder's samples and snapshots and finishes
the run (``meta.json`` complete, ``series.npz``); the text outputs are removed once converted, the input, the
data file and LAMMPS's log stay. Sample k is LAMMPS's step ``start_step + k``: sample 0 is LAMMPS's setup
evaluation at the initial state, positions are those after the step, velocities full-step (velocity-Verlet); the
wall forces are those computed at the positions the step started from, as the reference's leapfrog and YADE record
them (LAMMPS's ``fix wall/gran ... contacts`` of the step before: :mod:`.inputs`), so that ``compare runs
--trajectory`` holds LAMMPS against them step by step; ``wall_pos`` where the fixes have the walls
(:func:`.mapping.wall_positions`), the phase that of the scene's drive.

A run fails (``status: failed``, :class:`RunFailed`) when ``lmp`` exits non-zero (its ERROR line is the
message: lost atoms, a bad input), when its outputs are short, or when a sample or a snapshot fails the
reference's check (a non-finite state, an overlap beyond :data:`reference.engine.MAX_OVERLAP_RATIO` of the
smaller radius); a Ctrl-C stops ``lmp`` and marks the run failed too (a LAMMPS run is not resumable).

``lmp`` runs with one OpenMP thread and OpenMPI told to start no daemon and open no TCP port
(:data:`MPI_ENV`: a singleton without them would start ``orted`` and listen on 0.0.0.0).
"""
from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
from collections import deque
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from reference.commandline import child_dies_with_us
from reference.engine import MAX_OVERLAP_RATIO
from reference.outputs import Recorder
from reference.packing import packing_info
from reference.walls import phase

from . import inputs
from .mapping import Mapping, map_scene, wall_positions, with_truncated_history

LMP = "lmp"
WORK_DIR = "lammps"  # inside the run directory
MPI_ENV = {"OMPI_MCA_ess_singleton_isolated": "1", "OMPI_MCA_btl": "self,vader"}
ENGINE, LAW = "lammps", "lee1993"
INTEGRATOR = {"name": "velocity-Verlet (LAMMPS fix nve)",
              "positions": "those of leapfrog: forces from x_n and v_{n-1/2}, x_{n+1} = x_n + dt v_{n+1/2}",
              "velocities": "full step, v_n = v_{n-1/2} + dt a_n / 2",
              "wall_velocity": "exact at t_n (fix wall/gran shear and wiggle)"}
SAMPLING = {"step0": "LAMMPS's setup evaluation at the initial state", "positions": "after the step",
            "velocities": "full step (velocity-Verlet)", "wall_force": "computed at the positions the step started "
            "from, as leapfrog (the reference's, YADE's) records it: LAMMPS's force of the step before (fix "
            "wall/gran contacts summed over the radius groups; 2 x mean(step before, step) - step)",
            "kinetic_energy": "full-step velocities", "n_contacts": "compute contact/atom, halved"}
LOOP_TIME = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
THERMO_STEP = re.compile(r"^\s*(\d+)\s*$")
LOG_TAIL_LINES = 20


class LammpsMissing(RuntimeError):
    """Debian's ``lmp`` is not installed."""


class RunFailed(RuntimeError):
    """LAMMPS did not produce a complete run; the run directory is marked failed."""


def executable() -> str | None:
    """The path of ``lmp`` (``/usr/bin`` first: a different PATH may come first), or None."""
    return shutil.which(LMP, path=os.pathsep.join(["/usr/bin", os.environ.get("PATH", "")]))


def version(path: str | None = None) -> str:
    """'LAMMPS 29 Sep 2021 - Update 2' as ``lmp -h`` says it, or 'LAMMPS (version unknown)'."""
    try:
        out = subprocess.run([path or executable() or LMP, "-h"], capture_output=True, text=True, timeout=60,
                             env=environment()).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "LAMMPS (version unknown)"
    m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", out)
    return f"LAMMPS {m.group(1).strip()}" if m else "LAMMPS (version unknown)"


def environment() -> dict:
    """The environment of ``lmp``: serial, one thread, no MPI daemon or TCP port."""
    return {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), "OMP_NUM_THREADS": "1", **MPI_ENV}


def write_files(work: Path, mapping: Mapping, pos, vel, steps: int, record: bool = True) -> None:
    """The data file and the input script of ``steps`` steps in ``work`` (made when missing)."""
    work.mkdir(parents=True, exist_ok=True)
    inputs.write_data(work / inputs.DATA_FILE, mapping, pos, vel)
    inputs.write_input(work / inputs.INPUT_FILE, mapping, steps, record)


def run_lmp(work: Path, lmp: str, on_step=None) -> str:
    """Run ``lmp -in`` in ``work``; ``on_step(step)`` for each thermo line. Returns LAMMPS's log; raises
    :class:`RunFailed` (with the ERROR line) when it exits non-zero. ``lmp`` dies with this process, and is
    killed when this function is left early (a Ctrl-C)."""
    tail: deque[str] = deque(maxlen=LOG_TAIL_LINES)
    proc = subprocess.Popen([lmp, "-in", inputs.INPUT_FILE, "-log", inputs.LOG_FILE, "-nocite"], cwd=work,
                            env=environment(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=child_dies_with_us(signal.SIGKILL))
    try:
        for line in proc.stdout:
            tail.append(line.rstrip("\n"))
            m = THERMO_STEP.match(line)
            if m and on_step is not None:
                on_step(int(m.group(1)))
        rc = proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    log_path = work / inputs.LOG_FILE
    log = log_path.read_text(errors="replace") if log_path.exists() else "\n".join(tail)
    if rc != 0:
        errors = [line.strip() for line in log.splitlines() + list(tail) if "ERROR" in line]
        raise RunFailed(f"lmp exited with {describe_status(rc)}: "
                        + (errors[0] if errors else "; ".join(list(tail)[-3:]) or "no output"))
    return log


def describe_status(rc: int) -> str:
    if rc < 0:
        try:
            return f"signal {signal.Signals(-rc).name}"
        except ValueError:
            return f"signal {-rc}"
    return f"exit code {rc}"


def read_table(path: Path, columns: int, start_step: int) -> np.ndarray:
    """A ``fix ave/time`` file as an array (rows, columns), its steps counted from the driven phase's start."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.shape[1] != columns:
        raise RunFailed(f"{path}: {data.shape[1]} columns, not {columns}")
    data[:, 0] -= start_step
    return data


def read_samples(work: Path, mapping: Mapping) -> np.ndarray:
    """The samples (T, len(SAMPLE_COLUMNS)) with the wall forces of each sample's step as leapfrog records them:
    computed at the positions the step started from (LAMMPS's forces of the step before; sample 0: the setup's)."""
    every = mapping.scene["run"]["sample_every"]
    data = read_table(work / inputs.SAMPLES_FILE, len(inputs.SAMPLE_COLUMNS), mapping.start_step)
    own = data[:, 3:].copy()
    if every == 1:
        data[1:, 3:] = own[:-1]
    else:
        pairs = read_table(work / inputs.PAIRS_FILE, 7, mapping.start_step)
        if not np.array_equal(pairs[:, 0], data[1:len(pairs) + 1, 0]) or len(pairs) != len(data) - 1:
            raise RunFailed(f"{work / inputs.PAIRS_FILE}: not one row per sample after the first")
        data[1:, 3:] = 2.0 * pairs[:, 1:] - own[1:]
    return data


def read_snapshots(path: Path, n: int, start_step: int) -> tuple[np.ndarray, np.ndarray]:
    """``snapshots.dump`` (id x y vx vy, sorted by id): steps (S,) of the driven phase and values (S, n, 4)."""
    steps, rows = [], []
    with open(path) as fh:
        lines = fh.read().splitlines()
    k = 0
    while k < len(lines):
        if lines[k] != "ITEM: TIMESTEP":
            raise RunFailed(f"{path}: line {k + 1} is not a snapshot's header")
        steps.append(int(lines[k + 1]) - start_step)
        count = int(lines[k + 3])
        if count != n or not lines[k + 8].startswith("ITEM: ATOMS id x y vx vy"):
            raise RunFailed(f"{path}: snapshot at step {steps[-1]} holds {count} discs, not {n}")
        rows.append(lines[k + 9:k + 9 + n])
        k += 9 + n
    values = np.array([line.split() for block in rows for line in block], float).reshape(len(steps), n, 5)
    if not np.all(values[:, :, 0] == np.arange(1, n + 1)):
        raise RunFailed(f"{path}: snapshot rows are not discs 1..{n} in order")
    return np.array(steps, int), values[:, :, 1:]


def max_overlap_ratio(pos: np.ndarray, radius: np.ndarray, walls: np.ndarray) -> float:
    """Largest overlap / smaller radius of one snapshot over disc pairs and the three walls (inf if not finite)."""
    if not np.all(np.isfinite(pos)):
        return math.inf
    worst = 0.0
    pairs = cKDTree(pos).query_pairs(2.0 * radius.max(), output_type="ndarray")
    if len(pairs):
        i, j = pairs.T
        overlap = radius[i] + radius[j] - np.hypot(*(pos[i] - pos[j]).T)
        worst = float(np.max(overlap / np.minimum(radius[i], radius[j])))
    gaps = (pos[:, 0] - walls[0, 0], walls[1, 0] - pos[:, 0], pos[:, 1] - walls[2, 1])
    return max(worst, *(float(np.max(1.0 - g / radius)) for g in gaps))


def convert(mapping: Mapping, work: Path, recorder: Recorder) -> None:
    """LAMMPS's samples and snapshots into ``recorder``; raises :class:`RunFailed` for short outputs or a sample
    or snapshot that fails the check."""
    scene, radius = mapping.scene, mapping.radius
    run = scene["run"]
    steps, dt = run["steps"], run["dt"]
    samples = read_samples(work, mapping)
    snap_steps, snaps = read_snapshots(work / inputs.SNAPSHOTS_FILE, len(radius), mapping.start_step)
    want = np.arange(0, steps + 1, run["sample_every"])
    if len(samples) != len(want) or not np.array_equal(samples[:, 0], want):
        raise RunFailed(f"LAMMPS wrote {len(samples)} samples, not the {len(want)} of steps 0..{steps}")
    if not np.array_equal(snap_steps, np.arange(0, steps + 1, run["snapshot_every"])):
        raise RunFailed(f"LAMMPS wrote snapshots at {len(snap_steps)} steps, not every {run['snapshot_every']}")
    walls = wall_positions(mapping, samples[:, 0])
    snapshot_at = {int(s): k for k, s in enumerate(snap_steps)}
    for row, wall_pos in zip(samples, walls):
        k = int(row[0])
        if not np.all(np.isfinite(row)):
            raise RunFailed(f"non-finite kinetic energy or wall force at step {k}")
        if k in snapshot_at:
            state = snaps[snapshot_at[k]]
            ratio = max_overlap_ratio(state[:, :2], radius, wall_pos)
            if not np.all(np.isfinite(state)) or ratio > MAX_OVERLAP_RATIO:
                what = "non-finite positions or velocities" if not math.isfinite(ratio) or not np.all(
                    np.isfinite(state)) else f"overlap of {ratio:.2f} radii"
                raise RunFailed(f"{what} at step {k} (bound {MAX_OVERLAP_RATIO}); reduce run.dt or check the "
                                "stiffnesses")
        t = k * dt
        recorder.sample(k, t, phase(scene, t), wall_pos, row[3:9].reshape(3, 2), int(round(row[2] / 2.0)), row[1])
        if k in snapshot_at:
            state = snaps[snapshot_at[k]]
            recorder.snapshot(k, state[:, :2], state[:, 2:])


def run_meta(scene: dict, mapping: Mapping, seed, packing: dict, lmp: str, extra: dict | None) -> dict:
    """The engine-side fields of meta.json."""
    meta = {"engine": ENGINE, "engine_version": version(lmp), "law": LAW, "options": scene["options"],
            "integrator": dict(INTEGRATOR), "scene": scene, "seed": seed, "steps": scene["run"]["steps"],
            "dt": scene["run"]["dt"], "packing": packing_info(packing), "sampling": dict(SAMPLING),
            "lammps": {**mapping.meta(), "executable": lmp, "input": f"{WORK_DIR}/{inputs.INPUT_FILE}",
                       "environment": MPI_ENV}}
    meta.update(extra or {})
    return meta


def speed_peer(work, scene: dict, radius, pos, vel, steps: int) -> dict:
    """The benchmark's LAMMPS peer (:mod:`compare.bench.cases`): ``scene``'s model with LAMMPS's own history and
    one radius class (one atom type, three wall fixes: LAMMPS at its own speed, k_n matched at that class's radius
    only), nothing recorded, in ``work``. Returns LAMMPS's loop time of the ``run`` command (s), its processes,
    steps and atoms, and the log's tail; raises :class:`LammpsMissing`, :class:`RunFailed`."""
    lmp = executable()
    if lmp is None:
        raise LammpsMissing("LAMMPS is not installed (no lmp)")
    mapping = map_scene(with_truncated_history(scene), radius, types=1, groups=1)
    write_files(Path(work), mapping, pos, vel, steps, record=False)
    log = run_lmp(Path(work), lmp)
    m = LOOP_TIME.search(log)
    if m is None:
        raise RunFailed(f"no loop time in LAMMPS's log: {log[-500:]}")
    return {"loop_s": float(m.group(1)), "procs": int(m.group(2)), "steps": int(m.group(3)), "atoms": int(m.group(4)),
            "log_tail": log[-1500:]}


def run(scene: dict, packing: dict, out_dir, seed=None, progress=None, extra_meta: dict | None = None) -> dict:
    """Run ``scene`` from ``packing`` (radius, pos, vel and provenance) in LAMMPS into ``out_dir``; returns the
    final meta. ``progress(done, total)`` while LAMMPS runs. Raises :class:`LammpsMissing`, :class:`RunFailed`
    (the run marked failed), :class:`.mapping.Unsupported` (before anything is written)."""
    lmp = executable()
    if lmp is None:
        raise LammpsMissing("LAMMPS is not installed (no lmp): run 'make setup' or 'apt-get install lammps'")
    mapping = map_scene(scene, packing["radius"])
    out_dir = Path(out_dir)
    work = out_dir / WORK_DIR
    steps = scene["run"]["steps"]
    recorder = Recorder(out_dir, run_meta(scene, mapping, seed, packing, lmp, extra_meta), packing["radius"])
    recorder.start()
    try:
        write_files(work, mapping, packing["pos"], packing["vel"], steps)
        on_step = None if progress is None else (lambda step: progress(step - mapping.start_step, steps))
        log = run_lmp(work, lmp, on_step)
        convert(mapping, work, recorder)
        loop = LOOP_TIME.search(log)
        extra = {"lammps_loop_s": float(loop.group(1)) if loop else None}
    except BaseException as err:
        recorder.fail("interrupted (Ctrl-C or SIGTERM)" if isinstance(err, KeyboardInterrupt)
                      else f"{type(err).__name__}: {err}")
        raise
    meta = recorder.finish(steps, extra)
    for name in (inputs.SAMPLES_FILE, inputs.PAIRS_FILE, inputs.SNAPSHOTS_FILE):  # converted: series.npz holds them
        (work / name).unlink(missing_ok=True)
    return meta
