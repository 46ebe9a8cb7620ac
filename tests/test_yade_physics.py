"""YADE scenes, tier 0 (analytic) and the mapping: Hertz impact, restitution, wall kinematics, kno of the mean pair.

Each case runs YADE in this process (module mode) on a tiny explicit scene; see yade_scenes/testing.py.
"""
import math

import numpy as np
import pytest

from reference.impact import impact, lee_force, mindlin_force
from reference.mapping import mindlin_contact_parameters, mindlin_materials
from yade_scenes.testing import explicit_scene, impact_scene, run_in_process

pytestmark = pytest.mark.yade
C_HERTZ = 2.9432752   # t_c = C δ_max / v0




def impact_observables(series, a, v0):
    """δ_max (cm), F_max (dyn), contact time (s) and rebound speed / v0 from a one-disc impact run."""
    y = series["snap_pos"][:, 0, 1]
    fy = series["wall_force"][:, 2, 1]
    overlap = a - y
    dt = series["t"][1] - series["t"][0]
    # contact forces exist during the steps whose start positions overlap: sample k holds step k's force
    touching = overlap[:-1] > 0
    t_c = touching.sum() * dt
    rebound = series["snap_vel"][-1, 0, 1] / v0
    return overlap.max(), fy.max(), t_c, rebound


def hertz_expectation(m, k, v0):
    d = (5 * m * v0 ** 2 / (4 * k)) ** 0.4
    return d, k * d ** 1.5, C_HERTZ * d / v0


def test_lee1993_hertz_impact_matches_analytic(yade, tmp_path):
    a, v0, kn = 0.1, 20.0, 2e6
    scene = impact_scene(v0=v0, a=a, kn=kn, gn=0.0)
    _, s = run_in_process(yade, scene, "lee1993", tmp_path / "run")
    m = 0.5 * math.pi * a * a
    d_max, f_max, t_c = hertz_expectation(m, kn, v0)
    d, f, t, e = impact_observables(s, a, v0)
    assert d == pytest.approx(d_max, rel=5e-3)
    assert f == pytest.approx(f_max, rel=5e-3)
    assert t == pytest.approx(t_c, rel=5e-3)
    assert e == pytest.approx(1.0, abs=2e-3)
    # the force really is kn δ^1.5 along the way (not just at the peak)
    overlap = a - s["snap_pos"][:-1, 0, 1]
    on = overlap > 0
    assert np.allclose(s["wall_force"][1:, 2, 1][on], kn * overlap[on] ** 1.5, rtol=1e-9)


def test_hertz_mindlin_impact_follows_its_own_kno(yade, tmp_path):
    a, v0 = 0.12, 20.0      # not the mean radius: kno = 4/3 E* sqrt(R*) differs from Lee's kn
    scene = impact_scene(v0=v0, a=a, gn=0.0)
    _, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    p = mindlin_contact_parameters(scene, "bottom", np.array([a]))
    kno = float(p["kno"][0])
    assert p["betan"] == 0.0 and abs(kno / scene["contact"]["bottom"]["kn"] - 1) > 0.01
    overlap = a - s["snap_pos"][:-1, 0, 1]
    k = int(np.argmax(s["wall_force"][1:, 2, 1]))
    assert s["wall_force"][k + 1, 2, 1] == pytest.approx(kno * overlap[k] ** 1.5, rel=1e-9)
    m = 0.5 * math.pi * a * a
    d_max, f_max, t_c = hertz_expectation(m, kno, v0)
    d, f, t, e = impact_observables(s, a, v0)
    assert d == pytest.approx(d_max, rel=5e-3)
    assert f == pytest.approx(f_max, rel=5e-3)
    assert t == pytest.approx(t_c, rel=5e-3)


@pytest.mark.parametrize("normal", ["literal", "clamped"])
def test_lee1993_restitution_with_damping(yade, tmp_path, normal):
    a, v0, kn, gn = 0.1, 20.0, 2e6, 2e3
    scene = impact_scene(v0=v0, a=a, kn=kn, gn=gn, options={"normal": normal})
    _, s = run_in_process(yade, scene, "lee1993", tmp_path / "run")
    m = 0.5 * math.pi * a * a
    expected = impact(lee_force(kn, gn, m), m, v0, end="overlap" if normal == "literal" else "force")
    e = s["snap_vel"][-1, 0, 1] / v0
    assert e == pytest.approx(expected.restitution, rel=5e-3)
    assert expected.restitution < 0.8   # the damping matters
    if normal == "literal":
        assert s["wall_force"][:, 2, 1].min() < 0     # the literal law pulls before separation


def test_literal_and_clamped_restitution_differ(yade, tmp_path):
    """The option is really applied: at strong damping the two readings give clearly different e."""
    es = {}
    for normal in ("literal", "clamped"):
        scene = impact_scene(gn=4e3, options={"normal": normal})
        _, s = run_in_process(yade, scene, "lee1993", tmp_path / normal)
        es[normal] = s["snap_vel"][-1, 0, 1] / 20.0
    assert es["clamped"] > es["literal"] + 0.02


