"""YADE runs that survive a kill: checkpoints, --resume, the overlap bound, Ctrl-C, and one-line bad input.

The checkpoint box is the tier-1 box (30 discs, a moving sidewall and a vibrating plate, contacts opening and
closing) run for 2000 steps with a checkpoint every 500: a kill at step 1200 or later (the worker reports its
progress at most every 0.5 s, and the test hook acts then) resumes from step 1000 or 1500.
"""
import os
import signal
import subprocess
import time
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from reference import packing
from reference.outputs import RunIncomplete, load_run, read_meta
from reference.scenes import load_scene
from tests.support.cli import PYTHON, ROOT, python_m, run_module
from tests.support.processes import default_sigint
from tests.support.scenes import TIER1_BOX
from tests.support.yade import needs_yade

pytestmark = pytest.mark.yade
LAWS = ("hertz-mindlin", "lee1993")
BOX = TIER1_BOX.replace("snapshot_every = 100\n", "snapshot_every = 100\ncheckpoint_every = 500\n")
KILL_STEP = 1200


cli = partial(run_module, "yade_scenes")


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    base = tmp_path_factory.mktemp("checkpoint")
    scene_file = base / "box.toml"
    scene_file.write_text(BOX)
    packing.save_packing(base / "packing.npz", packing.make_packing(load_scene(str(scene_file)), seed=3))
    return base


def start_args(box, law, out, *extra):
    return ["run", box / "box.toml", "--law", law, "--packing", box / "packing.npz", "--quiet", "--out", out, *extra]


def same_series(a: Path, b: Path) -> bool:
    """Every series and snapshot of two complete runs equal bit for bit."""
    sa, sb = load_run(a)[1], load_run(b)[1]
    return sa.keys() == sb.keys() and all(np.array_equal(sa[k], sb[k], equal_nan=True) for k in sa)


