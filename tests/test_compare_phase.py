"""Comparison of vibrated runs: c(φ), f_s(φ) profiles and their cycle summaries, on synthetic run directories
(:func:`tests.support.runs.write_vibrated`)."""
import numpy as np
import pytest

from compare import cli
from compare.crossval import comparison
from tests.support.runs import write_run, write_vibrated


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
    rows = {r.name: r for r in comparison.compare_paths([a], [b]).rows}
    bad = {name for name, r in rows.items() if r.verdict == "disagree"}
    assert {"f_s(phi)", "fs_net"} <= bad and "c(phi)" not in bad
    # the time mean of the wall force: 8 cycles of a periodic force are too short a series for a reliable
    # block error (300 τ̂, compare/observables/stats.py), so it may stay undecided, but never agrees
    assert rows["F_right_y"].verdict in ("disagree", "inconclusive")


def test_vibrated_against_unvibrated_is_bad_input(tmp_path):
    a = write_vibrated(tmp_path / "a")
    b = str(write_run(tmp_path / "b", steps=2000))
    assert cli.main(["runs", a, b]) == 2
