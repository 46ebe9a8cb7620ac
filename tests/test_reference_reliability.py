"""Reliability of the reference engine: time-step bound, blow-up, checkpoints and resume after kill -9."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from reference import packing
from reference.engine import BlowUp, run
from reference.outputs import RunIncomplete, load_run, read_meta
from reference.scenes import SceneError, load_scene

ROOT = Path(__file__).resolve().parents[1]


def test_time_step_beyond_the_contact_bound_is_refused_and_near_it_warned():
    with pytest.raises(SceneError, match=r"run\.dt.*contact\.particle\.kn"):
        load_scene("asym-shear", {"run.dt": 3e-4})
    from reference.scenes.schema import check_time_step
    assert check_time_step(load_scene("asym-shear")) == []
    assert "contact.side.ks" in check_time_step(load_scene("vibrated-bottom"))[0]
    with pytest.raises(SceneError, match=r"contact\.side\.ks"):
        load_scene("vibrated-bottom", {"contact.side.ks": 2e6})


def test_blow_up_stops_the_run_and_marks_it_failed(tmp_path, make_scene):
    # two discs launched into each other far too fast for the contact: overlap beyond half a radius
    scene = make_scene([[1.0, 1.0], [1.21, 1.0]], [0.1, 0.1], [[6000.0, 0.0], [-6000.0, 0.0]],
                       **{"gravity": 0.0, "run.steps": 200, "run.sample_every": 10})
    with pytest.raises(BlowUp, match="overlap"):
        run(scene, np.array([0.1, 0.1]), np.array(scene["particles"]["pos"]), np.array(scene["particles"]["vel"]),
            tmp_path / "r")
    assert read_meta(tmp_path / "r")["status"] == "failed"
    with pytest.raises(RunIncomplete):
        load_run(tmp_path / "r")


def cli_args(packing_file, out):
    return [sys.executable, "-m", "reference", "run", "asym-shear", "--packing", str(packing_file), "--quiet",
            "--steps", "16000", "--set", "run.checkpoint_every=2000", "--set", "run.sample_every=100",
            "--set", "observables.transient_steps=0",
            "--out", str(out)]


def test_killed_run_resumes_bit_identically(tmp_path):
    scene = load_scene("asym-shear")
    pk = tmp_path / "p.npz"
    packing.save_packing(pk, packing.make_packing(scene, 5))
    subprocess.run(cli_args(pk, tmp_path / "whole"), cwd=ROOT, check=True, timeout=300)
    victim = subprocess.Popen(cli_args(pk, tmp_path / "killed"), cwd=ROOT)
    checkpoint = tmp_path / "killed" / "checkpoint.npz"
    deadline = time.time() + 120
    while time.time() < deadline and not checkpoint.exists():
        time.sleep(0.01)
    time.sleep(0.3)
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait()
    assert read_meta(tmp_path / "killed")["status"] == "running", "the kill must land before the run ends"
    with pytest.raises(RunIncomplete):
        load_run(tmp_path / "killed")
    resumed = subprocess.run([sys.executable, "-m", "reference", "run", "--resume", str(tmp_path / "killed"),
                              "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    meta, series = load_run(tmp_path / "killed")
    assert meta["resumed_from_steps"][0] > 0
    _, whole = load_run(tmp_path / "whole")
    for key in whole:
        assert np.array_equal(whole[key], series[key], equal_nan=True), key
    again = subprocess.run([sys.executable, "-m", "reference", "run", "--resume", str(tmp_path / "killed")],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and "already complete" in again.stderr


def test_one_member_that_blows_up_fails_alone(tmp_path):
    import copy
    from reference.engine import CHECKPOINT, Member, MembersFailed, run_batch
    small = {"box.n": 30, "box.width": 1.5, "run.steps": 300, "run.sample_every": 20, "run.snapshot_every": 100,
             "run.checkpoint_every": 20, "observables.transient_steps": 0}
    scene = load_scene("asym-shear", small)
    # k_n 20x the paper's: far beyond the time-step bound (the schema refuses it, so it is set on the resolved
    # scene); Gear diverges within 40 steps, after the first checkpoint at step 20
    absurd = copy.deepcopy(scene)
    absurd["contact"]["particle"]["kn"] = 2e7
    starts = {seed: packing.make_packing(scene, seed) for seed in (1, 2, 3)}
    members = [Member(absurd if seed == 2 else scene, p["radius"], p["pos"], p["vel"], tmp_path / f"b{seed}", seed)
               for seed, p in starts.items()]
    with pytest.raises(MembersFailed, match="1 of 3 members failed") as failure:
        run_batch(members, checkpoint=tmp_path / "joint.npz")
    assert [m["status"] for m in failure.value.metas] == ["complete", "failed", "complete"]
    failed = read_meta(tmp_path / "b2")
    assert "overlap" in failed["error"] and failed["checkpoint_step"] == 20
    with np.load(tmp_path / "b2" / CHECKPOINT) as kept:
        assert kept["member_counts"].tolist() == [30] and int(kept["step_count"]) == 20
    for seed in (1, 3):
        p = starts[seed]
        run(scene, p["radius"], p["pos"], p["vel"], tmp_path / f"solo{seed}", seed=seed)
        (_, batched), (_, solo) = load_run(tmp_path / f"b{seed}"), load_run(tmp_path / f"solo{seed}")
        for key in solo:
            assert np.array_equal(batched[key], solo[key], equal_nan=True), (seed, key)
