"""Comparison logic on synthetic run directories written with reference.outputs.Recorder (no YADE needed;
:func:`tests.support.runs.write_run`)."""
import math

import numpy as np
import pytest

from compare import cli
from compare.crossval import comparison
from compare.crossval import decision as dc
from compare.crossval import tolerances as tol
from reference.outputs import Recorder
from reference.scenes import load_scene
from tests.support.runs import SHEAR_N, SHEAR_RADIUS, tilted_layer, write_run

@pytest.fixture
def runs(tmp_path):
    def make(name, **kw):
        return str(write_run(tmp_path / name, **kw))
    return make


def test_identical_runs_agree(runs, capsys):
    a, b = runs("a"), runs("b")
    assert cli.main(["runs", a, b]) == 0
    out = capsys.readouterr().out
    assert "heap_angle" in out and "all agree" in out


def test_observed_theta_is_the_constructed_slope(runs):
    (run,) = comparison.load_runs([runs("a", noise=0.0)])
    assert comparison.observe_run(run)["heap_angle"].mean == pytest.approx(20.0, abs=1e-6)


def test_theta_shifted_by_five_degrees_disagrees(runs, capsys):
    a, b = runs("a"), runs("b", theta=25.0)
    assert cli.main(["runs", a, b]) == 1
    c = comparison.compare_paths([a], [b])
    row = next(r for r in c.rows if r.name == "heap_angle")
    assert not row.ok and row.difference == pytest.approx(-5.0, abs=0.3)
    assert all(r.ok for r in c.rows if r.name != "heap_angle")
    assert "DISAGREE in heap_angle" in capsys.readouterr().out


def test_theta_shifted_within_the_floor_agrees(runs):
    c = comparison.compare_paths([runs("a")], [runs("b", theta=21.0, seed=1)])
    assert next(r for r in c.rows if r.name == "heap_angle").ok


def test_incomplete_run_exits_2_with_message(runs, tmp_path, capsys):
    a = runs("a")
    scene = load_scene("asym-shear", {"box.n": SHEAR_N})
    rec = Recorder(tmp_path / "killed", {"engine": "synthetic", "law": "lee1993", "options": {}, "integrator": {},
                                         "scene": scene, "seed": 1, "steps": 10, "dt": 5e-5}, SHEAR_RADIUS)
    rec.start()  # never finished: status 'running'
    assert cli.main(["runs", a, str(tmp_path / "killed")]) == 2
    err = capsys.readouterr().err
    assert "not complete" in err and "killed" in err


def test_failed_and_missing_runs_exit_2(runs, tmp_path, capsys):
    scene = load_scene("asym-shear", {"box.n": SHEAR_N})
    rec = Recorder(tmp_path / "failed", {"engine": "synthetic", "law": "lee1993", "options": {}, "integrator": {},
                                         "scene": scene, "seed": 1, "steps": 10, "dt": 5e-5}, SHEAR_RADIUS)
    rec.start()
    rec.fail("BlowUp: test")
    assert cli.main(["runs", runs("a"), str(tmp_path / "failed")]) == 2
    assert "failed" in capsys.readouterr().err
    assert cli.main(["runs", runs("b"), str(tmp_path / "nothing")]) == 2
    assert cli.main(["runs", runs("c")]) == 2


def test_sets_of_seeds_inconclusive_agree_and_disagree(runs, capsys):
    """3 seeds spread by 1.2° a side, 0.5° apart: se_c = 0.98° with ~4 dof, so the equivalence bound 0.5 + t_0.95
    se_c = 2.6° exceeds the 2° floor: inconclusive (exit 3), though a set 10° away disagrees (exit 1; with 4 dof
    and 10 rows Holm needs t > 8.6). 6 seeds spread by 0.1°: every row decided, agree (exit 0)."""
    a = [runs(f"a{k}", theta=20.0 + 1.2 * (k - 1), seed=k) for k in range(3)]
    b = [runs(f"b{k}", theta=20.5 + 1.2 * (k - 1), seed=10 + k) for k in range(3)]
    c = [runs(f"c{k}", theta=30.0 + 1.2 * (k - 1), seed=20 + k) for k in range(3)]
    assert cli.main(["runs", "--a", *a, "--b", *b]) == 3
    assert "INCONCLUSIVE in heap_angle" in capsys.readouterr().out
    assert cli.main(["runs", "--a", *a, "--b", *c]) == 1
    cmp = comparison.compare_paths(a, b)
    theta = next(r for r in cmp.rows if r.name == "heap_angle")
    # seed mean 20 ± se from the spread 1.2: s/√3
    assert theta.a == pytest.approx(20.0, abs=0.1)
    assert theta.a_se == pytest.approx(1.2 / math.sqrt(3), rel=0.15)
    assert theta.verdict == "inconclusive" and theta.bound > tol.HEAP_ANGLE.floor
    # 6 seeds a side: the wall forces' noise (3 dyn per sample) is then decided against 0.1 W = 11.5 dyn too
    tight_a = [runs(f"ta{k}", theta=20.0 + 0.1 * (k - 2.5), seed=30 + k) for k in range(6)]
    tight_b = [runs(f"tb{k}", theta=20.5 + 0.1 * (k - 2.5), seed=40 + k) for k in range(6)]
    assert cli.main(["runs", "--a", *tight_a, "--b", *tight_b]) == 0


