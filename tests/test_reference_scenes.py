"""Scene files, packings, neighbour lists, run outputs and the reference CLI."""
import json
from functools import partial

import numpy as np
import pytest

from reference import packing
from reference.contacts import NeighbourList
from reference.engine import run
from reference.outputs import RunIncomplete, load_run
from reference.scenes import SceneError, list_presets, load_scene, load_sweep, parse_override, sweep_runs
from tests.support.cli import run_module

PAPER_PRESETS = {"asym-shear", "sym-shear", "vibrated-bottom", "vibrated-box", "mono-shear"}
SMALL = {"box.n": 30, "box.width": 1.5, "run.steps": 200, "run.sample_every": 20, "run.snapshot_every": 100,
         "observables.transient_steps": 0}


def test_every_paper_scenario_is_a_preset_with_the_papers_parameters():
    assert PAPER_PRESETS <= set(list_presets())
    asym = load_scene("asym-shear")
    assert asym["contact"]["particle"] == {"kn": 1e6, "ks": 1e4, "gn": 1e3, "gs": 0.0, "mu": 0.2}
    assert asym["contact"]["side"] == {"kn": 2e6, "ks": 1e4, "gn": 5e2, "gs": 0.0, "mu": 5.0}
    assert asym["contact"]["bottom"]["mu"] == 0.2
    assert asym["walls"]["right"]["velocity"] == [0.0, 0.2] and asym["walls"]["left"]["velocity"] == [0.0, -0.2]
    vib = load_scene("vibrated-bottom")
    assert (vib["box"]["width"], vib["box"]["n"]) == (10.0, 800)
    assert vib["walls"]["bottom"]["amplitude"] == [0.0, 0.19] and vib["walls"]["bottom"]["frequency"] == 20.0
    assert vib["contact"]["side"]["mu"] == 3.0 and vib["contact"]["side"]["ks"] == 1e6
    assert vib["contact"]["particle"]["mu"] == 0.5 and vib["contact"]["particle"]["ks"] == 5e4
    assert load_scene("vibrated-box")["walls"]["left"]["motion"] == "sine"
    assert load_scene("sym-shear")["walls"]["left"]["velocity"] == [0.0, -1.0]


def test_sweeps_expand_to_valid_scenes():
    mu_pp = load_sweep("sweep-mu-pp")
    readings = {run["overrides"]["contact.side.mu"] for run in sweep_runs(mu_pp)}
    assert readings == {0.2, 5.0}  # both readings of the printed μ_pw
    mu_pw = sweep_runs(load_sweep("sweep-mu-pw"))
    assert {r["overrides"]["contact.bottom.mu"] for r in mu_pw} == {0.0}
    v_s = sweep_runs(load_sweep("sweep-v-s"))
    assert min(r["overrides"]["walls.right.velocity"][1] for r in v_s) == 0.1
    assert max(r["overrides"]["walls.right.velocity"][1] for r in v_s) == 10.0


@pytest.mark.parametrize("override, fragment", [
    ({"contact.side.muu": 1.0}, "contact.side.muu"),
    ({"contact.side.mu": -1.0}, "contact.side.mu"),
    ({"box.n": 2.5}, "box.n"),
    ({"walls.bottom.motion": "wobble"}, "walls.bottom.motion"),
    ({"walls.left.velocity": [1.0]}, "walls.left.velocity"),
    ({"options.normal": "maybe"}, "options.normal"),
    ({"contact": 3}, "contact"),
])
def test_bad_values_are_errors_naming_the_key(override, fragment):
    with pytest.raises(SceneError, match=fragment.replace(".", r"\.")):
        load_scene("asym-shear", override)


def test_scene_file_unknown_key_is_named(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\n[box]\nwidth = 2.0\nheigth = 3.0\n')
    with pytest.raises(SceneError, match=r"box\.heigth"):
        load_scene(str(path))


def test_override_values_are_read_as_toml():
    assert parse_override("walls.left.velocity=[0, -1.5]") == ("walls.left.velocity", [0, -1.5])
    assert parse_override("options.normal=clamped") == ("options.normal", "clamped")
    assert parse_override("box.n=40") == ("box.n", 40)


def test_neighbour_list_finds_exactly_the_near_pairs_and_carries_history():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 5, (400, 2))
    radius = rng.uniform(0.05, 0.15, 400)
    nl = NeighbourList(radius, skin=0.02)
    nl.build(pos)
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d < radius[:, None] + radius[None, :] + 0.02, k=1))
    assert np.array_equal(np.sort(i * 400 + j), nl.keys)
    values = nl.keys.astype(float)
    old = nl.keys.copy()
    nl.build(pos + rng.normal(0, 0.01, pos.shape))
    carried = nl.carry(old, values)
    common = np.isin(nl.keys, old)
    assert np.array_equal(carried[common], nl.keys[common].astype(float))
    assert np.all(carried[~common] == 0)


