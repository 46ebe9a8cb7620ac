"""A cross-validation's report tells the truth about its packings: how long making them took and which files they
are. The packings go through the real job runner (compare.execution.jobs.execute) with a packing command that
only sleeps and writes the file; the runs and their comparison are stood in for, so no engine runs."""
import re
import sys
from pathlib import Path

import pytest

from compare.crossval import comparison, figures, xval
from compare.execution import jobs

PACKING_SLEEP_S = 1.3  # each stand-in packing takes this long: the report (whole seconds) must show >= 1 s


def empty_table(*_args, **_kwargs):
    return comparison.Comparison("A", "B", [], "steps 0-1", [])


@pytest.fixture
def report_of_slow_packings(monkeypatch, tmp_path):
    """cross_validate of 2 seeds whose packings take PACKING_SLEEP_S each (one at a time); (out, report text)."""
    def pack_command(job, root):
        code = f"import sys, time; time.sleep({PACKING_SLEEP_S}); open(sys.argv[1], 'wb').close()"
        return [sys.executable, "-c", code, str(job.packing_file(root))]
    monkeypatch.setattr(jobs, "pack_command", pack_command)
    monkeypatch.setattr(jobs, "tasks", lambda todo, root, batch_size=None: [])  # no runs
    monkeypatch.setattr(comparison, "load_runs", lambda paths: [comparison.Run(Path(p), {"seed": 1}, {})
                                                               for p in paths])
    monkeypatch.setattr(comparison, "compare_sets", empty_table)
    monkeypatch.setattr(comparison, "compare_trajectories", lambda a, b: None)
    monkeypatch.setattr(figures, "configurations", lambda runs, labels, path: path)
    monkeypatch.setattr(figures, "heap_angle_series", lambda sets, path: path)
    out = tmp_path / "x"
    xval.cross_validate("asym-shear", out, "hertz-mindlin", seeds=2, quick=True, parallel=1)
    return out, (out / "report.md").read_text()


def test_report_gives_the_time_spent_on_packings(report_of_slow_packings):
    _, text = report_of_slow_packings
    seconds = int(re.search(r"wall-clock: packings (\d+) s", text).group(1))
    assert seconds >= 2 * PACKING_SLEEP_S - 1, text  # two packings one after the other


def test_report_names_the_packing_files_that_exist(report_of_slow_packings):
    out, text = report_of_slow_packings
    named = re.search(r"- packings: `([^`]+)`", text).group(1)
    made = sorted((out / "packings").glob("*.npz"))
    assert len(made) == 2
    assert sorted(out.glob(named.replace("<seed>", "*"))) == made, text


def test_packing_text_lists_files_that_do_not_share_one_pattern(tmp_path):
    from compare.crossval.report import packing_text
    same = [tmp_path / "packings" / f"abc-s{s}.npz" for s in (1, 2)]
    assert packing_text(same, [1, 2], tmp_path / "law") == "`../packings/abc-s<seed>.npz`"
    mixed = [tmp_path / "packings" / "abc-s1.npz", tmp_path / "packings" / "def-s2.npz"]
    assert packing_text(mixed, [1, 2], tmp_path) == "`packings/abc-s1.npz`, `packings/def-s2.npz`"
