"""``python3 -m yade_scenes script``: the generated plain YADE script gives the series of ``yade_scenes run``.

The script is run the way the ``yade`` launcher runs it (YADE imported first, the script executed in the main
namespace with ``sys.argv = [script, OUT]``), by a small wrapper under ``/usr/bin/python3 -I`` (no PYTHONPATH,
no working directory on sys.path: the project cannot be imported), and once by ``/usr/bin/python3`` itself.
The launcher is never started (it opens an unauthenticated XMLRPC server on 0.0.0.0).
"""
import os
import subprocess
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from reference.outputs import REQUIRED_META, SERIES_KEYS, SNAPSHOT_KEYS, load_run, read_meta
from reference.packing import make_packing, save_packing
from reference.scenes import load_scene, parse_override
from tests.support.cli import PYTHON, run_module
from tests.support.yade import needs_yade, py_dir

pytestmark = pytest.mark.yade

# A small scene that uses every kind of wall motion: the bottom vibrates (2 cycles of 200 steps, Γ = 4, 40 samples
# a cycle so that compare's phase bins are all filled), the right wall moves up at constant velocity, the left one
# is fixed; 20 discs, 400 steps.
SETS = ["box.n=20", "box.width=1.2", 'walls.right.motion="velocity"', "walls.right.velocity=[0.0,2.0]",
        "walls.bottom.amplitude=[0.0,0.01]", "walls.bottom.frequency=100.0", "run.steps=400",
        "run.sample_every=5", "run.snapshot_every=50", "observables.transient_steps=0"]
SCENE = "vibrated-bottom"
LAWS = ("hertz-mindlin", "lee1993")

# The launcher's way: one OpenMP thread (its default; yade_scenes.yadeimport sets the same), yade imported,
# ``from yade import *`` in the main namespace, then the script executed there. With two threads the force sums
# run in another order: 3e-9 dyn apart in the wall forces at step 0 (measured), so not bit-identical.
WRAPPER = """
import os, sys
os.environ["OMP_NUM_THREADS"] = "1"
sys.path.insert(0, sys.argv[1])
import yade
from yade import *
script = sys.argv[2]
sys.argv = sys.argv[2:]
exec(compile(open(script).read(), script, "exec"), globals())
"""


cli = partial(run_module, "yade_scenes")


def set_args() -> list[str]:
    return [word for s in SETS for word in ("--set", s)]


def run_script(script: Path, out: Path, cwd: Path, direct: bool = False):
    """Run ``script`` OUT by the launcher-like wrapper (or by python3 itself), isolated from the project."""
    if direct:
        command = [PYTHON, "-I", str(script), str(out)]
    else:
        wrapper = cwd / "launch_like_yade.py"
        wrapper.write_text(WRAPPER)
        command = [PYTHON, "-I", str(wrapper), py_dir(), str(script), str(out)]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture(scope="module")
def packing_file(tmp_path_factory):
    """A settled packing of the small scene, seed 4."""
    scene = load_scene(SCENE, dict(parse_override(s) for s in SETS))
    path = tmp_path_factory.mktemp("packing") / "p.npz"
    save_packing(path, make_packing(scene, 4))
    return path


@pytest.fixture(scope="module")
def runs(packing_file, tmp_path_factory):
    """law -> (run directory of ``yade_scenes run``, the script, run directory of the script by the wrapper)."""
    out = {}
    for law in LAWS:
        base = tmp_path_factory.mktemp(law)
        r = cli("run", SCENE, "--law", law, "--packing", packing_file, *set_args(), "--quiet", "--out",
                base / "run")
        assert r.returncode == 0, r.stderr
        script = base / "scene.py"
        g = cli("script", SCENE, "--law", law, "--packing", packing_file, *set_args(), "--out", script)
        assert g.returncode == 0, g.stderr
        s = run_script(script, base / "script-run", base)
        assert s.returncode == 0, s.stdout + s.stderr
        out[law] = (base / "run", script, base / "script-run")
    return out


def assert_same_series(a: Path, b: Path) -> None:
    """Every series and snapshot key bit-identical (NaN phases equal)."""
    _, sa = load_run(a)
    _, sb = load_run(b)
    for key in SERIES_KEYS + SNAPSHOT_KEYS + ("radius",):
        assert sa[key].shape == sb[key].shape, key
        assert np.array_equal(sa[key], sb[key], equal_nan=True), f"{key} differs between {a} and {b}"