def test_hertz_mindlin_restitution_with_damping(yade, tmp_path):
    a, v0 = 0.11, 15.0
    scene = impact_scene(v0=v0, a=a, gn=2e3)
    _, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    p = mindlin_contact_parameters(scene, "bottom", np.array([a]))
    m = 0.5 * math.pi * a * a
    assert p["betan"] > 0
    expected = impact(mindlin_force(float(p["kno"][0]), p["betan"], m), m, v0, end="force")
    e = s["snap_vel"][-1, 0, 1] / v0
    assert e == pytest.approx(expected.restitution, rel=5e-3)


def test_sine_plate_position_is_exact(yade, tmp_path):
    amp, f, dt = 0.19, 20.0, 5e-5
    walls = {"bottom": {"motion": "sine", "amplitude": [0.0, amp], "frequency": f},
             "left": {"motion": "sine", "amplitude": [0.0, amp], "frequency": f}}
    scene = explicit_scene([[0.5, 0.5]], [0.1], gravity=980.0, dt=dt, steps=3000, sample_every=1,
                           snapshot_every=1000, walls=walls)
    built_meta, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    # YADE's own wall bodies, compared with A sin 2πft at every sampled step (tracked by the sampler)
    assert built_meta["wall_pos_max_deviation"][2] < 1e-12
    assert built_meta["wall_pos_max_deviation"][0] < 1e-12
    assert np.allclose(s["wall_pos"][:, 2, 1], amp * np.sin(2 * np.pi * f * s["t"]), atol=1e-15, rtol=0)
    assert np.allclose(s["phase"], (f * s["t"]) % 1.0)


def test_plate_position_is_checked_against_yade_bodies(yade):
    """The deviation the previous test relies on comes from YADE's bodies: detune the driver and see it."""
    from yade_scenes.build import build, first_step, initial_evaluation
    from reference.packing import explicit_packing
    walls = {"bottom": {"motion": "sine", "amplitude": [0.0, 0.19], "frequency": 20.0}}
    scene = explicit_scene([[0.5, 0.5]], [0.1], gravity=980.0, dt=5e-5, steps=200, walls=walls)
    built = build(yade, scene, explicit_packing(scene), "hertz-mindlin")
    built.driver.walls[0] = built.driver.walls[0][:5] + (built.driver.walls[0][5] * 1.01,)
    initial_evaluation(built)
    first_step(built)
    built.O.run(199, True)
    y = built.O.bodies[2].state.pos[1]
    assert abs(y - 0.19 * math.sin(2 * math.pi * 20.0 * 200 * 5e-5)) > 1e-4


def test_constant_velocity_walls(yade, tmp_path):
    walls = {"left": {"motion": "velocity", "velocity": [0.0, -0.2]},
             "right": {"motion": "velocity", "velocity": [0.0, 0.2]}}
    scene = explicit_scene([[0.5, 0.5]], [0.1], gravity=980.0, dt=5e-5, steps=2000, sample_every=100, walls=walls)
    meta, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    assert max(meta["wall_pos_max_deviation"]) < 1e-12
    assert s["wall_pos"][-1, 1, 1] == pytest.approx(0.2 * 2000 * 5e-5)


def test_mapping_gives_kn_for_the_mean_pair(yade):
    """Two mean discs and a mean disc on each wall: YADE's Ip2 kno equals Lee's kn; μ, β per pair kind."""
    from yade_scenes.build import build, first_step, initial_evaluation
    from reference.packing import explicit_packing
    a = 0.1
    contact = {"particle": {"gn": 1e3}, "side": {"mu": 3.0}, "bottom": {"mu": 0.4}}
    pos = [[1.0, 0.5], [1.0 + 2 * a - 1e-3, 0.5], [a - 1e-3, 1.0], [1.0, a - 1e-3]]
    scene = explicit_scene(pos, [a] * 4, width=2.0, gravity=0.0, dt=1e-6, steps=1, contact=contact)
    built = build(yade, scene, explicit_packing(scene), "hertz-mindlin")
    initial_evaluation(built)
    first_step(built)
    mat = mindlin_materials(scene)
    seen = {}
    for i in built.O.interactions:
        kind = "particle" if i.id1 >= 3 else ("side" if i.id1 < 2 else "bottom")
        seen[kind] = i.phys
    assert set(seen) == {"particle", "side", "bottom"}
    for kind, phys in seen.items():
        assert phys.kno == pytest.approx(scene["contact"][kind]["kn"], rel=1e-9)
        assert phys.tangensOfFrictionAngle == pytest.approx(scene["contact"][kind]["mu"], rel=1e-12)
        assert phys.betan == pytest.approx(mat["betan"][kind], rel=1e-12)
        assert phys.betas == 0.0
