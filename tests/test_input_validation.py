"""Every input file is checked by structure and content before use, one validation layer per format: packing
files, meta.json, series.npz, scene files, sweep files, yade-batch tables and batch specs.

(a) A table of malformed instances of each format, each given to the commands that read it as a subprocess
in a fresh working directory: exit 2, one ``error:`` line (the last line of stderr) naming the file and the
field, no traceback, nothing new on disk. yade-batch is never reached: the batch commands run with a PATH
that holds neither it nor ``unshare``, so an unchecked table ends at the sandbox check, whose line names no
column. (b) Property-based tests feed random malformed instances of every format to the validation layer in
this process: it raises the project's bad-input error and nothing else.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from reference import packing
from reference.outputs import RunIncomplete, load_run, read_meta, select_snapshots
from reference.scenes import SceneError, load_scene, load_sweep
from tests.support.cli import PYTHON, environment
from tests.support.files import paths_under

SMALL = {"box.n": 30, "box.width": 1.5, "run.sample_every": 20, "run.snapshot_every": 100,
         "observables.transient_steps": 0}
SETS = " ".join(f"--set {key}={value}" for key, value in SMALL.items())
ENV = environment()
NO_BATCH_ENV = dict(ENV, PATH="/nonexistent")  # neither yade-batch nor unshare on it
PROPERTY = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """A packing of the small asym-shear box (seed 2), a complete 200-step run from it, a sweep of that box and
    the first label of sweep-mu-pw."""
    d = tmp_path_factory.mktemp("inputs")
    packing.save_packing(d / "p.npz", packing.make_packing(load_scene("asym-shear", SMALL), 2))
    done = subprocess.run([PYTHON, "-m", "reference", "run", "asym-shear", *SETS.split(), "--steps", "200",
                           "--packing", str(d / "p.npz"), "--out", str(d / "run"), "--quiet"],
                          cwd=d, env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return d


def toml_value(v) -> str:
    """A TOML literal of a scalar or list (strings as JSON strings, which TOML reads alike)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return json.dumps(v) if isinstance(v, str) else repr(v)


def toml_text(table: dict, prefix: str = "") -> str:
    """A TOML document of nested tables: scalars and lists, then sub-tables, then arrays of tables."""
    lines = [f'"{k}" = {toml_value(v)}' for k, v in table.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))]
    for k, v in table.items():
        if isinstance(v, dict):
            lines += [f"[{prefix}{k}]", toml_text(v, f"{prefix}{k}.")]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                lines += [f"[[{prefix}{k}]]", toml_text(x, f"{prefix}{k}.")]
    return "\n".join(lines)


# -- (a) the table ------------------------------------------------------------------------------------------
def packing_arrays(inputs: Path) -> dict:
    with np.load(inputs / "p.npz") as data:
        return {k: data[k] for k in data.files}


def changed(a: dict, **arrays) -> dict:
    """The packing's arrays with some replaced (None: removed)."""
    out = {**a, **arrays}
    return {k: v for k, v in out.items() if v is not None}


def with_element(array: np.ndarray, index, value) -> np.ndarray:
    out = array.copy()
    out[index] = value
    return out


PACKINGS = {  # name -> the arrays of a malformed packing file, from the good one's
    "pos-n-by-3": lambda a: changed(a, pos=np.column_stack((a["pos"], np.zeros(len(a["pos"]))))),
    "pos-1d": lambda a: changed(a, pos=a["pos"].ravel()),
    "radius-n-by-1": lambda a: changed(a, radius=a["radius"][:, None]),
    "vel-n-by-3": lambda a: changed(a, vel=np.zeros((len(a["vel"]), 3))),
    "info-list": lambda a: changed(a, info=np.array("[]")),
    "info-missing": lambda a: changed(a, info=None),
    "info-seed-text": lambda a: changed(a, info=np.array(json.dumps({**json.loads(str(a["info"])), "seed": "x"}))),
    "pos-nan": lambda a: changed(a, pos=with_element(a["pos"], (3, 0), np.nan)),
    "vel-inf": lambda a: changed(a, vel=with_element(a["vel"], (0, 1), np.inf)),
    "pos-integers": lambda a: changed(a, pos=np.round(a["pos"]).astype(np.int64)),
    "radius-complex": lambda a: changed(a, radius=a["radius"].astype(complex)),
    "radius-zero": lambda a: changed(a, radius=with_element(a["radius"], 0, 0.0)),
    "below-floor": lambda a: changed(a, pos=a["pos"] - [0.0, 100.0]),
    "beyond-right-wall": lambda a: changed(a, pos=a["pos"] + [100.0, 0.0]),
    "overlapping": lambda a: changed(a, pos=with_element(a["pos"], 1, a["pos"][0])),
    "disc-count": lambda a: changed(a, radius=a["radius"][:-1], pos=a["pos"][:-1], vel=a["vel"][:-1]),
}
PACKING_WORDS = {"pos-n-by-3": "'pos'", "pos-1d": "'pos'", "radius-n-by-1": "'radius'", "vel-n-by-3": "'vel'",
                 "info-list": "'info'", "info-missing": "'info'", "info-seed-text": "'seed'", "pos-nan": "'pos'",
                 "vel-inf": "'vel'", "pos-integers": "'pos'", "radius-complex": "'radius'",
                 "radius-zero": "'radius'", "below-floor": "floor", "beyond-right-wall": "right wall",
                 "overlapping": "overlap", "disc-count": "box.n"}


