"""The cost of YADE's exact-Eq. (1) hook against the native law: one measured file (compare/bench/measured.json),
written by the benchmark, read through compare.measured.hook_cost by the scheduler, xval and the reproduction."""
import argparse
import json
import re
from pathlib import Path

import pytest

from compare import measured
from compare.bench import suite
from compare.execution import jobs

ROOT = Path(__file__).resolve().parents[1]


def test_committed_file_tells_the_ratios_of_benchmarks_md():
    """The committed numbers are those of the committed report (to the digits it prints)."""
    text = (ROOT / "compare" / "BENCHMARKS.md").read_text()
    printed = dict(re.findall(r"\| yade-lee/yade-native \(([\w-]+)\) \| ([0-9.]+) \|", text))
    assert printed, "BENCHMARKS.md has no yade-lee/yade-native ratio"
    for scene, value in printed.items():
        assert f"{measured.hook_cost(scene).ratio:.3g}" == value
    assert set(printed) == set(measured.read()["scenes"])


def test_a_scene_not_measured_gets_the_costliest_measured_one():
    costs = {s: measured.hook_cost(s) for s in measured.read()["scenes"]}
    worst = max(costs.values(), key=lambda c: c.slowdown)
    assert measured.hook_cost("mono-shear") == worst == measured.hook_cost(None)
    assert all(c.slowdown > 1 and c.hook < c.native for c in costs.values())


def case(name, scene, rate, n=150):
    return {"case": name, "scene": scene, "N": n, "steps": 100, "repeats": 3, "loadavg": [1.0, 1.1],
            "particle_steps_per_s": rate}


def test_record_writes_the_scenes_measured_and_keeps_the_others(tmp_path):
    path = tmp_path / "measured.json"
    machine = {"cpu": "cpu", "cores": 2}
    assert measured.record([case("yade-native", "asym-shear", 2e6)], machine, path) == []  # no hook case
    assert not path.exists()
    assert measured.record([case("yade-native", "asym-shear", 2e6), case("yade-lee", "asym-shear", 2.5e5)],
                           machine, path) == ["asym-shear"]
    assert measured.record([case("yade-native", "vibrated-bottom", 3e6, 800),
                            case("yade-lee", "vibrated-bottom", 3e5, 800)], machine, path) == ["vibrated-bottom"]
    assert measured.hook_cost("asym-shear", path).ratio == pytest.approx(0.125)
    assert measured.hook_cost("vibrated-bottom", path).slowdown == pytest.approx(10.0)
    assert set(json.loads(path.read_text())["scenes"]) == {"asym-shear", "vibrated-bottom"}


@pytest.mark.parametrize("extra, committed", [([], True), (["--quick"], False), (["--scale", "0.5"], False),
                                              (["--repeat", "1"], False), (["--packing-mode", "lattice"], False)])
def test_only_a_full_size_bench_rewrites_the_committed_file(tmp_path, extra, committed):
    parser = argparse.ArgumentParser()
    suite.add_arguments(parser)
    cfg = suite.config_from(parser.parse_args(["--out", str(tmp_path), *extra]))
    assert Path(cfg["measured_file"]) == (measured.MEASURED if committed else tmp_path / "measured.json")


def test_the_scheduler_weighs_a_hook_run_by_the_measured_slowdown():
    hook = jobs.Job.make("yade", "lee1993", "asym-shear", 1)
    native = jobs.Job.make("yade", "hertz-mindlin", "asym-shear", 1)
    assert jobs.task_cost([hook]) / jobs.task_cost([native]) == pytest.approx(
        measured.hook_cost("asym-shear").slowdown)


def test_xval_all_caps_the_hook_by_its_measured_speed():
    from compare.crossval import presets
    cost = measured.hook_cost("asym-shear")
    assert presets.hook_minutes("asym-shear", 4, 600000, 150) == pytest.approx(4 * 600000 * 150 / cost.hook / 60)
    slow = next(p for p in presets.PRESETS if p.label == "asym-shear, v_s = 0.2")
    assert f"~{600000 * 150 / cost.hook / 60:.0f} CPU-min a seed" in slow.note
