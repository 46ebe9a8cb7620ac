"""Run lengths that mean what they say: a run shortened (or lengthened) by ``--steps``, ``--set run.travel=…``
or an override keeps a transient that fits it (half the run, said in a note) unless the transient is given
too; a transient given that does not fit is refused naming the key given; a sweep's ``--steps`` is the
length its runs really have; xval says each change it makes to a scene's protocol."""
from __future__ import annotations

import json

import pytest

from compare.crossval import xval
from compare.execution import sweep_jobs as sj
from compare.execution.jobs import Job
from reference.cli import command_line_scene
from reference.scenes import SceneError, list_presets, load_scene, load_sweep, point_overrides, unordered
from tests.support.cli import run_module
from tests.support.sweeps import SWEEP_SCENE


def test_steps_shortens_the_transient_with_a_note():
    """The README's `reference run asym-shear --steps 200000`: the preset's 3 cm transient (300 000 steps)
    would leave nothing; the transient becomes half the run, and a note says so naming the keys."""
    notes = []
    scene = load_scene("asym-shear", {"run.steps": 200000}, notes)
    assert scene["run"]["steps"] == 200000
    assert scene["observables"]["transient_steps"] == 100000 and scene["observables"]["transient_travel"] == 0
    assert len(notes) == 1
    assert "200000 steps" in notes[0] and "100000 steps (half the run)" in notes[0]
    assert "observables.transient_travel = 3" in notes[0] and "run.steps" in notes[0]


def test_command_line_prints_the_note(capsys):
    scene = command_line_scene("asym-shear", [], 200000)
    assert scene["observables"]["transient_steps"] == 100000
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("note: scene asym-shear: run.steps shortened the run")


def test_run_travel_shortens_the_transient():
    notes = []
    scene = load_scene("asym-shear", {"run.travel": 0.2}, notes)
    assert scene["run"]["steps"] == 20000 and scene["observables"]["transient_steps"] == 10000
    assert len(notes) == 1 and "run.travel" in notes[0]


def test_vibrated_transient_in_cycles_scales_too():
    notes = []
    scene = load_scene("vibrated-bottom", {"run.steps": 20000}, notes)
    assert scene["observables"]["transient_steps"] == 10000
    assert "observables.transient_cycles = 10" in notes[0]


def test_an_explicit_transient_is_kept_or_refused_by_its_own_key():
    notes = []
    scene = load_scene("asym-shear", {"run.travel": 2.0, "observables.transient_travel": 0.5}, notes)
    assert scene["observables"]["transient_steps"] == 50000 and notes == []
    with pytest.raises(SceneError, match=r"'observables\.transient_travel' = 5 \(500000 steps\) leaves nothing of "
                                         r"the 200000-step run \('run\.travel' = 2\)"):
        load_scene("asym-shear", {"run.travel": 2.0, "observables.transient_travel": 5.0})
    with pytest.raises(SceneError, match=r"'observables\.transient_steps' = 250000 leaves nothing"):
        load_scene("asym-shear", {"run.steps": 200000, "observables.transient_steps": 250000})


def test_a_window_given_by_the_scene_reaches_to_the_end(tmp_path):
    path = tmp_path / "windowed.toml"
    path.write_text(SWEEP_SCENE.replace("transient_steps = 100", "transient_steps = 100\nwindow_steps = 150"))
    notes = []
    scene = load_scene(str(path), {"run.steps": 200}, notes)
    assert scene["observables"]["transient_steps"] == 100 and scene["observables"]["window_steps"] == 0
    assert len(notes) == 2 and "window is to the end of the run" in notes[1]
    with pytest.raises(SceneError, match=r"'observables\.window_steps' = 150 runs past the end"):
        load_scene(str(path), {"run.steps": 200, "observables.window_steps": 150})


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_presets_are_unchanged_without_a_length(name):
    """No override, or one that gives the preset's own length, changes nothing and says nothing."""
    notes = []
    scene = load_scene(name, {}, notes)
    assert load_scene(name, {"run.steps": scene["run"]["steps"]}, notes)["observables"] == scene["observables"]
    assert load_scene(name, {"box.n": 100}, notes)["observables"] == scene["observables"]
    assert notes == []


