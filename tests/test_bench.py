"""compare.bench (with bench_cases, bench_report): a tiny configuration writes bench.json / bench.md with the
expected keys (no timing assertions)."""
import argparse
import json

import pytest

from compare import bench, bench_report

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
    assert status["ref/yade-lee (asym-shear) >= 30.0"] is None


@pytest.mark.yade
def test_yade_native_case_is_written(tmp_path):
    rc = bench.main(tiny_args(tmp_path, "yade"))
    result = read_result(tmp_path)
    assert rc == 0, result["errors"]
    yade = bench_report.find(result["cases"], "yade-native", "asym-shear")
    assert yade["engine"] == "yade" and yade["law"] == "hertz-mindlin" and yade["N"] == 150
    assert yade["wall_clock_s"] > 0 and yade["particle_steps_per_s"] > 0
