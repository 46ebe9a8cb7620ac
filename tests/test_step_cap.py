"""The shortening switch: ``LEE1993_MAX_STEPS=N`` caps every run of both engines at N driven steps, in one place
(:func:`reference.scenes.load_scene` → :func:`reference.scenes.capped`). A capped run keeps its transient, window
and schedule as fractions of the run (whole cycles in a vibrated scene), prints one ``capped:`` line, records
``step_cap`` in its meta.json, and lives in a run directory of its own under ``compare``'s jobs; without the
variable nothing changes."""
from __future__ import annotations

import json
import shutil

import pytest

from compare.execution import jobs as jobmod
from compare.execution.jobs import Job
from reference.scenes import (CAP_VARIABLE, SceneError, cap_report_line, list_presets, load_scene, load_sweep,
                              point_overrides)
from reference.scenes.schema import resolve
from tests.support import yade as support_yade
from tests.support.cli import run_module
from tests.support.sweeps import SWEEP_SCENE


@pytest.fixture
def cap(monkeypatch):
    """cap(N) sets LEE1993_MAX_STEPS=N for the test (None: unset)."""
    def set_cap(value):
        if value is None:
            monkeypatch.delenv(CAP_VARIABLE, raising=False)
        else:
            monkeypatch.setenv(CAP_VARIABLE, str(value))
    set_cap(None)
    return set_cap


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_without_the_variable_nothing_changes(cap, name):
    full = load_scene(name)
    assert "uncapped_steps" not in full["run"]  # a full run's scene is as it was before the cap existed
    cap("")
    assert load_scene(name) == full
    cap(full["run"]["steps"])  # a cap the run fits in
    assert load_scene(name) == full
    cap(2000)
    assert load_scene(name, uncapped=True) == full  # what callers that derive runs' overrides read


def test_a_sheared_run_keeps_its_windows_as_fractions(cap):
    cap(2000)
    scene = load_scene("asym-shear", {"observables.window_travel": 1.5})  # transient 3 cm, window 1.5 of 6 cm
    run, obs = scene["run"], scene["observables"]
    assert (run["steps"], run["uncapped_steps"], run["travel"]) == (2000, 600000, 0.0)
    assert (obs["transient_steps"], obs["window_steps"], obs["transient_travel"], obs["window_travel"]) == \
        (1000, 500, 0.0, 0.0)
    assert resolve(scene) == scene  # a capped scene is a scene: it resolves to itself
    assert load_scene("asym-shear", {"run.steps": 200000})["observables"]["transient_steps"] == 1000


def test_a_vibrated_run_keeps_whole_cycles(cap):
    """20 Hz at dt = 5e-5: 1000 steps a cycle; the preset's 10 of 40 cycles become 1 of 4, or none of 2 (the
    window is then the whole run: two complete cycles, not one and a half)."""
    cap(4000)
    obs = load_scene("vibrated-bottom")["observables"]
    assert (obs["transient_steps"], obs["window_steps"]) == (1000, 0)
    cap(2000)
    assert load_scene("vibrated-bottom")["observables"]["transient_steps"] == 0
    half = load_scene("vibrated-box", {"run.dt": 2.5e-5, "run.steps": 80000, "observables.transient_steps": 20000})
    assert half["run"]["steps"] == 2000 and half["observables"]["transient_steps"] == 0


def test_a_schedule_is_scaled_with_the_run(cap):
    sweep = load_sweep("hysteresis-mu-pw")
    full = load_scene(sweep["base"], point_overrides(sweep, 0))
    cap(3000)
    short = load_scene(sweep["base"], point_overrides(sweep, 0))
    n = full["run"]["steps"]
    assert short["schedule"]["steps"] == [s * 3000 // n for s in full["schedule"]["steps"]]
    assert short["schedule"]["values"] == full["schedule"]["values"] and short["schedule"]["steps"][-1] <= 3000


@pytest.mark.parametrize("value", ["0", "-5", "2k", "1e3", " 2 000"])
def test_a_bad_cap_is_refused_naming_the_variable(cap, value):
    cap(value)
    with pytest.raises(SceneError, match=f"{CAP_VARIABLE}=.*whole number of steps >= 1"):
        load_scene("asym-shear")


def test_uncapped_steps_is_the_caps_own_key():
    with pytest.raises(SceneError, match="'run.uncapped_steps' is set by LEE1993_MAX_STEPS only"):
        load_scene("asym-shear", {"run.uncapped_steps": 5})


def test_capped_runs_have_run_directories_of_their_own(cap, tmp_path):
    job = Job.make("reference", "lee1993", "asym-shear", 1, {"run.steps": 5000})
    assert job.run_dir(tmp_path).name == f"base-s1-{job.key()}"
    cap(2000)
    capped = Job.make("reference", "lee1993", "asym-shear", 1, {"run.steps": 5000})
    assert capped.key() == job.key() and capped.run_dir(tmp_path).name == f"base-s1-{job.key()}-capped-2000"
    assert capped.resolved()["run"]["steps"] == 2000 and capped.packing_file(tmp_path) == job.packing_file(tmp_path)


def test_tasks_on_other_hosts_carry_the_submitters_cap(cap, monkeypatch):
    assert jobmod.cap_env() == {}
    cap(2000)
    assert jobmod.cap_env() == {CAP_VARIABLE: "2000"}
    assert jobmod.child_env()[CAP_VARIABLE] == "2000"
    assert CAP_VARIABLE not in jobmod.child_env({})  # a submitter without a cap: this host's is dropped
    cap(None)
    assert jobmod.child_env({CAP_VARIABLE: "300"})[CAP_VARIABLE] == "300"


def test_reports_say_they_are_capped(cap):
    assert cap_report_line() is None
    cap(2000)
    assert cap_report_line().startswith("**Capped runs: LEE1993_MAX_STEPS=2000 cut every run to at most 2000 steps.**")


def capped_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("capped:")]