@needs_yade
@pytest.mark.parametrize("law", LAWS)
def test_run_killed_with_sigkill_resumes_bit_identically(box, tmp_path, law):
    full, killed = tmp_path / "full", tmp_path / "killed"
    assert cli(*start_args(box, law, full)).returncode == 0
    r = cli(*start_args(box, law, killed), env={"YADE_SCENES_TEST_KILL_PARENT": str(KILL_STEP)})
    assert r.returncode == -signal.SIGKILL
    time.sleep(0.5)     # the worker dies with its parent (PR_SET_PDEATHSIG)
    meta = read_meta(killed)
    assert meta["status"] == "running", meta.get("error")
    kept = int(np.load(killed / "checkpoint.npz")["step"])    # progress (and so the hook) is throttled
    assert kept in (1000, 1500)
    resumed = cli("run", "--resume", killed, "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    meta = read_meta(killed)
    assert meta["status"] == "complete" and meta["resumed_from_steps"] == [kept]
    assert not (killed / "checkpoint.npz").exists()
    assert same_series(full, killed)


@needs_yade
def test_resume_comparison_sees_a_perturbed_shear_history(box, tmp_path):
    """The bit-for-bit check can fail: the same kill and resume with the hook's per-contact ds (lee1993) changed
    by one part in 1e9 in the checkpoint gives different series."""
    full, killed = tmp_path / "full", tmp_path / "killed"
    assert cli(*start_args(box, "lee1993", full)).returncode == 0
    cli(*start_args(box, "lee1993", killed), env={"YADE_SCENES_TEST_KILL_PARENT": str(KILL_STEP)})
    time.sleep(0.5)
    with np.load(killed / "checkpoint.npz") as data:
        state = {k: data[k] for k in data.files}
    assert len(state["lee_ds"]) > 0
    state["lee_ds"] *= 1.0 + 1e-9
    np.savez(killed / "checkpoint.npz", **state)
    assert cli("run", "--resume", killed, "--quiet").returncode == 0
    assert not same_series(full, killed)


@needs_yade
def test_overlap_beyond_the_bound_fails_the_run_and_keeps_the_checkpoint(box, tmp_path):
    """A bottom wall a thousand times too soft (k_n = 1e3 instead of 1e6): the discs sink into it."""
    out = tmp_path / "soft"
    r = cli(*start_args(box, "lee1993", out, "--set", "contact.bottom.kn=1e3", "--set",
                        "run.checkpoint_every=100"))
    assert r.returncode == 1
    assert len(r.stderr.strip().splitlines()) == 1 and "overlap of" in r.stderr and "bound 0.9" in r.stderr
    meta = read_meta(out)
    assert meta["status"] == "failed" and "overlap of" in meta["error"]
    assert meta["checkpoint_step"] == int(np.load(out / "checkpoint.npz")["step"]) > 0
    with pytest.raises(RunIncomplete):
        load_run(out)


@needs_yade
def test_ctrl_c_exits_130_in_one_line_and_leaves_a_resumable_run(box, tmp_path):
    out = tmp_path / "interrupted"
    # long enough (20 000 steps) that the run cannot end before a starved test process sends the signal
    proc = subprocess.Popen(python_m("yade_scenes", *start_args(box, "lee1993", out, "--steps", "20000")),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=default_sigint)  # as a terminal's
    deadline = time.time() + 120
    while not (out / "checkpoint.npz").exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)        # what a terminal does on Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err and "--resume" in err
    assert read_meta(out)["status"] == "running"
    r = cli("run", "--resume", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert load_run(out)[0]["steps_done"] == 20000


@needs_yade
def test_resume_refuses_conflicts_complete_runs_and_a_changed_packing(box, tmp_path):
    out = tmp_path / "run"
    assert cli(*start_args(box, "hertz-mindlin", out, "--steps", "100")).returncode == 0
    for extra, word in ((["asym-shear"], "SCENE"), (["--steps", "10"], "--steps"), (["--seed", "2"], "--seed")):
        r = cli("run", "--resume", out, *extra)
        assert r.returncode == 2 and word in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = cli("run", "--resume", out)
    assert r.returncode == 2 and "already complete" in r.stderr
    meta = read_meta(out)
    meta["status"] = "running"
    (out / "meta.json").write_text(__import__("json").dumps(meta))
    changed = dict(np.load(box / "packing.npz"))
    changed["pos"] = changed["pos"] + 1e-6
    copy = tmp_path / "p.npz"
    np.savez(copy, **changed)
    meta["packing"]["file"] = str(copy)
    (out / "meta.json").write_text(__import__("json").dumps(meta))
    r = cli("run", "--resume", out)
    assert r.returncode == 2 and "has changed" in r.stderr


def test_bad_input_is_one_line_exit_2_and_writes_nothing(box, tmp_path):
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes((box / "packing.npz").read_bytes()[:200])
    blocker = tmp_path / "file"
    blocker.write_text("")
    cases = [(["--seed", "-1"], "--seed"),
             (["--packing", truncated], "not a readable packing file"),
             (["--out-under-a-file"], "cannot write")]
    for extra, word in cases:
        out = blocker / "run" if extra == ["--out-under-a-file"] else tmp_path / "run"
        args = [] if extra == ["--out-under-a-file"] else extra
        r = cli("run", box / "box.toml", *args, "--out", out)
        assert r.returncode == 2 and word in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
        assert not (tmp_path / "run").exists()


def test_packing_with_explicit_positions_is_refused(tmp_path):
    scene = tmp_path / "three.toml"
    scene.write_text('name = "three"\ndescription = "x"\n[box]\nwidth = 1.0\nn = 3\n[particles]\nradii = "explicit"\n'
                     'pos = [[0.3, 0.1], [0.5, 0.1], [0.7, 0.1]]\nradius = [0.1, 0.1, 0.1]\n')
    p = packing.explicit_packing(load_scene(str(scene)))
    packing.save_packing(tmp_path / "p.npz", p)
    r = cli("run", scene, "--packing", tmp_path / "p.npz", "--out", tmp_path / "run")
    assert r.returncode == 2 and "explicit positions" in r.stderr
    assert not (tmp_path / "run").exists()


def test_list_into_a_closed_pipe_ends_quietly():
    r = subprocess.run(f"{PYTHON} -m yade_scenes list | head -n 1", shell=True, cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.stdout.startswith("asym-shear\tscene\t") and r.stdout.count("\n") == 1 and r.stderr == ""
