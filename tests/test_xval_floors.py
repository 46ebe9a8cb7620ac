"""The physical floors of compare/crossval/tolerances.py on synthetic runs, in the units of their derivation (fractions of
the weight W): a difference that matters (1.5x the derived floor) disagrees, one that does not (half of it)
agrees, though both are many standard errors large, so the floor, not the noise, decides.

The planted sizes are fixed fractions of W, not read from the tolerances: a floor 3x lower than derived (the
earlier 0.02 W of the wall forces) makes the half-floor plant disagree, one 1.5x higher lets the 1.5-floor plant
agree; either fails these tests.
"""
import pytest

from compare.crossval import comparison
from tests.support.runs import write_run, write_vibrated

FX = 300.0  # dyn: the synthetic runs' mean horizontal wall force (tests/support/runs.py)


def rows_named(a, b, names):
    c = comparison.compare_paths([a], [b])
    return {r.name: r for r in c.rows if r.name in names}


def weight_of(path) -> float:
    return comparison.total_weight(comparison.load_runs([path])[0])


@pytest.mark.parametrize("shift, expected", ((0.15, "disagree"), (0.05, "agree")))
def test_wall_force_floor(tmp_path, shift, expected):
    """F_left_x and F_right_x moved by shift · W (W = 30 discs' weight; derived floor 0.1 W)."""
    a = str(write_run(tmp_path / "a"))
    b = str(write_run(tmp_path / "b", seed=1, fx=FX + shift * weight_of(a)))
    rows = rows_named(a, b, ("F_left_x", "F_right_x"))
    for r in rows.values():
        assert abs(r.difference) > 3 * r.se_combined, "the plant must be significant for the floor to matter"
        assert r.verdict == expected, comparison.format_table(comparison.compare_paths([a], [b]))


@pytest.mark.parametrize("shift, expected", ((0.075, "disagree"), (0.025, "agree")))
def test_net_shear_force_floor(tmp_path, shift, expected):
    """f_s(φ) moved by shift · W over the whole cycle: fs_net (24 cycles, W = 40 discs' weight; floor 0.05 W)."""
    a = write_vibrated(tmp_path / "a", cycles=24)
    b = write_vibrated(tmp_path / "b", seed=1, cycles=24, fs_shift=shift * weight_of(a))
    r = rows_named(a, b, ("fs_net",))["fs_net"]
    assert abs(r.difference) > 3 * r.se_combined
    assert r.verdict == expected, comparison.format_table(comparison.compare_paths([a], [b]))
