"""Tier 1: the same law in both engines, from the same packing, trajectory by trajectory.

The tier-1 box: 30 discs in a 1.2 cm wide box; the right wall moves up at 2 cm/s (sliding friction μ_pw = 5 at
a moving sidewall), the bottom plate vibrates with A = 0.1 cm at 20 Hz (Γ = 1.6: the discs leave the plate, so
contacts open and close); 2000 steps. Reference (leapfrog, law L) vs YADE (law L) for L = hertz-mindlin and
lee1993: positions and wall forces agree within the tolerances of :mod:`compare.crossval.tolerances` over the horizon
(1000 steps); and the same check fails when one of k_n, k_s, γ_n, μ_pw or the plate amplitude is changed by 1 %
in one engine (the reference). With ``hertz-mindlin`` k_s is not a parameter of the model (YADE's kso comes
from E and ν = 0.5, reference.mapping), so that case is skipped with the reason.
"""
import subprocess

import numpy as np
import pytest

from compare.crossval import comparison
from compare.crossval import tolerances as tol
from compare.crossval.tier1 import format_table, one_row
from reference import engine, packing
from reference.scenes import load_scene
from tests.support.cli import ROOT, python_m, run_module
from tests.support.scenes import TIER1_BOX
from tests.support.yade import require as require_yade

pytestmark = pytest.mark.yade
LAWS = ("hertz-mindlin", "lee1993")
STEPS = 2000
BOX = TIER1_BOX
PERTURBED = {  # 1 % changes, as scene overrides
    "k_n": {"contact.particle.kn": 1.01e6},
    "k_s": {"contact.particle.ks": 1.01e4},
    "gamma_n": {"contact.particle.gn": 1.01e3},
    "mu_pw": {"contact.side.mu": 5.05},
    "amplitude": {"walls.bottom.amplitude": [0.0, 0.101]},
}