def test_scheduled_runs_keep_their_transient():
    sweep = load_sweep("hysteresis-mu-pw")
    scene = load_scene(sweep["base"], point_overrides(sweep, 0))
    assert scene["schedule"]["key"] == "contact.side.mu" and scene["observables"]["transient_travel"] == 3.0


def test_overrides_mean_the_same_in_any_order():
    """A job keeps its overrides sorted: a later length key replaces an earlier one before they are sorted."""
    assert unordered({"run.travel": 6.0, "observables.transient_travel": 3.0, "run.steps": 400,
                      "observables.transient_steps": 200}) == {"run.steps": 400, "observables.transient_steps": 200}
    job = Job.make("reference", "lee1993", "asym-shear", 1, {"run.travel": 6.0, "run.steps": 4000,
                                                            "observables.transient_steps": 2000})
    assert job.resolved()["run"]["steps"] == 4000


def test_sweep_steps_are_the_runs_steps():
    """`compare sweep sweep-mu-pw --steps 400`: every job's scene runs 400 steps (the sweep gives run.travel,
    which used to win over run.steps once the job sorted its overrides), and the table says 400."""
    sweep = sj.build_sweep(["sweep-mu-pw"], "reference", steps=400)
    assert {r["steps"] for r in sweep.rows} == {400}
    assert {j.resolved()["run"]["steps"] for j in sweep.jobs} == {400}
    assert {j.resolved()["observables"]["transient_steps"] for j in sweep.jobs} == {200}


def test_sweep_steps_that_cannot_hold_a_schedule_are_refused():
    with pytest.raises(sj.SweepError, match=r"schedule\.travel.*end within the run \(run\.steps = 4000\)"):
        sj.build_sweep(["hysteresis-mu-pw"], "reference", steps=4000)


def test_sweep_steps_end_to_end(tmp_path):
    """One point, one seed, 40 discs: the sweep gives 0.05 cm of travel (2000 steps), --steps 200 runs 200."""
    (tmp_path / "scene.toml").write_text(SWEEP_SCENE)
    (tmp_path / "sweep.toml").write_text(
        f'name = "lengths"\nbase = "{tmp_path / "scene.toml"}"\nseeds = [1]\n\n[set]\n"run.travel" = 0.05\n'
        '"observables.transient_travel" = 0.02\n\n[[points]]\nlabel = "v_s=0.5"\n')
    out = tmp_path / "out"
    done = run_module("compare", "sweep", tmp_path / "sweep.toml", "--engine", "reference", "--steps", 200,
                      "--out", out, "--workers", 1)
    assert done.returncode == 0, done.stderr
    metas = [json.loads(p.read_text()) for p in out.glob("runs/**/meta.json")]
    assert len(metas) == 1 and metas[0]["status"] == "complete"
    assert metas[0]["steps_done"] == 200 and metas[0]["scene"]["run"]["steps"] == 200
    table = (out / "tables" / "sweep.table").read_text().splitlines()
    assert table[-1].split()[6] == "200"


def test_xval_says_each_protocol_change(capsys):
    cfg = xval.settings("asym-shear", False, None, 20000, {})
    assert cfg.transient == 8000
    err = capsys.readouterr().err
    assert "transient cut to 8000 steps, the first 40% of the 20000-step run" in err
    xval.settings("asym-shear", True, None, None, {})
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--quick changes asym-shear's protocol" in err[0]
    assert "walls.right.velocity = [0.0, 10.0]" in err[0] and "12000 steps" in err[0]


def test_xval_keeps_the_scenes_transient_when_it_fits():
    """xval --steps longer than the scene's run keeps the scene's transient (it does not take load_scene's half)."""
    cfg = xval.settings("vibrated-bottom", False, None, 20000, {})
    assert cfg.transient == 10000 and cfg.overrides == {"observables.transient_cycles": 10.0}
    cfg = xval.settings("asym-shear", False, None, 700000, {})
    scene = load_scene("asym-shear", {**cfg.overrides, "run.steps": cfg.steps})
    assert cfg.transient == 300000 == scene["observables"]["transient_steps"]
