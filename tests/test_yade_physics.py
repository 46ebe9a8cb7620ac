"""YADE scenes, tier 0 (analytic) and the mapping: Hertz impact, restitution, wall kinematics, kno of the mean pair.

Each case runs YADE in this process (module mode) on a tiny explicit scene; see tests/support/yade_runs.py.
"""
import math

import numpy as np
import pytest

from reference.impact import impact, lee_force, mindlin_force
from reference.mapping import mindlin_contact_parameters, mindlin_materials
from tests.support.impact import hertz_expectation, impact_observables
from tests.support.yade_runs import falling_disc_scene, run_in_process, tiny_scene

pytestmark = pytest.mark.yade


def test_lee1993_hertz_impact_matches_analytic(yade, tmp_path):
    a, v0, kn = 0.1, 20.0, 2e6
    scene = falling_disc_scene(v0=v0, a=a, kn=kn, gn=0.0)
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
    a, v0 = 0.12, 20.0      # not particles.mean: the mapping takes the scene's own disc, so kno = Lee's kn
    scene = falling_disc_scene(v0=v0, a=a, gn=0.0)
    _, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    p = mindlin_contact_parameters(scene, "bottom", np.array([a]))
    kno = float(p["kno"][0])
    assert p["betan"] == 0.0 and kno == pytest.approx(scene["contact"]["bottom"]["kn"], rel=1e-9)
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
    scene = falling_disc_scene(v0=v0, a=a, kn=kn, gn=gn, options={"normal": normal})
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
        scene = falling_disc_scene(gn=4e3, options={"normal": normal})
        _, s = run_in_process(yade, scene, "lee1993", tmp_path / normal)
        es[normal] = s["snap_vel"][-1, 0, 1] / 20.0
    assert es["clamped"] > es["literal"] + 0.02


def test_hertz_mindlin_restitution_with_damping(yade, tmp_path):
    a, v0 = 0.11, 15.0
    scene = falling_disc_scene(v0=v0, a=a, gn=2e3)
    _, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    p = mindlin_contact_parameters(scene, "bottom", np.array([a]))
    m = 0.5 * math.pi * a * a
    assert p["betan"] > 0
    expected = impact(mindlin_force(float(p["kno"][0]), p["betan"], m), m, v0, end="force")
    e = s["snap_vel"][-1, 0, 1] / v0
    assert e == pytest.approx(expected.restitution, rel=5e-3)


AMP, FREQ, DT = 0.19, 20.0, 5e-5
KINEMATIC_WALLS = {"bottom": {"motion": "sine", "amplitude": [0.0, AMP], "frequency": FREQ},
                   "left": {"motion": "sine", "amplitude": [0.0, AMP], "frequency": FREQ},
                   "right": {"motion": "velocity", "velocity": [0.0, 0.2]}}
WIDTH = 1.0


def exact_walls(t: np.ndarray) -> np.ndarray:
    """The analytic motion of KINEMATIC_WALLS: reference points (T, 3, 2) cm at times t (T,)."""
    out = np.zeros((len(t), 3, 2))
    out[:, 0, 1] = AMP * np.sin(2 * np.pi * FREQ * t)          # left: sine along y
    out[:, 1, 0], out[:, 1, 1] = WIDTH, 0.2 * t                # right: x = W, y = v t
    out[:, 2, 1] = AMP * np.sin(2 * np.pi * FREQ * t)          # bottom: sine along y
    return out


def wall_kinematics(yade, steps: int, detune=None) -> tuple[np.ndarray, np.ndarray]:
    """Largest |position - exact| and |velocity - exact step velocity| of each wall over ``steps`` YADE steps,
    each (3,) cm and cm/s; ``detune(built)`` may alter the built scene first."""
    from reference.packing import explicit_packing
    from yade_scenes.build import build, first_step, initial_evaluation
    scene = tiny_scene([[0.5, 0.5]], [0.1], width=WIDTH, gravity=980.0, dt=DT, steps=steps,
                           walls=KINEMATIC_WALLS)
    built = build(yade, scene, explicit_packing(scene), "hertz-mindlin")
    if detune:
        detune(built)
    O, pos, vel = built.O, [], []
    initial_evaluation(built)
    for n in range(steps):
        first_step(built) if n == 0 else O.run(1, True)
        pos.append([[O.bodies[k].state.pos[0], O.bodies[k].state.pos[1]] for k in range(3)])
        vel.append([[O.bodies[k].state.vel[0], O.bodies[k].state.vel[1]] for k in range(3)])
    t = DT * np.arange(steps + 1)
    exact = exact_walls(t)
    # after step n the wall is at x(t_{n+1}) and its velocity is the one that moved it there
    dpos = np.abs(np.array(pos) - exact[1:]).max(axis=(0, 2))
    dvel = np.abs(np.array(vel) - (exact[1:] - exact[:-1]) / DT).max(axis=(0, 2))
    return dpos, dvel


@pytest.mark.slow  # 3000 steps: about two minutes on a 2-core machine
def test_yade_moves_its_walls_exactly(yade):
    """Sine walls by HarmonicMotionEngine, a constant-velocity wall by state.vel, against the analytic motion
    over 3 plate cycles. Bound: position sums of 3000 steps of dt·v (|v| <= 24 cm/s) carry round-off of
    ~3000 · 1e-16 · 0.19 cm ~ 1e-13 cm; 1e-12 cm and 1e-9 cm/s (velocities are differences over dt)."""
    dpos, dvel = wall_kinematics(yade, 3000)
    assert dpos.max() < 1e-12, dpos
    assert dvel.max() < 1e-9, dvel


@pytest.mark.parametrize("detune, attribute", [(lambda e: e.A[1] * 1.01, "A"),
                                               (lambda e: -math.pi / 2, "fi")])
def test_wall_kinematics_check_can_fail(yade, detune, attribute):
    """A 1 % amplitude error, or the plain phase -π/2 without the discrete correction (a half-step lag,
    error ~A ω dt = 1.2e-3 cm), is caught by the same check."""
    def alter(built):
        engine = built.engines["bottomMotion"]
        value = list(getattr(engine, attribute))
        value[1] = detune(engine)
        setattr(engine, attribute, tuple(value))
    dpos, _ = wall_kinematics(yade, 1000, alter)
    assert dpos[2] > 1e-4 and dpos[0] < 1e-12, dpos


def test_mapping_gives_kn_for_the_mean_pair(yade):
    """Two mean discs and a mean disc on each wall: YADE's Ip2 kno equals Lee's kn; μ, β per pair kind."""
    from yade_scenes.build import build, first_step, initial_evaluation
    from reference.packing import explicit_packing
    a = 0.1
    contact = {"particle": {"gn": 1e3}, "side": {"mu": 3.0}, "bottom": {"mu": 0.4}}
    pos = [[1.0, 0.5], [1.0 + 2 * a - 1e-3, 0.5], [a - 1e-3, 1.0], [1.0, a - 1e-3]]
    scene = tiny_scene(pos, [a] * 4, width=2.0, gravity=0.0, dt=1e-6, steps=1, contact=contact)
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
