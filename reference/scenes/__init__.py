"""Scenes: the one source of truth for what is simulated, read by both engines.

A scene is a TOML file (``presets/*.toml`` or a user file) resolved against :mod:`.schema`; a sweep is a
TOML file (``sweeps/*.toml``) naming a base scene, common overrides, a list of points and seeds.
Standard library only, so that YADE's Python can import it without anything else.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import tomllib
from pathlib import Path

from .schema import LENGTH_GROUPS, SCHEMA, Field, SceneError, check_memory, resolve

PRESETS = Path(__file__).parent / "presets"
SWEEPS = Path(__file__).parent / "sweeps"
WALLS = ("left", "right", "bottom")  # the order of walls in every array of the run outputs
WALL_AXIS = (0, 0, 1)                 # per wall: the coordinate that its plane fixes (x, x, y)
WALL_KIND = ("side", "side", "bottom")  # per wall: its contact parameter set

__all__ = ["SceneError", "catalogue_text", "load_scene", "load_sweep", "list_presets", "list_sweeps", "apply_overrides",
           "parse_override", "point_overrides", "scene_hash", "sweep_runs", "unordered", "WALLS", "WALL_AXIS", "WALL_KIND",
           "CAP_VARIABLE", "cap_report_line", "capped", "step_cap"]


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
    """The table of a TOML file; raises :class:`SceneError` naming the file for one that cannot be read, is
    not UTF-8 (naming the byte offset) or is not valid TOML."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise SceneError(f"cannot read scene file {path}: {err.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(f"{path}: not UTF-8 text: byte 0x{data[err.start]:02x} at offset {err.start} cannot be "
                         "decoded; save the file as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from None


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


def load_scene(name_or_path: str, overrides: dict | None = None, notes: list | None = None,
               uncapped: bool = False) -> dict:
    """Resolve a preset or scene file, after applying ``overrides`` (dotted key -> value), and check that a run
    of it fits in memory (:func:`.schema.check_memory`). Errors name the scene.

    Overrides that change the run's length but give no transient or window make those the run's own
    (:func:`windows_of_run`); a line saying so is appended to ``notes`` (when given) for the caller to print.
    Then, when ``$LEE1993_MAX_STEPS`` is set, a longer run is cut to that many steps (:func:`capped`): the one
    place where both engines, and every command that launches their runs, resolve a run's length. ``uncapped``:
    the full run whatever the cap, for a caller that derives the overrides of runs from the scene (its runs are
    cut when they load those overrides; a capped length fed back as ``run.steps`` would no longer hold the
    scene's transient)."""
    raw = raw_scene(name_or_path)
    overrides = overrides or {}
    try:
        if (raw.get("run") if isinstance(raw.get("run"), dict) else {}).get("uncapped_steps") \
                or overrides.get("run.uncapped_steps"):
            raise SceneError(f"'run.uncapped_steps' is set by {CAP_VARIABLE} only; to shorten a run give "
                             f"run.steps (--steps), or set {CAP_VARIABLE}")
        implied, said = windows_of_run(raw, overrides)
        scene = capped(resolve(apply_overrides(raw, {**overrides, **implied})), None if uncapped else step_cap())
        check_memory(scene)
    except SceneError as err:
        raise SceneError(f"scene {name_or_path}: {err}") from None
    if notes is not None:
        notes += [f"scene {name_or_path}: {text}" for text in said]
    return scene


CAP_VARIABLE = "LEE1993_MAX_STEPS"  # caps every run at this many driven steps (smoke tests, the README's test)


def step_cap() -> int | None:
    """The cap on every run's steps that ``$LEE1993_MAX_STEPS`` gives, or None when it is unset or empty.
    Raises :class:`SceneError` for a value that is not a whole number >= 1."""
    text = os.environ.get(CAP_VARIABLE, "").strip()
    if not text:
        return None
    if not (text.isascii() and text.isdigit()) or int(text) < 1:
        raise SceneError(f"{CAP_VARIABLE}={text!r}: give a whole number of steps >= 1 (or unset it for full runs)")
    return int(text)


def cap_report_line() -> str | None:
    """The line a report written under ``$LEE1993_MAX_STEPS`` carries below its title (its runs are capped:
    their directories say so, :meth:`compare.execution.jobs.Job.run_dir`), or None without the cap."""
    cap = step_cap()
    return None if cap is None else (f"**Capped runs: {CAP_VARIABLE}={cap} cut every run to at most {cap} steps.** "
                                     "A smoke test of the commands, not results: run again without it.")


def capped(scene: dict, cap: int | None) -> dict:
    """``scene`` (resolved) with its run cut to ``cap`` steps when it is longer, else ``scene`` itself.

    A capped scene gives its length in steps (run.travel and run.cycles dropped), keeps its transient, window
    and schedule points as the same fractions of the run (in steps, floored: a transient of half the run stays
    half of it), in a vibrated scene the transient and window in whole drive cycles (floored; a window of none
    reaches to the end), so that every windowed observable works on a capped run that holds a cycle; keeps its
    sampling; and records the run's own length as ``run.uncapped_steps``: the run's meta.json, which records the
    scene, says so (:func:`reference.outputs.cap_line`), and so does every run directory and report made from
    it. A packing is settled alike with and without the cap (settling is not a run)."""
    from .drive import steps_per_cycle
    full = scene["run"]["steps"]
    if cap is None or full <= cap:
        return scene
    raw = copy.deepcopy(scene)
    raw["run"].update(steps=cap, travel=0.0, cycles=0.0, uncapped_steps=full)
    cycle = steps_per_cycle(scene)
    for _, steps_key, travel_key, cycles_key in (TRANSIENT, WINDOW):
        steps = raw["observables"][steps_key] * cap // full
        if cycle is not None:
            steps = math.floor(math.floor(steps / cycle) * cycle)
        raw["observables"].update({steps_key: steps, travel_key: 0.0, cycles_key: 0.0})
    if raw.get("schedule"):
        raw["schedule"].update(steps=[s * cap // full for s in raw["schedule"]["steps"]], travel=[], cycles=[])
    try:
        return resolve(raw)
    except SceneError as err:
        raise SceneError(f"{CAP_VARIABLE}={cap} cuts the {full}-step run to {cap} steps, and then {err}") from None


RUN_LENGTH, TRANSIENT, WINDOW = LENGTH_GROUPS
TRANSIENT_SHARE = 2  # a run whose length the overrides change keeps its first 1/TRANSIENT_SHARE as transient


def given(overrides: dict, group: tuple) -> list[str]:
    """The keys of ``overrides`` that give the length of :data:`LENGTH_GROUPS` ``group``."""
    return [k for k in overrides if k in {f"{group[0]}.{key}" for key in group[1:]}]


def windows_of_run(raw: dict, overrides: dict) -> tuple[dict, list[str]]:
    """The transient and window that a change of the run's length implies, as overrides, and a line for each.

    A scene's transient and window are chosen for its own run (the presets': a length of wall travel or
    cycles), so when ``overrides`` change the run's length (run.steps, run.travel or run.cycles, to another
    number of steps) without giving the transient, the transient becomes the first 1/:data:`TRANSIENT_SHARE`
    of the run (as :func:`point_overrides` makes it for shortened sweeps), and a window not given either
    reaches to the end of the run. Overrides that give them are used as they are (and refused if they do not
    fit); a scene without a transient or window keeps none."""
    if not given(overrides, RUN_LENGTH):
        return {}, []
    steps = run_steps(apply_overrides(raw, overrides))
    before = run_steps(apply_overrides(raw, {k: v for k, v in overrides.items()
                                            if k not in given(overrides, RUN_LENGTH)}))
    if steps is None or steps == before:
        return {}, []
    how = "changed" if before is None else "shortened" if steps < before else "lengthened"
    scene_obs = raw.get("observables", {}) if isinstance(raw.get("observables"), dict) else {}
    implied, said = {}, []
    share = "half" if TRANSIENT_SHARE == 2 else f"1/{TRANSIENT_SHARE} of"
    for group, value, what in ((TRANSIENT, steps // TRANSIENT_SHARE, f"{steps // TRANSIENT_SHARE} steps ({share} "
                                "the run)"), (WINDOW, 0, "to the end of the run")):
        keys = [f"{group[0]}.{k}" for k in group[1:] if scene_obs.get(k)]
        if given(overrides, group) or not keys:
            continue
        implied[f"{group[0]}.{group[1]}"] = value
        was = ", ".join(f"{k} = {scene_obs[k.split('.')[1]]:g}" for k in keys)
        name = group[1].split("_")[0]
        said.append(f"{', '.join(given(overrides, RUN_LENGTH))} {how} the run to {steps} steps, so its {name} "
                    f"is {what} instead of the scene's {was}; give {group[0]}.{name}_* to choose it")
    return implied, said


def run_steps(raw: dict) -> int | None:
    """The steps of the run of scene table ``raw``, its transient and window left out; None if it does not
    resolve (the caller's full resolution then says why)."""
    probe = copy.deepcopy(raw)
    if isinstance(probe.get("observables"), dict):
        for key in TRANSIENT[1:] + WINDOW[1:]:
            probe["observables"].pop(key, None)
    try:
        return resolve(probe)["run"]["steps"]
    except SceneError:
        return None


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
                if not isinstance(node, dict):
                    raise SceneError(f"'{'.'.join(keys[:depth + 1])}' must be a table ([{'.'.join(keys[:depth + 1])}] "
                                     f"in the scene file), not {type(node).__name__} {node!r}")
        if not isinstance(spec, Field):
            raise SceneError(f"override '{dotted}' names a table; give a leaf key such as '{dotted}.{next(iter(spec))}'")
        for group in LENGTH_GROUPS:  # a length given one way replaces the same length given another way
            if keys[0] == group[0] and keys[-1] in group[1:]:
                if group == LENGTH_GROUPS[0] and keys[-1] != "steps" and value == 0:
                    raise SceneError(f"override '{dotted}=0' gives the run no length (0 stands for 'not given'); "
                                     f"give a positive {keys[-1]} or run.steps")
                for other in group[1:]:
                    node.pop(other, None)
        node[keys[-1]] = value
    return out


def unordered(overrides: dict) -> dict:
    """``overrides`` without the keys that a later key of the same length replaces when they are applied in
    order (:func:`apply_overrides`: ``run.steps`` after ``run.travel`` replaces it), so that they mean the
    same in any order (a job keeps its overrides sorted)."""
    replaced = set()
    for group in LENGTH_GROUPS:
        keys = given(overrides, group)
        replaced.update(keys[:-1])
    return {k: v for k, v in overrides.items() if k not in replaced}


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
    """Read a sweep (preset name or ``.toml`` path), check its keys and their types (:data:`SWEEP_KEYS`,
    :func:`check_points`) and that every point resolves to a valid scene. Errors name the sweep file."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = SWEEPS / f"{name_or_path}.toml"
        if not path.exists():
            raise SceneError(f"unknown sweep '{name_or_path}': give one of {', '.join(list_sweeps())} or a .toml file")
    sweep = read_toml(path)
    unknown = sorted(set(sweep) - set(SWEEP_KEYS))
    if unknown:
        raise SceneError(f"unknown key '{unknown[0]}' in sweep {path} (allowed: {', '.join(sorted(SWEEP_KEYS))})")
    for key in ("base", "seeds", "points"):
        if key not in sweep:
            raise SceneError(f"sweep {path} lacks '{key}'")
    for key, (kind, what) in SWEEP_KEYS.items():
        if key in sweep and not isinstance(sweep[key], kind):
            raise SceneError(f"sweep {path}: '{key}' must be {what}; got {sweep[key]!r}")
    seeds = sweep["seeds"]
    if not seeds or any(isinstance(k, bool) or not isinstance(k, int) or k < 0 for k in seeds):
        raise SceneError(f"sweep {path}: 'seeds' must be a non-empty list of integers >= 0; got {seeds!r}")
    check_points(path, sweep["points"])
    for run in sweep_runs(sweep):
        try:
            load_scene(sweep["base"], run["overrides"])
        except SceneError as err:
            raise SceneError(f"sweep {path}, point '{run['label']}': {err}") from None
    return sweep


# The keys of a sweep file: their types and how to say them.
SWEEP_KEYS = {"name": (str, "a string"), "description": (str, "a string"), "base": (str, "a preset or .toml scene"),
              "seeds": (list, "a list of integers >= 0"), "set": (dict, "a table of dotted scene keys"),
              "points": (list, "an array of tables ([[points]], each with a label and a set)")}


def check_points(path: Path, points: list) -> None:
    """Each point of a sweep is a table holding a unique string ``label`` and optionally a ``set`` table."""
    if not points:
        raise SceneError(f"sweep {path}: 'points' is empty; give at least one [[points]] table")
    labels = set()
    for k, point in enumerate(points):
        if not isinstance(point, dict):
            raise SceneError(f"sweep {path}: points[{k}] must be a table ([[points]]); got {point!r}")
        unknown = sorted(set(point) - {"label", "set"})
        if unknown:
            raise SceneError(f"sweep {path}: unknown key '{unknown[0]}' in points[{k}] (allowed: label, set)")
        if not isinstance(point.get("label"), str) or not point["label"]:
            raise SceneError(f"sweep {path}: points[{k}] needs a non-empty string 'label'; got "
                             f"{point.get('label')!r}")
        if point["label"] in labels:
            raise SceneError(f"sweep {path}: points[{k}] repeats the label {point['label']!r}; labels must differ")
        labels.add(point["label"])
        if not isinstance(point.get("set", {}), dict):
            raise SceneError(f"sweep {path}: points[{k}].set must be a table of dotted scene keys; got "
                             f"{point['set']!r}")


def point_overrides(sweep: dict, point: int, steps: int = 0) -> dict:
    """The overrides of one point of a sweep: the sweep's ``set``, then the point's ``set``, then, when ``steps``
    > 0 (a shortened run, e.g. a smoke test), ``run.steps`` with the transient set to its first half (the
    sweep's transient, in wall travel, would not fit a shortened run). Raises IndexError for a point the sweep
    does not have."""
    overrides = {**sweep.get("set", {}), **sweep["points"][point].get("set", {})}
    if steps > 0:
        overrides.update({"run.steps": steps, "observables.transient_steps": steps // TRANSIENT_SHARE})
    return unordered(overrides)


def sweep_runs(sweep: dict, steps: int = 0) -> list[dict]:
    """Expand a sweep into runs, points outer and seeds inner: one dict per (point, seed) with ``point`` (its
    index), ``label``, ``seed`` and ``overrides`` (:func:`point_overrides`)."""
    return [{"point": k, "label": point["label"], "seed": int(seed), "overrides": point_overrides(sweep, k, steps)}
            for k, point in enumerate(sweep["points"]) for seed in sweep["seeds"]]
