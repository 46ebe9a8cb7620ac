"""Comparison of vibrated runs: c(φ), f_s(φ) profiles and their cycle summaries, on synthetic run directories."""
import math

import numpy as np
import pytest

from compare import cli
from compare.crossval import comparison
from reference.outputs import Recorder
from reference.scenes import load_scene

N = 40
RADIUS = np.full(N, 0.05)
DT, F = 5e-5, 20.0


def write_vibrated(path, seed=0, cycles=8, contact_shift=0.0, fs_shift=0.0):
    """c(φ) = (2/N)(60 + 10 cos 2πφ + shift in the downward half), f_s(φ) = −20 − 30 cos 2πφ (+ shift), with noise."""
    scene = load_scene("vibrated-bottom", {"box.n": N, "box.width": 4.0, "run.steps": cycles * 1000,
                                           "observables.transient_steps": 1000})
    rng = np.random.default_rng(seed)
    rec = Recorder(path, {"engine": "synthetic", "engine_version": "0", "law": "lee1993", "options": scene["options"],
                          "integrator": {"name": "leapfrog"}, "scene": scene, "seed": seed, "steps": cycles * 1000,
                          "dt": DT}, RADIUS)
    rec.start()
    pos = np.column_stack((0.1 + 0.095 * np.arange(N), np.full(N, 0.5)))
    for step in range(0, cycles * 1000 + 1, 25):
        t = step * DT
        phi = (F * t) % 1.0
        down = 0.25 < phi < 0.75
        n_c = 60 + 10 * math.cos(2 * math.pi * phi) + (contact_shift if down else 0.0) + rng.normal(0, 1.0)
        fs = -20.0 - 30.0 * math.cos(2 * math.pi * phi) + fs_shift + rng.normal(0, 3.0)
        wall_pos = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 0.19 * math.sin(2 * math.pi * phi)]])
        wall_force = np.array([[50.0, -5.0], [-50.0, fs], [0.0, 300.0]])
        rec.sample(step, t, phi, wall_pos, wall_force, int(round(n_c)), 1e-2)
        if step % 1000 == 0:
            rec.snapshot(step, pos, np.zeros((N, 2)))
    rec.finish(cycles * 1000)
    return str(path)


def test_identical_vibrated_runs_agree_and_hold_profiles(tmp_path):
    a, b = write_vibrated(tmp_path / "a"), write_vibrated(tmp_path / "b", seed=1)
    c = comparison.compare_paths([a], [b])
    names = [r.name for r in c.rows]
    assert {"c(phi)", "f_s(phi)", "c_down_minus_up", "fs_net", "fs_cos"} <= set(names)
    assert c.verdict != "disagree", comparison.format_table(c)  # one run each: some rows undecided
    values = c.values_a
    centres, mean, se = values["c(phi)"].profile
    assert len(centres) == 20 and np.all(np.isfinite(se))
    assert values["fs_net"].mean == pytest.approx(-20.0, abs=2.0)
    assert values["fs_cos"].mean == pytest.approx(-30.0, abs=3.0)
    assert "cycles 1-7" in values["c(phi)"].window_text  # transient of 1000 steps = the first cycle excluded


def test_shifted_downward_contacts_disagree(tmp_path, capsys):
    a = write_vibrated(tmp_path / "a")
    b = write_vibrated(tmp_path / "b", seed=1, contact_shift=-10.0)  # c lower by 0.5 in the downward half
    assert cli.main(["runs", a, b]) == 1
    c = comparison.compare_paths([a], [b])
    bad = {r.name for r in c.rows if r.verdict == "disagree"}
    assert {"c(phi)", "c_down_minus_up"} <= bad and "f_s(phi)" not in bad


def test_shifted_shear_force_disagrees(tmp_path):
    a = write_vibrated(tmp_path / "a")
    b = write_vibrated(tmp_path / "b", seed=1, fs_shift=20.0)  # 20 dyn with W = 40 m g = 24.6 dyn
    bad = {r.name for r in comparison.compare_paths([a], [b]).rows if r.verdict == "disagree"}
    assert {"f_s(phi)", "fs_net", "F_right_y"} <= bad and "c(phi)" not in bad


def test_vibrated_against_unvibrated_is_bad_input(tmp_path):
    from tests.test_compare_runs import write_run
    a = write_vibrated(tmp_path / "a")
    b = str(write_run(tmp_path / "b", steps=2000))
    assert cli.main(["runs", a, b]) == 2