@pytest.fixture(scope="module")
def tier1(tmp_path_factory):
    require_yade()
    base = tmp_path_factory.mktemp("tier1")
    scene_file = base / "box.toml"
    scene_file.write_text(BOX)
    scene = load_scene(str(scene_file))
    pack_file = base / "packing.npz"
    packing.save_packing(pack_file, packing.make_packing(scene, seed=3))
    procs = {law: subprocess.Popen(python_m("yade_scenes", "run", scene_file, "--law", law, "--packing",
                                            pack_file, "--quiet", "--out", base / f"yade-{law}"),
                                   cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for law in LAWS}
    start = packing.load_packing(pack_file)

    def reference(law, overrides=None, tag="base"):
        out = base / f"ref-{law}-{tag}"
        if not (out / "meta.json").exists():
            sc = load_scene(str(scene_file), overrides or {})
            engine.run(sc, start["radius"], start["pos"], start["vel"], out, law, "leapfrog", 3,
                       packing.packing_info(start))
        return comparison.load_runs([out])[0]

    yade = {}
    for law, proc in procs.items():
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 0, out
        yade[law] = comparison.load_runs([base / f"yade-{law}"])[0]
    return {"yade": yade, "reference": reference}


@pytest.mark.parametrize("law", LAWS)
def test_engines_agree_on_trajectories(tier1, law):
    ref, yade = tier1["reference"](law), tier1["yade"][law]
    assert int(yade.series["step"][-1]) >= STEPS and yade.meta["engine"] == "yade"
    n_c = ref.series["n_contacts"][ref.series["step"] <= tol.TRAJECTORY_HORIZON]
    assert n_c.max() - n_c.min() >= 10, "contacts must open and close within the horizon"
    c = comparison.compare_trajectories(ref, yade)
    assert c.agree, comparison.format_table(c)
    assert [k for k, _ in c.differences] == ["engine"]


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("parameter", sorted(PERTURBED))
def test_one_percent_change_in_one_engine_is_caught(tier1, law, parameter):
    if law == "hertz-mindlin" and parameter == "k_s":
        pytest.skip("k_s is not a parameter of the native Hertz-Mindlin model (kso from E and nu = 0.5)")
    ref = tier1["reference"](law, PERTURBED[parameter], parameter)
    c = comparison.compare_trajectories(ref, tier1["yade"][law])
    position, force = c.rows
    assert not position.ok, comparison.format_table(c)
    assert not force.ok, comparison.format_table(c)
    # and by a margin: the 1 % signal is well above the tolerance
    assert position.difference > 3 * tol.POSITION and force.difference > 3 * tol.TRAJECTORY_FORCE


def test_unperturbed_reference_is_deterministic(tier1):
    a = tier1["reference"]("lee1993")
    b = tier1["reference"]("lee1993", {}, "again")
    assert np.array_equal(a.series["snap_pos"], b.series["snap_pos"])


# -- full size: vibrated-bottom (800 discs, W = 10), both laws ------------------------------------------------
FULL_STEPS = 300     # below the scene's chaotic horizon (compare/reproduction/TIER1.md: H = 2000 at seed 1), and
#                      long enough for the plate to rise 0.19 cm · sin(2π·0.3) ≈ 0.18 cm into the packing
FULL_SETS = {"run.steps": FULL_STEPS, "run.sample_every": 10, "run.snapshot_every": 50,
             "observables.transient_steps": 0}


@pytest.fixture(scope="module")
def full_size(tmp_path_factory):
    require_yade()
    base = tmp_path_factory.mktemp("tier1-full")
    scene = load_scene("vibrated-bottom", FULL_SETS)
    pack_file = base / "packing.npz"
    packing.save_packing(pack_file, packing.make_packing(scene, seed=5))
    start = packing.load_packing(pack_file)
    sets = [x for k, v in FULL_SETS.items() for x in ("--set", f"{k}={v}")]
    yade = {}
    for law in LAWS:
        out = base / f"yade-{law}"
        done = run_module("yade_scenes", "run", "vibrated-bottom", "--law", law, "--packing", pack_file,
                          "--quiet", "--out", out, *sets, timeout=600)
        assert done.returncode == 0, done.stdout + done.stderr
        yade[law] = comparison.load_runs([out])[0]

    def reference(law, overrides=None, tag="base"):
        out = base / f"ref-{law}-{tag}"
        sc = load_scene("vibrated-bottom", {**FULL_SETS, **(overrides or {})})
        engine.run(sc, start["radius"], start["pos"], start["vel"], out, law, "leapfrog", 5,
                   packing.packing_info(start))
        return comparison.load_runs([out])[0]
    return {"yade": yade, "reference": reference}


@pytest.mark.slow
@pytest.mark.parametrize("law", LAWS)
def test_full_size_vibrated_bottom_agrees(full_size, law):
    c = comparison.compare_trajectories(full_size["reference"](law), full_size["yade"][law], FULL_STEPS)
    assert c.agree, comparison.format_table(c)


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["vibrated-bottom", "vibrated-box"])
def test_full_size_native_mindlin_agrees_over_a_plate_cycle(tmp_path_factory, preset):
    """The vibrated presets' rows of compare/crossval/tier1.py (seed 1, YADE's native Law2_ScGeom_MindlinPhys_Mindlin
    against the reference's hertz-mindlin): within the scene's own tolerance over its chaotic horizon, and that
    horizon spans a plate cycle (1000 steps at 20 Hz). While the reference turned the shear force exactly,
    these rows differed by 4.6e-4 and 3.2e-3 cm at H = 1000 (tolerance 1e-4; compare/reproduction/TIER1.md)."""
    require_yade()
    row = one_row(preset, "hertz-mindlin", 1, tmp_path_factory.mktemp(f"tier1-{preset}"))
    assert row.horizon >= tol.TRAJECTORY_HORIZON, format_table([row], 1)
    assert row.agree, format_table([row], 1)


@pytest.mark.slow
def test_full_size_plate_amplitude_change_is_caught(full_size):
    """The same check, with the reference's plate amplitude 1 % larger (0.1919 cm), fails."""
    ref = full_size["reference"]("lee1993", {"walls.bottom.amplitude": [0.0, 0.1919]}, "amplitude")
    c = comparison.compare_trajectories(ref, full_size["yade"]["lee1993"], FULL_STEPS)
    position, force = c.rows[:2]
    assert not position.ok and not force.ok, comparison.format_table(c)
