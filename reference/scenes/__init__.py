"""Scenes: the one source of truth for what is simulated, read by both engines.

A scene is a TOML file (``presets/*.toml`` or a user file) resolved against :mod:`.schema`; a sweep is a
TOML file (``sweeps/*.toml``) naming a base scene, common overrides, a list of points and seeds.
Standard library only, so that YADE's Python can import it without anything else.
"""
from __future__ import annotations

import copy
import hashlib
import json
import tomllib
from pathlib import Path

from .schema import LENGTH_GROUPS, SCHEMA, Field, SceneError, resolve

PRESETS = Path(__file__).parent / "presets"
SWEEPS = Path(__file__).parent / "sweeps"
WALLS = ("left", "right", "bottom")  # the order of walls in every array of the run outputs
WALL_AXIS = (0, 0, 1)                 # per wall: the coordinate that its plane fixes (x, x, y)
WALL_KIND = ("side", "side", "bottom")  # per wall: its contact parameter set

__all__ = ["SceneError", "catalogue_text", "load_scene", "load_sweep", "list_presets", "list_sweeps", "apply_overrides",
           "parse_override", "scene_hash", "sweep_runs", "WALLS", "WALL_AXIS", "WALL_KIND"]


def list_presets() -> dict[str, str]:
    """Preset scene names mapped to their one-line descriptions."""
    return {p.stem: read_toml(p).get("description", "") for p in sorted(PRESETS.glob("*.toml"))}


def list_sweeps() -> dict[str, str]:
    """Sweep names mapped to their one-line descriptions."""
    return {p.stem: read_toml(p).get("description", "") for p in sorted(SWEEPS.glob("*.toml"))}


def catalogue_text(as_json: bool = False) -> str:
    """Every preset scene and sweep, one per line as ``NAME<TAB>scene|sweep<TAB>DESCRIPTION`` (presets first),
    or as a JSON list of {"name", "kind", "description"}: the one listing of both engines' ``list`` commands."""
    entries = [{"name": n, "kind": "scene", "description": d} for n, d in list_presets().items()]
    entries += [{"name": n, "kind": "sweep", "description": d} for n, d in list_sweeps().items()]
    if as_json:
        return json.dumps(entries, indent=1)
    return "\n".join(f"{e['name']}\t{e['kind']}\t{e['description']}" for e in entries)


def read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from None
    except OSError as err:
        raise SceneError(f"cannot read scene file {path}: {err.strerror}") from None


def raw_scene(name_or_path: str) -> dict:
    """The unresolved table of a preset name or of a ``.toml`` path."""
    path = Path(name_or_path)
    if path.suffix == ".toml":
        return read_toml(path)
    preset = PRESETS / f"{name_or_path}.toml"
    if not preset.exists():
        known = ", ".join(list_presets())
        raise SceneError(f"unknown scene '{name_or_path}': give a preset ({known}) or a .toml file")
    return read_toml(preset)


def load_scene(name_or_path: str, overrides: dict | None = None) -> dict:
    """Resolve a preset or scene file, after applying ``overrides`` (dotted key -> value)."""
    raw = apply_overrides(raw_scene(name_or_path), overrides or {})
    return resolve(raw)


def apply_overrides(raw: dict, overrides: dict) -> dict:
    """Return a copy of ``raw`` with each dotted key (e.g. ``contact.side.mu``) set; unknown keys are errors."""
    out = copy.deepcopy(raw)
    for dotted, value in overrides.items():
        keys = dotted.split(".")
        spec, node = SCHEMA, out
        for depth, key in enumerate(keys):
            if not isinstance(spec, dict) or key not in spec:
                raise SceneError(f"unknown key '{'.'.join(keys[:depth + 1])}' in override '{dotted}'")
            spec = spec[key]
            if depth < len(keys) - 1:
                node = node.setdefault(key, {})
        if not isinstance(spec, Field):
            raise SceneError(f"override '{dotted}' names a table; give a leaf key such as '{dotted}.{next(iter(spec))}'")
        for group in LENGTH_GROUPS:  # a length given one way replaces the same length given another way
            if keys[0] == group[0] and keys[-1] in group[1:]:
                for other in group[1:]:
                    node.pop(other, None)
        node[keys[-1]] = value
    return out


def parse_override(text: str) -> tuple[str, object]:
    """Parse ``KEY=VALUE`` from the command line; VALUE is read as TOML (numbers, lists, quoted strings),
    falling back to a bare string."""
    if "=" not in text:
        raise SceneError(f"override '{text}' must look like KEY=VALUE, e.g. contact.side.mu=3.0")
    key, value = text.split("=", 1)
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return key.strip(), parsed


def scene_hash(scene: dict) -> str:
    """SHA-256 of the resolved scene's canonical JSON: the identity of a scene in packings and runs."""
    return hashlib.sha256(json.dumps(scene, sort_keys=True).encode()).hexdigest()


def load_sweep(name_or_path: str) -> dict:
    """Read a sweep (preset name or ``.toml`` path) and check that every point resolves to a valid scene."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = SWEEPS / f"{name_or_path}.toml"
        if not path.exists():
            raise SceneError(f"unknown sweep '{name_or_path}': give one of {', '.join(list_sweeps())} or a .toml file")
    sweep = read_toml(path)
    allowed = {"name", "description", "base", "seeds", "set", "points"}
    unknown = sorted(set(sweep) - allowed)
    if unknown:
        raise SceneError(f"unknown key '{unknown[0]}' in sweep {path} (allowed: {', '.join(sorted(allowed))})")
    for key in ("base", "seeds", "points"):
        if key not in sweep:
            raise SceneError(f"sweep {path} lacks '{key}'")
    for run in sweep_runs(sweep):
        load_scene(sweep["base"], run["overrides"])
    return sweep


def sweep_runs(sweep: dict) -> list[dict]:
    """Expand a sweep into runs: one dict per (point, seed) with ``label``, ``seed`` and ``overrides``."""
    runs = []
    for point in sweep["points"]:
        overrides = {**sweep.get("set", {}), **point.get("set", {})}
        for seed in sweep["seeds"]:
            runs.append({"label": point["label"], "seed": int(seed), "overrides": overrides})
    return runs
