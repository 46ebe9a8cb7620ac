"""A study declares its runs once (compare.studies.shared.plan): the reproduction runs the plan's jobs and the
analysis reads only the runs of that plan. Before, each study's ``analyse(ctx)`` built its jobs again and read
them with ``common.load(ctx, job)``, which returned None for any job, declared or not: a job rebuilt with other
overrides than the ones ``jobs(quick)`` ran showed, silently, as a missing run ("—") in the report. Now asking
for a run the plan does not declare raises :class:`UndeclaredRun`, and the reproduction stops on it."""
import argparse
import types

import pytest

from compare import reproduce
from compare.execution.jobs import Job
from compare.studies import BEYOND, STUDIES, fig1b_wall_friction
from compare.studies.shared import sweeps
from compare.studies.shared.common import job
from compare.studies.shared.plan import Plan, Runs, UndeclaredRun


def test_runs_answer_only_for_declared_keys(tmp_path):
    a1, a2 = job("reference", "asym-shear", 1), job("reference", "asym-shear", 2)
    plan = Plan.of([("a", a1), ("a", a2), ("b", job("reference", "sym-shear", 1))])
    runs = Runs(plan, tmp_path)
    assert runs.keys() == ["a", "b"] and runs.jobs("a") == [a1, a2] and plan.jobs[:2] == [a1, a2]
    assert runs.of("a") == [] and runs.missing == [a1, a2]  # declared, not run: missing, as before
    assert runs.failures("a") == [] and runs.refused("a") is None
    with pytest.raises(UndeclaredRun, match="'c'.*declared: 'a', 'b'"):
        runs.of("c")
    for ask in (runs.jobs, runs.failures, runs.refused):
        with pytest.raises(UndeclaredRun):
            ask(("reference", "mu_pw=0.6"))


def test_a_refused_run_is_declared_but_never_runs(tmp_path):
    unstable = job("reference", "asym-shear", 1, {"run.dt": 1.0})
    plan = Plan.of([("ok", job("reference", "asym-shear", 1)), ("unstable", unstable)], check=True)
    assert [key for key, _ in plan.entries] == ["ok"] and plan.refused[0][:2] == ("unstable", unstable)
    runs = Runs(plan, tmp_path)
    assert runs.keys() == ["ok"] and runs.of("unstable") == [] and runs.refused("unstable")
    assert (plan + Plan.of([("b", unstable)])).jobs == plan.jobs + [unstable]


def test_every_study_declares_distinct_jobs():
    for study in STUDIES + BEYOND:
        for quick in (True, False):
            jobs = study.plan(quick).jobs
            assert jobs and all(isinstance(j, Job) for j in jobs) and len(set(jobs)) == len(jobs), study.__name__


def test_a_sweep_study_shows_every_declared_point_even_without_runs(tmp_path):
    est = sweeps.estimates(Runs(fig1b_wall_friction.plan(True), tmp_path))
    assert {e: sorted(points) for e, points in est.items()} == {"reference": ["mu_pw=0.5", "mu_pw=5.0"],
                                                                 "yade-hm": ["mu_pw=0.5", "mu_pw=5.0"]}
    assert all(v["seeds"] == 0 and v["long"] is None for points in est.values() for v in points.values())


def fake_study(asked):
    """A study that declares one run and whose analysis reads the runs under ``asked``."""
    return types.SimpleNamespace(
        __name__="compare.studies.fake", TITLE="fake",
        plan=lambda quick: Plan.of([(("reference", "mu_pw=0.5"), job("reference", "asym-shear", 1))]),
        analyse=lambda ctx, runs: f"{len(runs.of(asked))} runs")


def run_reproduce(tmp_path, monkeypatch, study):
    monkeypatch.setitem(reproduce.REPORTS, "paper", ([study],) + reproduce.REPORTS["paper"][1:])
    monkeypatch.setattr(reproduce, "execute", lambda jobs, out, workers, log: types.SimpleNamespace(failed=[]))
    monkeypatch.setattr(reproduce, "header", lambda *args: "")
    args = argparse.Namespace(out=tmp_path / "out", report_dir=None, only=None, report="paper", quick=True, workers=1)
    return reproduce.reproduce(args)


def test_a_study_asking_for_an_undeclared_run_stops_the_reproduction(tmp_path, monkeypatch):
    assert run_reproduce(tmp_path, monkeypatch, fake_study(("reference", "mu_pw=0.5"))) == 0
    assert "0 runs" in (tmp_path / "out" / "REPRODUCTION.md").read_text()  # declared, not run: shown as missing
    with pytest.raises(UndeclaredRun, match="mu_pw=0.6"):
        run_reproduce(tmp_path, monkeypatch, fake_study(("reference", "mu_pw=0.6")))


def test_a_section_lists_the_failed_runs_of_its_own_plan(tmp_path, monkeypatch):
    """A failed run shows '—' in its study's table; the study's section says which run and why (as the header
    does for the whole report), and another study's section does not."""
    study = fake_study(("reference", "mu_pw=0.5"))
    other = types.SimpleNamespace(__name__="compare.studies.other", TITLE="other",
                                  plan=lambda quick: Plan.of([("x", job("reference", "sym-shear", 7))]),
                                  analyse=lambda ctx, runs: "other table")
    failed = types.SimpleNamespace(job=job("reference", "asym-shear", 1), message="run x: seed 1: overlap of 5 radii")
    monkeypatch.setitem(reproduce.REPORTS, "paper", ([study, other],) + reproduce.REPORTS["paper"][1:])
    monkeypatch.setattr(reproduce, "execute", lambda jobs, out, workers, log: types.SimpleNamespace(failed=[failed]))
    monkeypatch.setattr(reproduce, "header", lambda *args: "")
    args = argparse.Namespace(out=tmp_path / "out", report_dir=None, only=None, report="paper", quick=True, workers=1)
    assert reproduce.reproduce(args) == 0
    fake, rest = (tmp_path / "out" / "REPRODUCTION.md").read_text().split("## other")
    assert ("1 run(s) of this section failed and are left out of it:\n- reference/lee1993 asym-shear `base` seed 1: "
            "overlap of 5 radii") in fake
    assert "failed" not in rest