def test_a_capped_reference_run_says_so_and_records_it(tmp_path):
    """One line on stderr, ``step_cap`` in meta.json, and a summary that names it; windows work on it."""
    (tmp_path / "scene.toml").write_text(SWEEP_SCENE)
    env = {CAP_VARIABLE: "120"}
    done = run_module("reference", "run", tmp_path / "scene.toml", "--out", tmp_path / "run", env=env)
    assert done.returncode == 0, done.stderr
    assert capped_lines(done.stderr) == ["capped: LEE1993_MAX_STEPS cut this sweep-test run to 120 of its 300 steps "
                                         "(transient and window scaled alike): not a full run"]
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["step_cap"] == {"variable": CAP_VARIABLE, "steps": 120, "uncapped_steps": 300}
    assert meta["steps_done"] == 120 and meta["scene"]["observables"]["transient_steps"] == 40
    summary = run_module("compare", "summary", tmp_path / "run")
    assert summary.returncode == 0, summary.stderr
    assert "120 steps, capped by LEE1993_MAX_STEPS: not the 300 of a full run" in summary.stdout.splitlines()[0]
    full = run_module("reference", "run", tmp_path / "scene.toml", "--out", tmp_path / "full", env={CAP_VARIABLE: ""})
    assert full.returncode == 0 and capped_lines(full.stderr) == []
    assert "step_cap" not in json.loads((tmp_path / "full" / "meta.json").read_text())


def test_compare_says_its_runs_are_capped_and_refuses_a_bad_cap(tmp_path):
    done = run_module("compare", "xval", "no-such-scene", env={CAP_VARIABLE: "2000"}, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and lines[0].startswith("capped: LEE1993_MAX_STEPS=2000 cuts every run of this xval")
    bad = run_module("compare", "xval", "asym-shear", env={CAP_VARIABLE: "many"}, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "error: LEE1993_MAX_STEPS='many': give a whole number of steps >= 1 (or unset it for full runs)"]


@pytest.mark.yade
@support_yade.needs_yade
def test_a_capped_yade_run_says_so_and_records_it(tmp_path):
    (tmp_path / "scene.toml").write_text(SWEEP_SCENE)
    done = run_module("yade_scenes", "run", tmp_path / "scene.toml", "--out", tmp_path / "run", "--quiet",
                      env={CAP_VARIABLE: "120"})
    assert done.returncode == 0, done.stderr
    assert len(capped_lines(done.stderr)) == 1
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["step_cap"]["steps"] == 120 and meta["steps_done"] == 120


def test_settling_is_not_capped(tmp_path):
    """``pack`` writes the same file with and without the cap (the packing records its scene's hash)."""
    (tmp_path / "scene.toml").write_text(SWEEP_SCENE)
    files = []
    for name, value in (("capped.npz", "100"), ("full.npz", "")):
        done = run_module("reference", "pack", tmp_path / "scene.toml", "--out", tmp_path / name,
                          env={CAP_VARIABLE: value})
        assert done.returncode == 0, done.stderr
        files.append((tmp_path / name).read_bytes())
    assert files[0] == files[1]


def test_a_capped_lammps_run_says_so_and_records_it(tmp_path):
    """The third engine resolves its scene and writes its run like the others: the cap reaches it unchanged."""
    if shutil.which("lmp") is None:
        pytest.skip("LAMMPS (Debian's lmp) is not installed")
    (tmp_path / "scene.toml").write_text(SWEEP_SCENE)
    done = run_module("compare", "lammps", "run", tmp_path / "scene.toml", "--set", "options.shear_history=truncated",
                      "--out", tmp_path / "run", "--quiet", env={CAP_VARIABLE: "120"})
    assert done.returncode == 0, done.stderr
    assert len(capped_lines(done.stderr)) == 1
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["step_cap"]["steps"] == 120 and meta["steps_done"] == 120