def test_same_seed_same_packing_and_series(tmp_path):
    scene = load_scene("asym-shear", SMALL)
    first, second = packing.make_packing(scene, 7), packing.make_packing(scene, 7)
    assert np.array_equal(first["pos"], second["pos"]) and np.array_equal(first["radius"], second["radius"])
    assert not np.array_equal(first["pos"], packing.make_packing(scene, 8)["pos"])
    assert first["ke_per_particle"] < scene["packing"]["ke_per_particle"]
    for name in ("a", "b"):
        run(scene, first["radius"], first["pos"], first["vel"], tmp_path / name, seed=7)
    (_, a), (_, b) = load_run(tmp_path / "a"), load_run(tmp_path / "b")
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def test_packing_file_round_trip_and_mismatch(tmp_path):
    scene = load_scene("asym-shear", SMALL)
    made = packing.make_packing(scene, 1)
    digest = packing.save_packing(tmp_path / "p.npz", made)
    loaded = packing.load_packing(tmp_path / "p.npz", scene)
    assert loaded["hash"] == digest and np.array_equal(loaded["pos"], made["pos"])
    assert packing.contact_free(*packing.insert_random(scene, np.random.default_rng(1)))
    with pytest.raises(packing.PackingError, match="box.n"):
        packing.load_packing(tmp_path / "p.npz", load_scene("asym-shear", {**SMALL, "box.n": 31}))


def test_run_directory_schema_and_incomplete_runs(tmp_path):
    scene = load_scene("vibrated-bottom", {**SMALL, "box.width": 2.0, "run.sample_every": 25})
    made = packing.make_packing(scene, 2)
    meta = run(scene, made["radius"], made["pos"], made["vel"], tmp_path / "r", seed=2)
    for key in ("engine", "engine_version", "law", "options", "integrator", "scene", "seed", "steps", "dt",
                "wall_clock_s", "particle_steps_per_s", "status"):
        assert key in meta
    assert meta["integrator"]["corrector"][0] == pytest.approx(3 / 16)
    _, series = load_run(tmp_path / "r")
    t = len(series["t"])
    assert t == 200 // 25 + 1
    assert series["wall_pos"].shape == (t, 3, 2) and series["wall_force"].shape == (t, 3, 2)
    assert series["snap_pos"].shape == (3, 30, 2) and series["radius"].shape == (30,)
    assert np.all(np.isfinite(series["phase"]))
    meta_path = tmp_path / "r" / "meta.json"
    stale = json.loads(meta_path.read_text())
    stale["status"] = "running"
    meta_path.write_text(json.dumps(stale))
    with pytest.raises(RunIncomplete, match="not complete"):
        load_run(tmp_path / "r")


cli = partial(run_module, "reference")


def test_cli_list_and_bad_input_exit_2_write_nothing(tmp_path):
    listing = cli("list")
    assert listing.returncode == 0
    assert {line.split("\t")[0] for line in listing.stdout.splitlines()} >= PAPER_PRESETS | {"sweep-mu-pw"}
    for bad in (["run", "no-such-scene", "--out", str(tmp_path / "x")],
                ["run", "asym-shear", "--set", "contact.side.muu=1", "--out", str(tmp_path / "x")],
                ["run", "asym-shear", "--set", "box.n=-3", "--out", str(tmp_path / "x")],
                ["run", "asym-shear", "--packing", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "x")]):
        result = cli(*bad)
        assert result.returncode == 2, (bad, result.stderr)
        assert "error" in result.stderr
        assert not (tmp_path / "x").exists()


def test_cli_run_writes_a_complete_run_and_a_summary(tmp_path):
    out = tmp_path / "run"
    args = ["run", "asym-shear", "--steps", "300", "--seed", "3", "--quiet", "--out", str(out)]
    for key, value in SMALL.items():
        if key != "run.steps":
            args += ["--set", f"{key}={value}"]
    result = cli(*args)
    assert result.returncode == 0, result.stderr
    assert "particle-steps/s" in result.stdout
    meta, series = load_run(out)
    assert meta["seed"] == 3 and meta["steps_done"] == 300 and meta["packing"]["hash"]
    # momentum balance: on average the walls carry the pile's weight (slow shear: little acceleration)
    weight = float(np.sum(np.pi * 0.5 * series["radius"] ** 2) * 980)
    assert series["wall_force"][:, :, 1].sum(axis=1).mean() == pytest.approx(weight, rel=0.02)
    assert (out / "packing.npz").exists()
    assert cli(*args).returncode == 2  # refuses to overwrite a complete run