def test_wall_force_difference_is_caught(runs):
    c = comparison.compare_paths([runs("a")], [runs("b", fx=400.0)])
    bad = {r.name for r in c.rows if not r.ok}
    assert bad == {"F_left_x", "F_right_x"}


def test_scene_and_model_differences_are_classified(runs):
    a = comparison.load_runs([runs("a")])[0]
    b = comparison.load_runs([runs("b", meta={"law": "hertz-mindlin", "engine": "yade"})])[0]
    kinds = dict((t.split()[0], k) for k, t in comparison.differences(a.meta, b.meta))
    assert kinds == {"law": "model", "engine": "engine"}


def test_different_disc_numbers_are_bad_input(runs, tmp_path):
    scene = load_scene("asym-shear", {"box.n": 10, "run.steps": 100, "observables.transient_steps": 0})
    rec = Recorder(tmp_path / "small", {"engine": "s", "law": "lee1993", "options": scene["options"],
                                        "integrator": {"name": "leapfrog"}, "scene": scene, "seed": 1, "steps": 100,
                                        "dt": 5e-5}, np.full(10, 0.05))
    rec.start()
    for step in (0, 100):
        rec.sample(step, step * 5e-5, math.nan, np.zeros((3, 2)) + [[0, 0], [3, 0], [0, 0]], np.zeros((3, 2)), 5, 0.0)
    rec.snapshot(0, tilted_layer(10)[:10], np.zeros((10, 2)))
    rec.finish(100)
    assert cli.main(["runs", runs("a"), str(tmp_path / "small")]) == 2


def test_trajectory_comparison(runs, tmp_path):
    a = comparison.load_runs([runs("a", noise=0.0)])[0]
    same = comparison.load_runs([runs("b", noise=0.0)])[0]
    c = comparison.compare_trajectories(a, same)
    assert c.agree and c.rows[0].a == 0.0
    moved = comparison.load_runs([runs("c", noise=0.0, theta=20.05)])[0]  # tilted by 0.05°: up to 1.3e-3 cm
    early = moved.series["snap_step"] <= 1000  # the same trajectory up to the default horizon, tilted after it
    moved.series["snap_pos"][early] = a.series["snap_pos"][early]
    assert comparison.compare_trajectories(a, moved).agree
    c = comparison.compare_trajectories(a, moved, horizon=20000)
    assert not c.rows[0].ok and c.rows[0].a == pytest.approx(1.5 * (math.tan(math.radians(20.05))
                                                                   - math.tan(math.radians(20.0))), rel=0.05)
    other = comparison.load_runs([runs("d", noise=0.0, theta=30.0)])[0]
    with pytest.raises(comparison.BadInput, match="same packing"):
        comparison.compare_trajectories(a, other)


def test_floors_and_one_row_through_the_rule():
    a = comparison.Value(22.5, 0.3, 8, unit="deg")
    b = comparison.Value(20.0, 0.4, 8, unit="deg")
    row = comparison.compare_values("heap_angle", a, b, 1.0)
    assert row.se_combined == pytest.approx(0.5) and row.threshold == tol.HEAP_ANGLE.floor
    assert row.verdict == "disagree" and row.dof == pytest.approx(dc.welch_dof(0.3, 0.4, 7, 7))
    assert row.bound == pytest.approx(2.5 + dc.t_quantile(1 - dc.ALPHA_EQUIVALENCE, row.dof) * 0.5)
    assert row.detectable == pytest.approx(dc.detectable(0.5, row.dof, dc.ALPHA_FAMILY))
    assert tol.WALL_FORCE.threshold(weight=1000.0) == pytest.approx(100.0)
    assert tol.KINETIC_ENERGY.threshold(magnitude=5.0) == pytest.approx(0.5)
    with pytest.raises(ValueError):
        tol.WALL_FORCE.threshold()


def test_trajectory_tolerances_sit_between_engine_and_parameter_signals():
    assert tol.geometric_tolerance(tol.SIGNAL_POSITION) < tol.POSITION < tol.SIGNAL_POSITION / 10
    assert tol.geometric_tolerance(tol.SIGNAL_FORCE) < tol.TRAJECTORY_FORCE < tol.SIGNAL_FORCE / 10


def test_a_paired_table_says_whether_its_dropped_packings_are_like_the_kept_ones(runs):
    """B's run on packing p3 failed, so the paired table drops A's run there; the selection check reads A's heap
    angle on p3 against A's kept runs: a packing of another heap (30° against 20°) shows as many se, one like the
    others as a fraction of one; an unpaired table (no packings recorded) has no check."""
    def side(name, thetas):
        return [runs(f"{name}{k}", theta=t, seed=k, noise=0.3, meta={"packing": {"hash": f"p{k}"}})
                for k, t in enumerate(thetas)]
    b = side("b", [20.0, 20.5, 19.5])
    for last, other_heap in ((30.0, True), (20.0, False)):
        a = side(f"a{int(last)}-", [20.0, 20.5, 19.5, last])
        c = comparison.compare_paths(a, b)
        assert c.pairing == "paired on 3 packings (1 run(s) without a partner dropped)"
        (line,) = c.selection
        assert line.startswith("Selection check: A's heap_angle on the 1 packing(s) dropped ")
        assert " on the 3 kept (difference " in line
        size = float(line.rsplit("(difference ", 1)[1].split(", ")[1].split(" se")[0])
        assert (size > 5.0) if other_heap else (abs(size) < 2.0), line
    assert comparison.compare_paths([runs("u1"), runs("u2", seed=1)], [runs("u3", seed=2)]).selection == []
