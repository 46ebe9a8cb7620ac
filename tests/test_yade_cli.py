"""The YADE CLI (python3 -m yade_scenes): bad input, crash reporting, no listening sockets, yade-batch."""
import json
import os
import shutil
import subprocess
from functools import partial

import numpy as np
import pytest

from reference.outputs import RunIncomplete, load_run, read_meta
from reference.packing import save_packing, explicit_packing
from tests.support.cli import PYTHON, ROOT, python_m, run_module
from tests.support.yade import needs_yade
from tests.support.yade_runs import watch_for_listeners

pytestmark = pytest.mark.yade

SCENE_TOML = """
name = "tiny"
description = "three discs on the bottom, walls sheared"
gravity = 980.0
[box]
width = 1.0
n = 3
[particles]
radii = "explicit"
pos = [[0.3, 0.1], [0.5, 0.1], [0.7, 0.1]]
radius = [0.1, 0.1, 0.1]
[walls.left]
motion = "velocity"
velocity = [0.0, -0.2]
[walls.right]
motion = "velocity"
velocity = [0.0, 0.2]
[run]
steps = 400
sample_every = 50
snapshot_every = 100
"""


cli = partial(run_module, "yade_scenes", timeout=120)


@pytest.fixture
def tiny_scene(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(SCENE_TOML)
    return path


@pytest.mark.parametrize("args, word", [
    (["run", "no-such-scene"], "no-such-scene"),
    (["run", "asym-shear", "--set", "contact.side.nope=1"], "contact.side.nope"),
    (["run", "asym-shear", "--set", "contact.side.mu=-1"], "contact.side.mu"),
    (["run", "asym-shear", "--set", "nokeyvalue"], "KEY=VALUE"),
    (["run", "asym-shear", "--steps", "0"], "--steps"),
    (["run", "asym-shear", "--packing", "/nonexistent/p.npz"], "/nonexistent/p.npz"),
    (["run", "asym-shear", "--law", "nope"], "--law"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, word):
    out = tmp_path / "run"
    r = cli(*args, "--out", out)
    assert r.returncode == 2, r.stderr
    assert word in r.stderr
    assert not out.exists()


def test_packing_that_does_not_fit_the_scene_is_bad_input(tmp_path, tiny_scene):
    from reference.scenes import load_scene
    scene = load_scene(str(tiny_scene))
    packing = explicit_packing(scene)
    save_packing(tmp_path / "p.npz", packing)
    r = cli("run", "asym-shear", "--packing", tmp_path / "p.npz", "--out", tmp_path / "run")
    assert r.returncode == 2 and "box.width = 1.0 but the scene has box.width = 3.0" in r.stderr
    assert not (tmp_path / "run").exists()


@needs_yade
def test_run_writes_a_complete_run_and_summary(tmp_path, tiny_scene):
    out = tmp_path / "run"
    r = cli("run", tiny_scene, "--law", "lee1993", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "tiny yade/lee1993: 400 steps in" in r.stdout and "python3 -m compare summary" in r.stdout
    meta, series = load_run(out)
    assert meta["engine"] == "yade" and meta["engine_version"].startswith("2023")
    assert meta["law"] == "lee1993" and meta["options"]["normal"] == "literal"
    assert meta["integrator"]["name"] == "leapfrog (NewtonIntegrator)" and meta["threads"] == 1
    assert series["wall_force"].shape == (9, 3, 2) and series["snap_pos"].shape == (5, 3, 2)
    assert np.array_equal(series["step"], np.arange(0, 401, 50))
    # three discs resting on the bottom: it carries their weight (force of the wall on the particles is +y)
    weight = 3 * np.pi * 0.5 * 0.01 * 980.0
    assert series["wall_force"][-1, 2, 1] == pytest.approx(weight, rel=0.05)
    assert (out / "packing.npz").exists()
    # a complete run is not overwritten
    again = cli("run", tiny_scene, "--out", out)
    assert again.returncode == 2 and "complete run" in again.stderr


@needs_yade
def test_hertz_mindlin_meta_records_the_mapping(tmp_path, tiny_scene):
    out = tmp_path / "run"
    r = cli("run", tiny_scene, "--law", "hertz-mindlin", "--steps", "100", "--out", out)
    assert r.returncode == 0, r.stderr
    meta = read_meta(out)
    assert set(meta["materials"]["young"]) == {"particle", "side", "bottom"}
    assert meta["steps"] == 100


@needs_yade
def test_yade_crash_is_reported_and_run_not_complete(tmp_path, tiny_scene):
    out = tmp_path / "run"
    r = cli("run", tiny_scene, "--out", out, env={"YADE_SCENES_TEST_ABORT": "0"})
    assert r.returncode == 1
    assert "exit code 134" in r.stderr and "SIGABRT" in r.stderr
    assert "YADE_SCENES_TEST_ABORT" in r.stderr          # the tail of the worker's log is shown
    meta = read_meta(out)
    assert meta["status"] == "failed" and "134" in meta["error"]
    with pytest.raises(RunIncomplete):
        load_run(out)


def test_listener_watch_can_fail():
    """The socket watch used below does see a child that listens (here on loopback, for one second)."""
    code = "import socket, time; s = socket.socket(); s.bind(('127.0.0.1', 0)); s.listen(); time.sleep(1)"
    proc = subprocess.Popen([PYTHON, "-c", f"import subprocess, sys; subprocess.run([sys.executable, '-c', {code!r}])"])
    leaks, _ = watch_for_listeners(proc)
    assert proc.returncode == 0 and leaks


@needs_yade
def test_runner_opens_no_listening_socket(tmp_path, tiny_scene):
    proc = subprocess.Popen(python_m("yade_scenes", "run", tiny_scene, "--law", "lee1993", "--steps", "6000",
                                     "--quiet", "--out", tmp_path / "run"), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        leaks, saw_yade = watch_for_listeners(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
        _, err = proc.communicate()
    assert proc.returncode == 0, err
    assert saw_yade > 0, "never saw the YADE worker running"
    assert not leaks, f"listening sockets held by the run: {leaks}"


@needs_yade
@pytest.mark.skipif(not shutil.which("yade-batch"), reason="yade-batch is not installed")
def test_yade_batch_two_line_table(tmp_path):
    table = tmp_path / "two.table"
    r = cli("batch-table", "sweep-mu-pw", "--out", table, "--steps", "300", "--seeds", "1", "--points", "0", "1",
            "--out-root", tmp_path / "runs")
    assert r.returncode == 0, r.stderr
    lines = [l for l in table.read_text().splitlines() if l and not l.startswith("#")]
    assert len(lines) == 3 and lines[0].split()[0] == "description"
    proc = subprocess.Popen(python_m("yade_scenes", "batch", table, "-j", "2", "--log-dir", tmp_path / "logs"),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        leaks, saw_yade = watch_for_listeners(proc, interval=0.2)
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate()
    assert proc.returncode == 0, out[-3000:] + err[-3000:]
    sandboxed = subprocess.run(["unshare", "-rn", "true"], capture_output=True).returncode == 0
    if sandboxed:   # yade-batch (9080) and its jobs (9000, 21000) listen only inside their own namespace
        assert saw_yade > 0 and not leaks, leaks
    runs = sorted((tmp_path / "runs").glob("*/*/*"))
    assert len(runs) == 2
    mus = set()
    for run in runs:
        meta, series = load_run(run)
        assert meta["steps_done"] == 300 and meta["engine"] == "yade"
        assert meta["batch"]["sweep"] == "sweep-mu-pw"
        assert meta["scene"]["contact"]["bottom"]["mu"] == 0.0
        mus.add(meta["scene"]["contact"]["side"]["mu"])
        assert series["wall_force"].shape[0] == 4
    assert mus == {0.5, 1.0}


def test_committed_tables_match_the_sweeps(tmp_path):
    from yade_scenes.batch.tables import committed_tables, write_table
    for name, path in committed_tables().items():
        fresh = tmp_path / f"{name}.table"
        write_table(name, fresh)
        assert path.read_text() == fresh.read_text(), f"{path} is stale: regenerate it with batch-table"


@needs_yade
def test_importing_yade_leaves_no_temporary_folder(tmp_path):
    """YADE makes a yade-XXXXXX folder in TMPDIR at import and never removes it; the project's import puts it
    in a folder of its own, gone at exit. Without that, this TMPDIR keeps one folder per process."""
    code = ("from yade_scenes.yadeimport import import_yade; import os, sys; import_yade(); "
            "sys.exit(0 if any(os.scandir(os.environ['MARK'])) else 3)")
    env = {**os.environ, "TMPDIR": str(tmp_path), "MARK": str(tmp_path)}
    done = subprocess.run([PYTHON, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr  # while it ran, its folder was there
    assert list(tmp_path.iterdir()) == []
