"""The job layer of sweeps and the reproduction: restart skips finished runs, a diverging batch member fails
alone; and the quick reproduction writes every section of the report."""
import subprocess
import sys
from pathlib import Path

import pytest

from compare.execution.jobs import Job, execute
from compare.studies import STUDIES
from reference.outputs import read_meta

ROOT = Path(__file__).resolve().parents[1]
SMALL = {"box.n": 30, "box.width": 1.5, "run.steps": 1500, "run.sample_every": 100, "run.snapshot_every": 500,
         "observables.transient_steps": 500}


def test_restart_skips_finished_runs_and_a_diverging_member_fails_alone(tmp_path):
    good = [Job.make("reference", "lee1993", "asym-shear", s, SMALL, label="good") for s in (1, 2)]
    # sphere masses at dt = 5e-5 put the Hertz contacts beyond the Gear corrector's stability: the full
    # 150-disc box of seed 1 blows up within 1000 steps (measured; the reproduction reports it)
    bad = Job.make("reference", "lee1993", "asym-shear", 1, {"options.mass": "sphere", "run.steps": 1500,
                                                              "run.sample_every": 100, "run.snapshot_every": 500,
                                                              "observables.transient_steps": 500}, label="bad")
    assert len({j.run_dir(tmp_path) for j in good + [bad]}) == 3
    first = execute(good + [bad], tmp_path)
    assert [o.job for o in first.failed] == [bad]
    assert "run failed" in first.failed[0].message  # a blow-up, reported as such (exit 1, not bad input)
    assert all(j.done(tmp_path) for j in good)
    assert read_meta(bad.run_dir(tmp_path))["status"] == "failed"
    stamps = [(j.run_dir(tmp_path) / "meta.json").stat().st_mtime_ns for j in good]
    bad_stamp = (bad.run_dir(tmp_path) / "meta.json").stat().st_mtime_ns
    again = execute(good + [bad], tmp_path)
    assert [o.message for o in again.outcomes[:2]] == ["already complete"] * 2
    assert stamps == [(j.run_dir(tmp_path) / "meta.json").stat().st_mtime_ns for j in good]
    # the blow-up is deterministic: reported again from its run directory, not run again
    assert again.tasks_run == 0 and [o.job for o in again.failed] == [bad]
    assert "blew up in an earlier run" in again.failed[0].message and "BlowUp: " in again.failed[0].message
    assert (bad.run_dir(tmp_path) / "meta.json").stat().st_mtime_ns == bad_stamp


def test_both_engines_share_the_packing_of_a_scene_point(tmp_path):
    short = {"run.steps": 10, "observables.transient_steps": 5}
    ref = Job.make("reference", "lee1993", "asym-shear", 4, {"contact.side.mu": 3.0, **short})
    yade = Job.make("yade", "hertz-mindlin", "asym-shear", 4, {"contact.side.mu": 3.0, **short})
    longer = Job.make("reference", "lee1993", "asym-shear", 4, {"contact.side.mu": 3.0, **short, "run.steps": 99})
    other = Job.make("reference", "lee1993", "asym-shear", 4, {"contact.side.mu": 2.0, **short})
    assert ref.packing_file(tmp_path) == yade.packing_file(tmp_path) == longer.packing_file(tmp_path)
    assert other.packing_file(tmp_path) != ref.packing_file(tmp_path)
    assert len({ref.run_dir(tmp_path), yade.run_dir(tmp_path), longer.run_dir(tmp_path)}) == 3


@pytest.mark.yade
@pytest.mark.slow
def test_quick_reproduction_writes_every_section(tmp_path):
    result = subprocess.run([sys.executable, "-m", "compare", "reproduce", "--quick", "--out", str(tmp_path)],
                            cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    report = (tmp_path / "REPRODUCTION.md").read_text()
    for study in STUDIES:
        assert f"## {study.TITLE}" in report
    figures = list((tmp_path / "figures").glob("*.png"))
    assert len(figures) >= 12
    for link in [line.split("](")[1].rstrip(")") for line in report.splitlines() if line.startswith("![")]:
        assert (tmp_path / link).exists(), link
    # the runs of the report are complete run directories of both engines
    engines = {read_meta(p.parent)["engine"] for p in (tmp_path / "runs").rglob("meta.json")}
    assert engines == {"reference", "yade"}
