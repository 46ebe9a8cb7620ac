"""compare.bench.suite (with bench_cases, bench_report): a tiny configuration writes bench.json / bench.md with the
expected keys (no timing assertions)."""
import argparse
import json

import pytest

from compare.bench import suite as bench, report as bench_report

ENTRY_KEYS = {"scene", "engine", "law", "N", "B", "steps", "wall_clock_s", "particle_steps_per_s"}


def tiny_args(out, only):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return parser.parse_args(["--out", str(out), "--only", only, "--scenes", "asym-shear", "--repeat", "1",
                              "--scale", "0.02", "--packing-mode", "lattice", "--packings", str(out / "pk")])


def read_result(out):
    result = json.loads((out / "bench.json").read_text())
    assert (out / "bench.md").read_text().startswith("# Benchmark results")
    for entry in result["cases"]:
        assert ENTRY_KEYS <= set(entry)
    return result


def test_reference_cases_are_written(tmp_path):
    rc = bench.main(tiny_args(tmp_path, "reference,batch,profile"))
    result = read_result(tmp_path)
    assert rc == 0, result["errors"]
    single = bench_report.find(result["cases"], "ref-single", "asym-shear")
    batch = bench_report.find(result["cases"], "ref-batch", bench_report.SWEEP)
    assert single["engine"] == "reference" and single["N"] == 150 and single["B"] == 1
    assert batch["B"] == 32 and batch["N"] == 150
    for entry in (single, batch):
        assert entry["wall_clock_s"] > 0 and entry["particle_steps_per_s"] > 0
    assert result["extra"]["profile"]["asym-shear"]["top"]


def test_unknown_group_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        bench.main(tiny_args(tmp_path, "nonsense"))


def test_ratios_and_targets_from_cases():
    def entry(name, scene, rate, wall=1.0, b=1):
        return {"case": name, "scene": scene, "particle_steps_per_s": rate, "wall_clock_s": wall, "B": b,
                "steps": 10}
    cases = [entry("ref-single", "vibrated-bottom", 2.0), entry("yade-native", "vibrated-bottom", 1.0),
             entry("sweep-ref", bench_report.SWEEP, 1.0, wall=2.0, b=32),
             entry("sweep-yade-batch", bench_report.SWEEP, 1.0, wall=10.0, b=32)]
    rat = {r["ratio"]: r["value"] for r in bench_report.ratios(cases)}
    assert rat["ref/yade-native (vibrated-bottom)"] == 2.0
    assert rat["sweep wall-clock ref/yade-batch"] == pytest.approx(0.2)
    status = {t["target"]: t["met"] for t in bench_report.targets(bench_report.ratios(cases))}
    assert status["ref/yade-native (vibrated-bottom) >= 1.0"] is True
    assert status["sweep wall-clock ref/yade-batch <= 0.5"] is True
    assert status["yade-lee/yade-native (asym-shear) >= 0.1"] is None  # no yade-lee case: not measured


@pytest.mark.yade
def test_yade_native_case_is_written(tmp_path):
    rc = bench.main(tiny_args(tmp_path, "yade"))
    result = read_result(tmp_path)
    assert rc == 0, result["errors"]
    yade = bench_report.find(result["cases"], "yade-native", "asym-shear")
    assert yade["engine"] == "yade" and yade["law"] == "hertz-mindlin" and yade["N"] == 150
    assert yade["wall_clock_s"] > 0 and yade["particle_steps_per_s"] > 0


def test_case_reports_median_min_max_and_load_of_given_times():
    from compare.bench.cases import case
    entry = case("x", "asym-shear", "e", "l", "i", 10, 2, 5, {"times": [4.0, 1.0, 2.0], "loadavg": [1.5, 2.5]}, "t")
    assert (entry["wall_clock_s"], entry["wall_clock_min_s"], entry["wall_clock_max_s"]) == (2.0, 1.0, 4.0)
    assert entry["particle_steps_per_s"] == 50.0 and entry["particle_steps_per_s_range"] == [25.0, 100.0]
    assert entry["loadavg"] == [1.5, 2.5] and entry["repeats"] == 3
    even = case("x", "s", "e", "l", "i", 1, 1, 1, {"times": [1.0, 2.0, 3.0, 10.0], "loadavg": [0, 0]}, "t")
    assert even["wall_clock_s"] == 2.5


def test_yade_ratios_come_from_the_medians_and_meet_their_targets():
    from compare.bench.cases import case
    def entry(name, scene, times):
        return case(name, scene, "yade", "l", "i", 100, 1, 1000, {"times": times, "loadavg": [0, 0]}, "t")
    cases = [entry("yade-bare", "asym-shear", [1.0, 1.0, 9.0]), entry("yade-native", "asym-shear", [1.0, 1.04, 0.5]),
             entry("yade-lee", "asym-shear", [8.0, 9.0, 10.0]),
             entry("yade-bare", "vibrated-bottom", [1.0, 1.0, 1.0]), entry("yade-native", "vibrated-bottom", [1.2] * 3)]
    rat = {r["ratio"]: r["value"] for r in bench_report.ratios(cases)}
    assert rat["yade-native/yade-bare (asym-shear)"] == pytest.approx(1.0)     # medians, not the outliers
    assert rat["yade-lee/yade-native (asym-shear)"] == pytest.approx(1.0 / 9.0)
    assert rat["yade-native/yade-bare (vibrated-bottom)"] == pytest.approx(1.0 / 1.2)
    status = {t["target"]: t["met"] for t in bench_report.targets(bench_report.ratios(cases))}
    assert status["yade-native/yade-bare (asym-shear) >= 0.95"] is True
    assert status["yade-native/yade-bare (vibrated-bottom) >= 0.95"] is False
    assert status["yade-lee/yade-native (asym-shear) >= 0.1"] is True


def test_scaling_flatness_is_relative_to_n_1000():
    from compare.bench.cases import relative_costs, scaling_spec
    rows = relative_costs([{"N": n, "us_per_particle_step": c} for n, c in
                           ((150, 0.5), (1000, 1.0), (20000, 1.29), (100000, 1.31))])
    assert [r["relative_cost"] for r in rows] == [0.5, 1.0, 1.29, 1.31]
    assert [r["flat"] for r in rows] == [None, True, True, False]
    big = scaling_spec(100000, {"scaling_particle_steps": 1_500_000, "scaling_settle": 2000})
    assert big["width"] == 1250.0 and big["steps"] == 300 and big["settle"] == 200


def test_yade_bare_refuses_bad_input_in_one_line(tmp_path):
    import subprocess
    from compare.execution.jobs import PYTHON, ROOT
    for args, word in ((["asym-shear", str(tmp_path / "none.npz"), "10"], "not a readable packing file"),
                       (["nonsense", str(tmp_path / "none.npz"), "10"], "unknown scene"),
                       (["asym-shear", str(tmp_path / "none.npz"), "0"], "positive integer"),
                       (["asym-shear"], "usage")):
        r = subprocess.run([PYTHON, "-m", "yade_scenes.bare", *args], cwd=ROOT, capture_output=True, text=True)
        assert r.returncode == 2 and word in r.stderr and r.stdout == "", r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