def write_packing(name):
    def setup(inputs: Path, d: Path) -> None:
        np.savez(d / "bad.npz", **PACKINGS[name](packing_arrays(inputs)))
    return setup


def meta_of(inputs: Path) -> dict:
    return json.loads((inputs / "run" / "meta.json").read_text())


def without(meta: dict, key: str) -> dict:
    return {k: v for k, v in meta.items() if k != key}


METAS = {  # name -> the text of a malformed meta.json, from the complete run's (status: complete or running)
    "list": lambda m: "[]",
    "empty-object": lambda m: "{}",
    "no-law": lambda m: json.dumps(without(m, "law")),
    "no-scene": lambda m: json.dumps(without(m, "scene")),
    "scene-number": lambda m: json.dumps({**m, "scene": 3}),
    "scene-unresolved": lambda m: json.dumps({**m, "scene": {"box": {"n": "many"}}}),
    "steps-text": lambda m: json.dumps({**m, "steps": "200"}),
    "status-unknown": lambda m: json.dumps({**m, "status": "done"}),
    "running-no-law": lambda m: json.dumps({**without(m, "law"), "status": "running"}),
    "running-no-scene": lambda m: json.dumps({**without(m, "scene"), "status": "running"}),
    "running-no-packing": lambda m: json.dumps({**without(m, "packing"), "status": "running"}),
    "running-integrator-text": lambda m: json.dumps({**m, "integrator": "gear5", "status": "running"}),
}
META_WORDS = {"list": "object", "empty-object": "'status'", "no-law": "'law'", "no-scene": "'scene'",
              "scene-number": "'scene'", "scene-unresolved": "'scene'",
              "steps-text": "'steps'", "status-unknown": "'status'", "running-no-law": "'law'",
              "running-no-scene": "'scene'", "running-no-packing": "'packing'",
              "running-integrator-text": "'integrator'"}


def write_meta(name):
    def setup(inputs: Path, d: Path) -> None:
        shutil.copytree(inputs / "run", d / "run")
        (d / "run" / "meta.json").write_text(METAS[name](meta_of(inputs)))
    return setup


def read_series(inputs: Path) -> dict:
    with np.load(inputs / "run" / "series.npz") as data:
        return {k: data[k] for k in data.files}


SAMPLED = ("t", "step", "phase", "wall_pos", "wall_force", "coordination", "n_contacts", "kinetic_energy")
SERIES = {  # name -> the arrays of a malformed series.npz (with a valid CRC), from the complete run's
    "snapshots-1d": lambda s: {**s, "snap_pos": s["snap_pos"].ravel()},
    "no-samples": lambda s: {**s, **{k: s[k][:0] for k in SAMPLED}},
    "no-snapshots": lambda s: select_snapshots(s, slice(0, 0)),  # and no contacts of theirs
    "t-shorter": lambda s: {**s, "t": s["t"][:-1]},
    "wall-pos-2d": lambda s: {**s, "wall_pos": s["wall_pos"][:, 0, :]},
    "t-complex": lambda s: {**s, "t": s["t"].astype(complex)},
    "t-text": lambda s: {**s, "t": s["t"].astype(str)},
    "radius-other-n": lambda s: {**s, "radius": s["radius"][:-1]},
    "no-radius": lambda s: {k: v for k, v in s.items() if k != "radius"},
    "contacts-partial": lambda s: {k: v for k, v in s.items() if k != "contact_fs"},
    "contact-offsets-short": lambda s: {**s, "contact_offsets": s["contact_offsets"][:-1]},
}
SERIES_WORDS = {"snapshots-1d": "'snap_pos'", "no-samples": "samples", "no-snapshots": "snapshots",
                "t-shorter": "T =", "wall-pos-2d": "'wall_pos'", "t-complex": "'t'", "t-text": "'t'",
                "radius-other-n": "N =", "no-radius": "radius", "contacts-partial": "contact_fs",
                "contact-offsets-short": "'contact_offsets'"}


