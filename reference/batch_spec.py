"""The spec of ``python3 -m reference batch SPEC.json``, read and checked member by member before any file is
written.

A spec is a JSON object: ``law`` (default lee1993), ``integrator`` (default gear5), ``checkpoint`` (file of the
joint checkpoint, optional) and ``members``, a non-empty list of objects with ``scene`` (preset or .toml),
``overrides`` (dotted key -> value, optional), ``seed`` (integer >= 0, the packing's when it is made),
``packing`` (file: read when it exists, else made from the scene and seed) and ``out`` (run directory).
Members run together, so they share what one vectorised step shares; no two write the same ``out``, and
members naming the same packing file must be able to share it (:func:`check_shared_packing`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from . import packing
from .engine import RUN_SHARED
from .forces import SHARED_KEYS, BatchMismatch, shared_value
from .integrators import INTEGRATORS
from .laws import LAWS
from .outputs import RunIncomplete, read_meta
from .scenes import SceneError, load_scene, scene_hash

DEFAULTS = {"law": "lee1993", "integrator": "gear5", "checkpoint": None}
# Keys of a spec and of a member, with their JSON types and how to say them.
SPEC_KEYS = {"law": (str, f"one of {', '.join(LAWS)}"), "integrator": (str, f"one of {', '.join(INTEGRATORS)}"),
             "checkpoint": (str, "a file name"), "members": (list, "a non-empty list of member objects")}
MEMBER_KEYS = {"scene": (str, "a preset name or .toml file"), "overrides": (dict, "an object of dotted scene keys"),
               "seed": (int, "an integer >= 0"), "packing": (str, "a packing file (.npz)"),
               "out": (str, "a run directory")}
REQUIRED = ("scene", "seed", "packing", "out")
# What the members of one batch share: the force field's keys and the run's sampling (reference.engine.run_batch).
BATCH_SHARED = SHARED_KEYS + tuple(("run", key) for key in RUN_SHARED)
# What settling reads of a scene (packing.settling_simulation fixes the walls; the run's length, outputs and
# schedule play no part): members sharing a packing file that is still to be made must agree on these.
SETTLING_KEYS = ("box", "particles", "gravity", "contact", "options", "packing")


@dataclass
class Entry:
    """One checked member: its resolved scene, seed, packing file (``start`` when it exists: read and
    checked), run directory and whether that already holds a complete run."""

    index: int
    scene: dict
    seed: int
    packing: Path
    out: Path
    start: dict | None
    complete: bool


def read_spec(path: Path) -> dict:
    """The spec at ``path`` with its defaults, every key of it and of its members of the right type; raises
    :class:`SceneError` naming the file and the field."""
    try:
        spec = json.loads(path.read_bytes().decode("utf-8"))
    except ValueError as err:  # JSON, UTF-8
        raise SceneError(f"{path}: not a batch spec (not JSON: {err})") from None
    if not isinstance(spec, dict):
        raise SceneError(f"{path}: not a batch spec: a JSON {type(spec).__name__}, not an object with 'members'")
    check_keys(path, "the spec", spec, SPEC_KEYS, ("members",))
    spec = {**DEFAULTS, **spec}
    for key, known in (("law", LAWS), ("integrator", INTEGRATORS)):
        if spec[key] not in known:
            raise SceneError(f"{path}: '{key}' is {spec[key]!r}: give one of {', '.join(known)}")
    if not spec["members"]:
        raise SceneError(f"{path}: 'members' is empty: give at least one member")
    for index, member in enumerate(spec["members"]):
        if not isinstance(member, dict):
            raise SceneError(f"{path}: batch member {index} is {json.dumps(member)[:40]}, not an object")
        check_keys(path, f"batch member {index}", member, MEMBER_KEYS, REQUIRED)
        if member["seed"] < 0:
            raise SceneError(f"{path}: batch member {index}: 'seed' must be an integer >= 0; got {member['seed']}")
    return spec


def check_keys(path: Path, where: str, table: dict, keys: dict, required: tuple) -> None:
    """No unknown key, every required one, each of its type (JSON true/false is no number)."""
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise SceneError(f"{path}: {where} has an unknown key '{unknown[0]}' (allowed: {', '.join(keys)})")
    missing = [key for key in required if key not in table]
    if missing:
        raise SceneError(f"{path}: {where} lacks '{missing[0]}' ({keys[missing[0]][1]})")
    for key, value in table.items():
        kind, what = keys[key]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise SceneError(f"{path}: {where}: '{key}' must be {what}; got {json.dumps(value)[:60]}")


def check_members(path: Path, spec: dict) -> list[Entry]:
    """Every member of a read spec checked, before anything is written: its scene loads, its packing file
    (when it exists) is valid and fits, its run directory holds no unreadable run, no two write the same
    ``out``, those sharing a packing agree on it, and all share what a batch shares. Raises
    :class:`SceneError` (or :class:`reference.packing.PackingError`) naming the file and the member."""
    entries, outs = [], {}
    for index, member in enumerate(spec["members"]):
        entry = checked_member(path, index, member)
        if entry.out.resolve() in outs:
            raise SceneError(f"{path}: batch members {outs[entry.out.resolve()]} and {index} both write 'out' "
                             f"{member['out']}; give each its own run directory")
        outs[entry.out.resolve()] = index
        entries.append(entry)
    check_shared_packing(path, entries)
    try:
        for key in BATCH_SHARED:
            shared_value([e.scene for e in entries if not e.complete], key)
    except BatchMismatch as err:
        raise SceneError(f"{path}: {err}; run such members in separate batches") from None
    return entries


def checked_member(path: Path, index: int, member: dict) -> Entry:
    """One member's scene, packing (read when the file exists) and run directory, checked."""
    where = f"{path}: batch member {index}"
    try:
        scene = load_scene(member["scene"], member.get("overrides", {}))
    except SceneError as err:
        raise SceneError(f"{where}: {err}") from None
    file, out = Path(member["packing"]), Path(member["out"])
    if out.exists() and not out.is_dir():
        raise SceneError(f"{where}: 'out' {out} is a file; give a directory for the run")
    start = None
    if file.exists():
        try:
            start = packing.load_packing(file, scene)
        except packing.PackingError as err:
            raise packing.PackingError(f"{where}: {err}") from None
        if scene["particles"]["radii"] == "explicit" and start.get("scene_hash") != scene_hash(scene):
            raise SceneError(f"{where}: explicit positions, but {file} was made from another scene; remove it "
                             "to have it made again")
    try:
        complete = (out / "meta.json").exists() and read_meta(out)["status"] == "complete"
    except RunIncomplete as err:
        raise SceneError(f"{where}: 'out' holds an unreadable run ({err}); remove it or choose another 'out'") \
            from None
    return Entry(index, scene, member["seed"], file, out, start, complete)


def check_shared_packing(path: Path, entries: list[Entry]) -> None:
    """Members naming one packing file that is still to be made must make the same packing: the same seed and
    the same :data:`SETTLING_KEYS` of their scenes (an existing file is checked against each scene instead)."""
    first: dict[Path, Entry] = {}
    for e in entries:
        if e.start is not None:
            continue
        other = first.setdefault(e.packing.resolve(), e)
        if other.seed != e.seed or any(other.scene[k] != e.scene[k] for k in SETTLING_KEYS):
            key = next((k for k in SETTLING_KEYS if other.scene[k] != e.scene[k]), "seed")
            raise SceneError(f"{path}: batch members {other.index} and {e.index} name the same packing {e.packing} "
                             f"but would make different ones (they differ in {key}); give each its own packing "
                             "file")
