"""A wall friction that changes during a run (``schedule`` in the scene file): the schema's checks, the values
the run records, and that the physics follows them (reference engine)."""
import numpy as np
import pytest

from reference import packing
from reference.engine import Member, run, run_batch
from reference.outputs import load_run
from reference.scenes import SceneError, load_scene

SMALL = {"box.n": 40, "walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0],
         "contact.side.mu": 1.0, "run.steps": 2000, "run.sample_every": 50, "run.snapshot_every": 500,
         "observables.transient_steps": 0}
JUMP = {"schedule.key": "contact.side.mu", "schedule.steps": [0, 1000, 1001], "schedule.values": [1.0, 1.0, 3.0]}


@pytest.fixture(scope="module")
def start():
    return packing.make_packing(load_scene("asym-shear", SMALL), 3)


def run_scene(overrides, start, out):
    scene = load_scene("asym-shear", {**SMALL, **overrides})
    run(scene, start["radius"], start["pos"], start["vel"], out, seed=3)
    return load_run(out)


def test_travel_points_become_steps_and_the_scene_without_schedule_is_unchanged():
    scene = load_scene("asym-shear", {"contact.side.mu": 1.0, "schedule.key": "contact.side.mu",
                                      "schedule.travel": [0, 1, 5], "schedule.values": [1.0, 1.5, 2.5]})
    assert scene["schedule"]["steps"] == [0, 100000, 500000]  # v_s = 0.2, dt = 5e-5: 1e5 steps per cm
    assert "schedule" not in load_scene("asym-shear")


@pytest.mark.parametrize("overrides, key", [
    ({"schedule.steps": [0, 10], "schedule.values": [5.0, 1.0]}, "schedule.key"),
    ({"schedule.key": "contact.side.mu", "schedule.steps": [0, 10], "schedule.values": [1.0, 2.0]},
     "schedule.values[0]"),  # the preset's sidewall mu is 5
    ({"schedule.key": "contact.side.mu", "schedule.steps": [0, 10, 5], "schedule.values": [5.0, 1.0, 2.0]},
     "schedule.steps"),
    ({"schedule.key": "contact.side.mu", "schedule.steps": [0, 10], "schedule.values": [5.0]}, "schedule.values"),
    ({"schedule.key": "contact.side.mu", "schedule.travel": [0, 99], "schedule.values": [5.0, 1.0]},
     "schedule.travel"),  # beyond the 6 cm run
    ({"schedule.key": "contact.side.mu", "schedule.cycles": [0, 2], "schedule.values": [5.0, 1.0]},
     "schedule.cycles"),  # nothing vibrates
    ({"schedule.key": "contact.side.kn", "schedule.steps": [0, 1], "schedule.values": [1.0, 1.0]}, "schedule.key"),
])
def test_bad_schedules_are_refused_naming_the_key(overrides, key):
    with pytest.raises(SceneError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_scene("asym-shear", overrides)


def test_a_jump_changes_the_friction_at_the_stated_step_in_the_recorded_run(tmp_path, start):
    meta, jump = run_scene(JUMP, start, tmp_path / "jump")
    _, still = run_scene({}, start, tmp_path / "still")
    assert meta["scene"]["schedule"]["steps"] == [0, 1000, 1001]
    step = jump["step"]
    expected = np.where(step - 1 >= 1001, 3.0, 1.0)  # the friction of the step that ended at the sample
    assert np.array_equal(jump["schedule_value"], expected)
    assert "schedule_value" not in still
    before, after = step <= 1000, step >= 1500
    # the same physics up to the jump, bit for bit; a different sidewall force after it
    assert np.array_equal(jump["wall_force"][before], still["wall_force"][before])
    assert not np.allclose(jump["wall_force"][after], still["wall_force"][after], rtol=1e-3)


def test_a_ramp_is_linear_between_its_points(tmp_path, start):
    ramp = {"schedule.key": "contact.side.mu", "schedule.steps": [0, 500, 1500], "schedule.values": [1.0, 1.0, 2.0]}
    _, series = run_scene(ramp, start, tmp_path / "ramp")
    used = np.maximum(series["step"] - 1, 0)
    assert np.allclose(series["schedule_value"], np.clip(1.0 + (used - 500) / 1000, 1.0, 2.0), atol=1e-12)


def test_a_scheduled_member_of_a_batch_equals_its_solo_run(tmp_path, start):
    scheduled, plain = load_scene("asym-shear", {**SMALL, **JUMP}), load_scene("asym-shear", SMALL)
    members = [Member(s, start["radius"], start["pos"], start["vel"], tmp_path / name, 3)
               for name, s in (("b_plain", plain), ("b_jump", scheduled))]
    run_batch(members)
    _, solo = run_scene(JUMP, start, tmp_path / "solo")
    _, batched = load_run(tmp_path / "b_jump")
    for key in solo:
        assert np.array_equal(batched[key], solo[key], equal_nan=True), key
    assert "schedule_value" not in load_run(tmp_path / "b_plain")[1]