def write_series(name):
    def setup(inputs: Path, d: Path) -> None:
        shutil.copytree(inputs / "run", d / "run")
        (d / "run" / "series.npz").unlink()
        np.savez_compressed(d / "run" / "series.npz", **SERIES[name](read_series(inputs)))
    return setup


def explicit_scene_bytes(nan_at: int | None = None, below_floor_at: int | None = None) -> bytes:
    """An explicit start of the small box used as given (30 discs of radius 0.08 cm on a 0.2 cm grid) with a
    NaN coordinate, or a disc below the floor."""
    pos = [[0.1 + 0.2 * (k % 7), 0.1 + 0.2 * (k // 7)] for k in range(30)]
    if nan_at is not None:
        pos[nan_at][1] = math.nan
    if below_floor_at is not None:
        pos[below_floor_at][1] = -1.0
    return (f'[particles]\nradii = "explicit"\npos = {toml_value(pos)}\nradius = {[0.08] * 30}\n'
            '[packing]\nas_given = "the start of a validation test"\n').encode()


SCENES = {  # name -> the bytes of a malformed scene file
    "box-scalar": b"box = 3\n",
    "box-array-of-tables": b"[[box]]\nn = 30\n",
    "not-utf8": b'name = "caf\xe9"\n',
    "velocity-nan": b'[walls.left]\nmotion = "velocity"\nvelocity = [nan, 0.0]\n',
    "velocity-three": b'[walls.left]\nmotion = "velocity"\nvelocity = [0.0, 1.0, 2.0]\n',
    "explicit-nan": explicit_scene_bytes(nan_at=3),
    "explicit-below-floor": explicit_scene_bytes(below_floor_at=3),
}
SCENE_WORDS = {"box-scalar": "'box'", "box-array-of-tables": "'box'", "not-utf8": "offset 11",
               "velocity-nan": "walls.left.velocity", "velocity-three": "walls.left.velocity",
               "explicit-nan": "particles.pos", "explicit-below-floor": "particles.pos"}


def write_bytes(name: str, data: bytes):
    def setup(inputs: Path, d: Path) -> None:
        (d / name).write_bytes(data)
    return setup


SWEEP = {"name": '"t"', "base": '"asym-shear"', "seeds": "[1]",
         "set": "{ " + ", ".join(f'"{k}" = {v}' for k, v in SMALL.items()) + " }"}
POINT = 'label = "a"\nset = { "contact.side.mu" = 3.0 }\n'
SWEEPS = {  # name -> (top-level keys replaced, text of the points)
    "seeds-text": ({"seeds": '"ab"'}, "[[points]]\n" + POINT),
    "seeds-negative": ({"seeds": "[-1]"}, "[[points]]\n" + POINT),
    "seeds-float": ({"seeds": "[1.5]"}, "[[points]]\n" + POINT),
    "points-number": ({"points": "3"}, ""),
    "point-no-label": ({}, '[[points]]\nset = { "contact.side.mu" = 3.0 }\n'),
    "point-set-number": ({}, '[[points]]\nlabel = "a"\nset = 3\n'),
    "set-number": ({"set": "3"}, "[[points]]\n" + POINT),
    "base-number": ({"base": "3"}, "[[points]]\n" + POINT),
    "labels-repeat": ({}, "[[points]]\n" + POINT + "[[points]]\n" + POINT),
}
SWEEP_WORDS = {"seeds-text": "'seeds'", "seeds-negative": "'seeds'", "seeds-float": "'seeds'",
               "points-number": "'points'", "point-no-label": "'label'", "point-set-number": "set",
               "set-number": "'set'", "base-number": "'base'", "labels-repeat": "label"}


def sweep_bytes(name: str) -> bytes:
    top, points = SWEEPS[name]
    keys = {**SWEEP, **top}
    return ("".join(f"{k} = {v}\n" for k, v in keys.items()) + points).encode()


HEADER = "description sweep point label seed law steps out"
TABLES = {  # name -> job lines of a malformed table ({label}: the first label of sweep-mu-pw)
    "point-negative": ["j0 'sweep-mu-pw' -1 '{label}' 1 'hertz-mindlin' 20 'runs/j0'"],
    "point-beyond": ["j0 'sweep-mu-pw' 99 '{label}' 1 'hertz-mindlin' 20 'runs/j0'"],
    "point-text": ["j0 'sweep-mu-pw' '0' '{label}' 1 'hertz-mindlin' 20 'runs/j0'"],
    "seed-text": ["j0 'sweep-mu-pw' 0 '{label}' 'x' 'hertz-mindlin' 20 'runs/j0'"],
    "law-unknown": ["j0 'sweep-mu-pw' 0 '{label}' 1 'hooke' 20 'runs/j0'"],
    "steps-negative": ["j0 'sweep-mu-pw' 0 '{label}' 1 'hertz-mindlin' -20 'runs/j0'"],
    "label-other": ["j0 'sweep-mu-pw' 0 'other' 1 'hertz-mindlin' 20 'runs/j0'"],
    "sweep-unknown": ["j0 'nosuch' 0 '{label}' 1 'hertz-mindlin' 20 'runs/j0'"],
    "description-slash": ["j/0 'sweep-mu-pw' 0 '{label}' 1 'hertz-mindlin' 20 'runs/j0'"],
    "out-twice": ["j0 'sweep-mu-pw' 0 '{label}' 1 'hertz-mindlin' 20 'runs/j0'",
                  "j1 'sweep-mu-pw' 0 '{label}' 2 'hertz-mindlin' 20 'runs/j0'"],
}
TABLE_WORDS = {"point-negative": "'point'", "point-beyond": "'point'", "point-text": "'point'",
               "seed-text": "'seed'", "law-unknown": "'law'", "steps-negative": "'steps'", "label-other": "'label'",
               "sweep-unknown": "'sweep'", "description-slash": "'description'", "out-twice": "'out'"}


def write_table(name: str):
    def setup(inputs: Path, d: Path) -> None:
        label = load_sweep("sweep-mu-pw")["points"][0]["label"]
        (d / "bad.table").write_text("\n".join([HEADER] + [line.format(label=label) for line in TABLES[name]]) + "\n")
    return setup


def member(k: int, **changes) -> dict:
    """A valid batch member of the small box, 20 steps; its packing and run directory relative to the cwd."""
    return {"scene": "asym-shear", "overrides": {**SMALL, "run.steps": 20}, "seed": k, "packing": f"pk/{k}.npz",
            "out": f"runs/{k}", **changes}


SPECS = {  # name -> a malformed batch spec ({nan}: a packing file with a NaN position)
    "list": [],
    "members-object": {"members": {}},
    "members-empty": {"members": []},
    "member-text": {"members": ["asym-shear"]},
    "seed-text": {"members": [member(1, seed="1")]},
    "seed-negative": {"members": [member(1, seed=-1)]},
    "seed-true": {"members": [member(1, seed=True)]},
    "overrides-list": {"members": [member(1, overrides=["box.n=30"])]},
    "law-unknown": {"law": "hooke", "members": [member(1)]},
    "integrator-unknown": {"integrator": "rk4", "members": [member(1)]},
    "key-unknown": {"members": [{**member(1), "overides": {}}]},
    "out-twice": {"members": [member(1), member(2, out="runs/1")]},
    "out-twice-resolved": {"members": [member(1), member(2, out="runs/../runs/1")]},
    "packing-shared-other-seed": {"members": [member(1), member(2, packing="pk/1.npz")]},
    "packing-shared-other-scene": {"members": [member(1), member(2, packing="pk/1.npz",
                                                                 overrides={**SMALL, "run.steps": 20,
                                                                            "contact.particle.mu": 0.5})]},
    "second-scene-bad": {"members": [member(1), member(2, overrides={**SMALL, "box.n": -1})]},
    "second-packing-nan": {"members": [member(1), member(2, packing="{nan}")]},
    "steps-differ": {"members": [member(1), member(2, overrides={**SMALL, "run.steps": 40})]},
}
SPEC_WORDS = {"list": "object", "members-object": "'members'", "members-empty": "'members'",
              "member-text": "member 0", "seed-text": "'seed'", "seed-negative": "'seed'", "seed-true": "'seed'",
              "overrides-list": "'overrides'", "law-unknown": "'law'", "integrator-unknown": "'integrator'",
              "key-unknown": "'overides'", "out-twice": "'out'", "out-twice-resolved": "'out'",
              "packing-shared-other-seed": "same packing", "packing-shared-other-scene": "contact",
              "second-scene-bad": "box.n", "second-packing-nan": "'pos'", "steps-differ": "run.steps"}


def write_spec(name: str):
    def setup(inputs: Path, d: Path) -> None:
        np.savez(d / "nan.npz", **PACKINGS["pos-nan"](packing_arrays(inputs)))
        (d / "spec.json").write_text(json.dumps(SPECS[name]).replace("{nan}", str(d / "nan.npz")))
    return setup


RUN = f"reference run asym-shear {SETS} --steps 20 --packing {{d}}/bad.npz --out r"
YADE_RUN = f"yade_scenes run asym-shear {SETS} --steps 20 --packing {{d}}/bad.npz --out r"
# (id, setup, argv with {d} for the case's input directory, words the error line must hold)
CASES = [(f"packing-{n}-reference", write_packing(n), RUN, ("bad.npz", PACKING_WORDS[n])) for n in PACKINGS]
CASES += [(f"packing-{n}-yade", write_packing(n), YADE_RUN, ("bad.npz", PACKING_WORDS[n]))
          for n in ("pos-n-by-3", "radius-n-by-1", "vel-n-by-3", "info-list", "pos-nan", "below-floor")]
CASES += [(f"meta-{n}-{cmd.split()[1]}", write_meta(n), cmd, ("meta.json", META_WORDS[n]))
          for n in METAS if not n.startswith("running") and n != "no-packing"
          for cmd in ("compare summary {d}/run", "compare export {d}/run --out vtk", "compare movie {d}/run --out m.gif")]
CASES += [(f"meta-{n}-{cmd.split()[0]}", write_meta(n), cmd, ("meta.json", META_WORDS[n]))
          for n in ("list", "running-no-law", "running-no-scene", "running-no-packing", "running-integrator-text")
          for cmd in ("reference run --resume {d}/run", "yade_scenes run --resume {d}/run")]
CASES += [(f"series-{n}-{cmd.split()[1]}", write_series(n), cmd, ("series.npz", SERIES_WORDS[n]))
          for n in SERIES
          for cmd in ("compare summary {d}/run", "compare export {d}/run --out vtk", "compare movie {d}/run --out m.gif")]
CASES += [(f"scene-{n}-{cmd.split()[0]}", write_bytes("bad.toml", SCENES[n]), cmd, ("bad.toml", SCENE_WORDS[n]))
          for n in SCENES
          for cmd in (f"reference pack {{d}}/bad.toml {SETS} --out p.npz", f"yade_scenes run {{d}}/bad.toml {SETS} "
                      "--steps 20 --out r")]
CASES += [(f"scene-{name}-{cmd.split()[0]}", None, cmd + " " + sets, ("asym-shear", word))
          for name, sets, word in (("velocity-nan-set", "--set walls.left.velocity=[nan,0]", "walls.left.velocity"),
                                   ("disc-count-huge", "--set box.n=1000000000", "GiB"))
          for cmd in ("reference pack asym-shear --out p.npz", "yade_scenes run asym-shear --out r")]
CASES += [(f"sweep-{n}-{cmd.split()[1]}", write_bytes("bad.toml", sweep_bytes(n)), cmd, ("bad.toml", SWEEP_WORDS[n]))
          for n in SWEEPS
          for cmd in ("yade_scenes batch-table {d}/bad.toml --out t.table",
                      "compare sweep {d}/bad.toml --engine reference --steps 20 --out sw")]
CASES += [(f"batch-table-{name}", None, f"yade_scenes batch-table sweep-mu-pw {option} --out t.table",
           tuple(option.split()))
          for name, option in (("points-negative", "--points -1"), ("points-beyond", "--points 99"),
                               ("seeds-absent", "--seeds 77"), ("steps-negative", "--steps -5"))]
CASES += [(f"table-{n}", write_table(n), "yade_scenes batch {d}/bad.table", ("bad.table", TABLE_WORDS[n]))
          for n in TABLES]
CASES += [(f"spec-{n}", write_spec(n), "reference batch {d}/spec.json", ("spec.json", SPEC_WORDS[n])) for n in SPECS]


@pytest.mark.parametrize("setup, argv, words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_malformed_input_is_one_line_exit_2_and_leaves_nothing(inputs, tmp_path, setup, argv, words):
    d, cwd = tmp_path / "in", tmp_path / "cwd"
    d.mkdir()
    cwd.mkdir()
    if setup is not None:
        setup(inputs, d)
    before = paths_under(tmp_path)
    env = NO_BATCH_ENV if argv.startswith("yade_scenes batch ") else ENV
    result = subprocess.run([PYTHON, "-m", *argv.format(d=d).split()], cwd=cwd, env=env, capture_output=True,
                            text=True, timeout=300)
    lines = result.stderr.strip().splitlines()
    errors = [line for line in lines if line.startswith("error: ")]
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr and errors == lines[-1:], result.stderr
    assert all(word in errors[0] for word in words), errors[0]
    assert paths_under(tmp_path) == before


# -- (b) properties -----------------------------------------------------------------------------------------
DTYPES = st.sampled_from([np.int64, np.int8, np.bool_, np.complex128, np.float64, np.float32, "U3"])
SHAPES = st.lists(st.integers(0, 4), min_size=0, max_size=3).map(tuple)


def valid_layout(key: str, array: np.ndarray, n: int) -> bool:
    want = (n,) if key == "radius" else (n, 2)
    return array.shape == want and array.dtype.kind == "f" and bool(np.all(np.isfinite(array)))


@PROPERTY
@given(key=st.sampled_from(["radius", "pos", "vel"]), shape=SHAPES, dtype=DTYPES,
       poison=st.sampled_from([np.nan, np.inf, -np.inf, 1.0]))
def test_random_packing_arrays_are_refused_as_bad_input(inputs, tmp_path, key, shape, dtype, poison):
    """A packing file with one array of a random shape and dtype (or poisoned by NaN/inf) is refused with a
    PackingError by load_packing, whether or not a scene is given."""
    a = packing_arrays(inputs)
    n = len(a["radius"])
    shape = shape if shape else (n,) if key == "radius" else (n, 2)
    array = np.full(shape, 0.5, dtype if dtype != "U3" else np.float64).astype(dtype)
    if array.size and dtype in (np.float64, np.float32):
        array.flat[0] = poison
    assume(not valid_layout(key, array, n))
    np.savez(tmp_path / "bad.npz", **{**a, key: array})
    for scene in (None, load_scene("asym-shear", SMALL)):
        with pytest.raises(packing.PackingError):
            packing.load_packing(tmp_path / "bad.npz", scene)


@PROPERTY
@given(dy=st.floats(-50, 50), dx=st.floats(-50, 50), which=st.integers(0, 29))
def test_packings_moved_out_of_the_box_are_refused(inputs, tmp_path, dy, dx, which):
    """A disc moved out of the box (beyond a wall or below the floor by more than half its radius) is refused."""
    a = packing_arrays(inputs)
    pos = a["pos"].copy()
    pos[which] += [dx, dy]
    x, y, r = pos[which, 0], pos[which, 1], a["radius"][which]
    assume(x < 0.5 * r or x > 1.5 - 0.5 * r or y < 0.5 * r)
    np.savez(tmp_path / "bad.npz", **{**a, "pos": pos})
    with pytest.raises(packing.PackingError):
        packing.load_packing(tmp_path / "bad.npz", load_scene("asym-shear", SMALL))


JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
                    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner,
                                                                                max_size=3), max_leaves=8)
META_TYPES = {"engine": str, "law": str, "options": dict, "integrator": dict, "scene": dict, "steps": int,
              "packing": dict, "status": str, "wall_clock_s": (int, float)}


@PROPERTY
@given(data=st.data(), status=st.sampled_from(["complete", "running", "failed"]))
def test_random_meta_json_is_refused_as_bad_input(inputs, tmp_path, data, status):
    """meta.json as a random JSON value, or the run's own with a required field removed or of another type:
    read_meta raises RunIncomplete (and so do load_run and the resume of either engine)."""
    meta = {**meta_of(inputs), "status": status}
    how = data.draw(st.sampled_from(["whole", "drop", "retype"]))
    key = data.draw(st.sampled_from(sorted(META_TYPES)))
    if how == "whole":
        bad = data.draw(JSON.filter(lambda v: not isinstance(v, dict) or "status" not in v))
    elif how == "drop":
        assume(key != "wall_clock_s" or status == "complete")  # written when the run ends
        assume(key != "packing" or status != "complete")  # a run to resume needs it, readers of results do not
        bad = without(meta, key)
    else:
        value = data.draw(JSON)
        assume(not isinstance(value, META_TYPES[key]) or isinstance(value, bool))
        bad = {**meta, key: value}
    (tmp_path / "run").mkdir(exist_ok=True)
    (tmp_path / "run" / "meta.json").write_text(json.dumps(bad))
    with pytest.raises(RunIncomplete):
        read_meta(tmp_path / "run")


@PROPERTY
@given(key=st.sampled_from(["t", "phase", "wall_pos", "n_contacts", "snap_step", "snap_pos", "snap_vel", "radius"]),
       shape=SHAPES, dtype=DTYPES)
def test_random_series_are_refused_as_bad_input(inputs, tmp_path, key, shape, dtype):
    """series.npz (valid CRC) with one array of a random shape or dtype: load_run raises RunIncomplete."""
    series = read_series(inputs)
    good = series[key]
    array = np.zeros(shape, dtype)
    assume(array.shape != good.shape or array.dtype.kind not in "iuf")
    shutil.copytree(inputs / "run", tmp_path / "run", dirs_exist_ok=True)
    np.savez_compressed(tmp_path / "run" / "series.npz", **{**series, key: array})
    with pytest.raises(RunIncomplete):
        load_run(tmp_path / "run")


SCALARS = (st.integers(-3, 10**12) | st.floats() | st.booleans() | st.text(max_size=4)
           | st.lists(st.floats(), max_size=4))
TABLES_OF_SCENE = ["box", "particles", "contact", "contact.side", "walls", "walls.left", "walls.bottom", "run",
                   "options", "packing", "observables"]
VECTORS = ["walls.left.velocity", "walls.right.velocity", "walls.bottom.amplitude"]


def nested(table: dict, dotted: str, value) -> dict:
    keys = dotted.split(".")
    node = table
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    node[keys[-1]] = value
    return table


@PROPERTY
@given(data=st.data())
def test_random_scene_files_are_refused_as_bad_input(tmp_path, data):
    """A scene file in which a table is a scalar, a list or an array of tables, or a vector is of the wrong
    length or not finite, read with and without --set overrides of the small box: SceneError."""
    how = data.draw(st.sampled_from(["table", "vector"]))
    if how == "table":
        value = data.draw(SCALARS | st.lists(st.dictionaries(st.sampled_from(["n", "mu"]), st.integers(1, 5),
                                                             min_size=1), min_size=1, max_size=2))
        raw = nested({}, data.draw(st.sampled_from(TABLES_OF_SCENE)), value)
    else:
        vector = data.draw(st.lists(st.floats(), max_size=4).filter(
            lambda v: len(v) != 2 or not all(map(math.isfinite, v))))
        raw = nested({}, data.draw(st.sampled_from(VECTORS)), vector)
    (tmp_path / "bad.toml").write_text(toml_text(raw) + "\n")
    for overrides in ({}, SMALL):
        with pytest.raises(SceneError):
            load_scene(str(tmp_path / "bad.toml"), overrides)


@PROPERTY
@given(data=st.binary(min_size=1, max_size=20).filter(lambda b: not is_utf8(b)))
def test_scene_files_that_are_not_utf8_are_refused_naming_the_offset(tmp_path, data):
    (tmp_path / "bad.toml").write_bytes(b'name = "' + data + b'"\n')
    with pytest.raises(SceneError, match="offset"):
        load_scene(str(tmp_path / "bad.toml"))


def is_utf8(b: bytes) -> bool:
    try:
        b.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


SWEEP_TYPES = {"seeds": list, "points": list, "set": dict, "base": str}


@PROPERTY
@given(data=st.data())
def test_random_sweep_files_are_refused_as_bad_input(tmp_path, data):
    """A sweep file with a key of a random wrong type, random seeds, or a point of a random structure:
    load_sweep raises SceneError."""
    sweep = {"name": "t", "base": "asym-shear", "seeds": [1], "set": dict(SMALL),
             "points": [{"label": "a", "set": {"contact.side.mu": 3.0}}]}
    how = data.draw(st.sampled_from(["retype", "seeds", "point"]))
    if how == "retype":
        key = data.draw(st.sampled_from(sorted(SWEEP_TYPES)))
        value = data.draw(SCALARS)
        assume(not isinstance(value, SWEEP_TYPES[key]))
        sweep[key] = value
    elif how == "seeds":
        sweep["seeds"] = data.draw(st.lists(st.integers(-5, 5) | st.floats() | st.text(max_size=2) | st.booleans(),
                                            max_size=3).filter(lambda s: not s or any(
                                                isinstance(k, (bool, float, str)) or k < 0 for k in s)))
    else:
        point = data.draw(st.dictionaries(st.sampled_from(["label", "set", "lable"]), SCALARS, max_size=3))
        assume(not (isinstance(point.get("label"), str) and point["label"] and set(point) <= {"label", "set"}
                    and isinstance(point.get("set", {}), dict)))
        sweep["points"] = [point]
    (tmp_path / "bad.toml").write_text(toml_text(sweep) + "\n")
    with pytest.raises(SceneError):
        load_sweep(str(tmp_path / "bad.toml"))


CELLS = {"point": st.integers(-5, -1) | st.integers(40, 99) | st.text(max_size=2) | st.floats() | st.booleans(),
         "seed": st.integers(-5, -1) | st.text(max_size=2) | st.floats() | st.booleans(),
         "law": st.text(max_size=6).filter(lambda t: t not in ("hertz-mindlin", "lee1993")),
         "steps": st.integers(-9, -1) | st.text(max_size=2) | st.floats()}


@PROPERTY
@given(data=st.data())
def test_random_table_cells_are_refused_before_yade_batch_starts(tmp_path, capsys, data):
    """A table line with one random cell of the wrong type or range: ``yade_scenes batch`` refuses it with a
    line naming the table line and the column (yade-batch and unshare are off PATH, so nothing could start)."""
    from yade_scenes.__main__ import main as yade_main
    column = data.draw(st.sampled_from(sorted(CELLS)))
    value = data.draw(CELLS[column])
    row = {"description": "j0", "sweep": "sweep-mu-pw", "point": 0,
           "label": load_sweep("sweep-mu-pw")["points"][0]["label"], "seed": 1, "law": "hertz-mindlin",
           "steps": 20, "out": "runs/j0", column: value}
    cells = [row["description"]] + [repr(row[c]) for c in HEADER.split()[1:]]
    (tmp_path / "bad.table").write_text(HEADER + "\n" + " ".join(cells) + "\n")
    # a text cell with a blank would be two cells, one with '#' a comment
    assume(len(cells) == len(" ".join(cells).split()) and "#" not in " ".join(cells))
    path = os.environ["PATH"]
    os.environ["PATH"] = "/nonexistent"
    try:
        code = yade_main(["batch", str(tmp_path / "bad.table"), "--log-dir", str(tmp_path / "logs")])
    finally:
        os.environ["PATH"] = path
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"'{column}'" in err[0] and "bad.table:2" in err[0], err
    assert not (tmp_path / "logs").exists()


MEMBER = {"scene": "asym-shear", "overrides": {**SMALL, "run.steps": 20}, "seed": 1, "packing": "pk/1.npz",
          "out": "runs/1"}
MEMBER_TYPES = {"scene": str, "overrides": dict, "seed": int, "packing": str, "out": str}


@PROPERTY
@given(data=st.data())
def test_random_batch_specs_are_refused_before_any_file_is_written(tmp_path, capsys, monkeypatch, data):
    """A batch spec as a random JSON value, or with one member's field of a random wrong type: ``reference
    batch`` exits 2 with one error line and writes nothing."""
    from reference import cli as reference_cli
    work = tmp_path / "w"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    monkeypatch.chdir(work)
    if data.draw(st.booleans()):
        spec = data.draw(JSON.filter(lambda v: not isinstance(v, dict) or "members" not in v))
    else:
        key = data.draw(st.sampled_from(sorted(MEMBER_TYPES)))
        value = data.draw(JSON)
        assume(not isinstance(value, MEMBER_TYPES[key]) or isinstance(value, bool))
        spec = {"members": [dict(MEMBER), {**MEMBER, "seed": 2, "packing": "pk/2.npz", "out": "runs/2", key: value}]}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    capsys.readouterr()
    code = reference_cli.main(["batch", str(tmp_path / "spec.json"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: ") and "spec.json" in err[0], err
    assert paths_under(work) == set()
