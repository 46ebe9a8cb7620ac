"""Checkpoints of a YADE run: one file, ``DIR/checkpoint.npz``, written atomically (temporary file + rename).

It holds YADE's own saved scene (``O.save``: bodies, walls, interactions with their shear state, engines, O.iter,
O.time) as bytes, the series recorded so far (:meth:`reference.outputs.Recorder.state`), the sampler's counters
and, for law ``lee1993``, the hook's per-contact shear history (:meth:`yade_scenes.lee_hook.LeeHook.state`).

A run that writes a checkpoint continues from it, exactly as a resumed run does: it reloads the scene it has just
saved (``O.load``). Reloading is not a no-op in YADE: the collider sorts its bounds afresh, which changes the
order of later potential interactions and so the order in which contact forces are summed (round-off,
2e-16 cm/s within 20 steps, 2e-9 within 1000 in a 30-disc box, measured), and ``ScGeom.shearInc`` is not saved.
Taking the same path in both cases makes a resumed run bit-identical to an uninterrupted one.
"""
from __future__ import annotations

import gzip
import os
import zlib
from pathlib import Path

import numpy as np

from reference.commandline import writer_failure
from reference.outputs import write_npz_atomic

CHECKPOINT = "checkpoint.npz"
YADE_SUFFIX = ".bin.gz"         # O.save's binary format: doubles round-trip exactly


def temporary(path: Path, suffix: str) -> Path:
    """A temporary file beside ``path`` that no other process uses."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp{suffix}")


def write(path: Path, arrays: dict) -> None:
    """``np.savez`` to ``path`` atomically: a kill during the write leaves the previous checkpoint, a failed
    write (a full disk) raises OSError and leaves it too, and no temporary file."""
    write_npz_atomic(path, arrays)


def read(path: Path) -> dict:
    """The arrays of a checkpoint file; raises ValueError when it is not one."""
    try:
        with np.load(path) as data:
            state = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as err:
        raise ValueError(f"{path}: not a readable checkpoint ({err})") from None
    if "yade_scene" not in state:
        raise ValueError(f"{path}: not a YADE checkpoint")
    return state


def load_scene_bytes(O, blob: np.ndarray, near: Path) -> None:
    """``O.load`` the scene saved in ``blob`` (uint8 bytes of an ``O.save`` file)."""
    tmp = temporary(near, YADE_SUFFIX)
    tmp.write_bytes(blob.tobytes())
    try:
        O.load(str(tmp))
    finally:
        tmp.unlink(missing_ok=True)


def save_scene_bytes(O, near: Path) -> np.ndarray:
    """``O.save`` the current scene and return the file's bytes as a uint8 array."""
    tmp = temporary(near, YADE_SUFFIX)
    try:
        O.save(str(tmp))
        blob = tmp.read_bytes()
        if not saved_whole(blob):  # O.save says nothing when it cannot write (a full disk: an empty file)
            raise writer_failure(tmp, "YADE's O.save")
        return np.frombuffer(blob, np.uint8)
    finally:
        tmp.unlink(missing_ok=True)


def saved_whole(blob: bytes) -> bool:
    """Whether ``blob`` is a whole gzip stream (an ``O.save`` file that was written to its end)."""
    try:
        return bool(blob) and bool(gzip.decompress(blob))
    except (OSError, EOFError, zlib.error):
        return False


def take(built, sampler, stepping_s: float, path: Path) -> dict:
    """Write the checkpoint of the run between two steps and continue from it (see the module docstring)."""
    state = {"yade_scene": save_scene_bytes(built.O, path), "step": np.array(built.O.iter),
             "stepping_s": np.array(stepping_s), **sampler.state()}
    if built.hook is not None:
        state.update(built.hook.state())
    write(path, state)
    restore(built, sampler, state, path)
    return state


def restore(built, sampler, state: dict, path: Path) -> None:
    """Replace YADE's scene and the Python-side state (sampler, hook) by those of ``state``."""
    load_scene_bytes(built.O, state["yade_scene"], path)
    built.engines = {e.label: e for e in built.O.engines}
    sampler.restore(state)
    if built.hook is not None:
        built.hook.restore(state)


def remove_stale(directory: Path) -> None:
    """Delete temporary files that a killed writer left beside the checkpoint."""
    for leftover in Path(directory).glob(f".{CHECKPOINT}.*.tmp*"):
        leftover.unlink(missing_ok=True)