@needs_yade
@pytest.mark.parametrize("law", LAWS)
def test_script_gives_the_series_of_yade_scenes_run(runs, law):
    """Bit-identical: the script builds the same bodies and engines from the same literal floats (repr round-trips)
    and carries the project's own hook, sampler and writer; neither run reaches a checkpoint (run.checkpoint_every
    20000 > 400 steps), the one place where ``run`` reloads YADE's scene."""
    run_dir, _, script_dir = runs[law]
    assert_same_series(script_dir, run_dir)
    # the comparison is not empty: the discs moved and touched, the walls pushed
    _, series = load_run(script_dir)
    assert np.abs(series["snap_pos"][-1] - series["snap_pos"][0]).max() > 0.05
    assert series["n_contacts"].max() >= 10 and np.abs(series["wall_force"]).max() > 10.0
    assert series["wall_pos"][-1, 1].tolist() == pytest.approx([1.2, 2.0 * 400 * 5e-5], abs=1e-12)


@needs_yade
@pytest.mark.parametrize("law", LAWS)
def test_script_run_directory_is_read_by_compare(runs, law):
    _, _, script_dir = runs[law]
    meta = read_meta(script_dir)
    assert set(REQUIRED_META) <= set(meta) and meta["status"] == "complete"
    assert meta["law"] == law and meta["engine"] == "yade" and meta["steps"] == 400
    assert not list(script_dir.glob(".*tmp*")), "temporary files left"
    r = run_module("compare", "summary", script_dir, timeout=120)
    assert r.returncode == 0, r.stderr


@needs_yade
def test_script_runs_with_python3_itself(runs, tmp_path):
    """``/usr/bin/python3 scene.py OUT``: the script imports YADE as a module itself; same series again."""
    run_dir, script, _ = runs["hertz-mindlin"]
    r = run_script(script, tmp_path / "out", tmp_path, direct=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert_same_series(tmp_path / "out", run_dir)


@needs_yade
def test_script_refuses_a_complete_run_directory(runs, tmp_path):
    _, script, script_dir = runs["hertz-mindlin"]
    before = {p: p.stat().st_mtime_ns for p in script_dir.iterdir()}
    r = run_script(script, script_dir, tmp_path)
    assert r.returncode == 2 and "complete run" in r.stderr
    assert {p: p.stat().st_mtime_ns for p in script_dir.iterdir()} == before


@pytest.mark.parametrize("law", LAWS)
def test_script_text_imports_nothing_of_the_project(packing_file, tmp_path, law):
    from yade_scenes.script import project_imports
    script = tmp_path / "scene.py"
    r = cli("script", SCENE, "--law", law, "--packing", packing_file, *set_args(), "--out", script)
    assert r.returncode == 0, r.stderr
    text = script.read_text()
    compile(text, str(script), "exec")
    assert project_imports(text) == []
    assert "O.engines = [" in text and ("LeeHook" in text) == (law == "lee1993")
    # the check sees every way of importing the project, also inside a function
    planted = text + "\ndef f():\n    from reference.outputs import Recorder\n    import compare.crossval.tier1\n" \
                     "    from . import build\n    from yade_scenes import sampler\n"
    assert project_imports(planted) == ["reference.outputs", "compare.crossval.tier1", ".", "yade_scenes"]


def bad_inputs(tmp_path, packing_file):
    """(arguments, the word the one-line error must name) for each kind of bad input."""
    other = tmp_path / "other.npz"
    save_packing(other, make_packing(load_scene("asym-shear", {"box.n": 5, "box.width": 1.0}), 1))
    (tmp_path / "adir.py").mkdir()
    ok = ["--packing", packing_file, *set_args()]
    return [
        (["no-such-scene", "--out", tmp_path / "s.py"], "no-such-scene"),
        ([SCENE, *ok, "--set", "contact.side.nope=1", "--out", tmp_path / "s.py"], "contact.side.nope"),
        ([SCENE, *ok, "--set", "contact.side.mu=-1", "--out", tmp_path / "s.py"], "contact.side.mu"),
        ([SCENE, *ok, "--law", "nope", "--out", tmp_path / "s.py"], "--law"),
        ([SCENE, *ok, "--out", tmp_path / "s.txt"], ".py"),
        ([SCENE, *ok, "--out", tmp_path / "adir.py"], "directory"),
        ([SCENE, *ok, "--out", tmp_path / "no" / "such" / "s.py"], "cannot write"),
        ([SCENE, "--packing", tmp_path / "missing.npz", *set_args(), "--out", tmp_path / "s.py"], "missing.npz"),
        ([SCENE, "--packing", other, *set_args(), "--out", tmp_path / "s.py"], "was made for"),
        ([SCENE, *ok], "--out"),
    ]


def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, packing_file):
    for args, word in bad_inputs(tmp_path, packing_file):
        before = sorted(tmp_path.rglob("*"))
        r = cli("script", *args)
        assert r.returncode == 2, (args, r.stderr)
        assert word in r.stderr and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)
        assert sorted(tmp_path.rglob("*")) == before, args
