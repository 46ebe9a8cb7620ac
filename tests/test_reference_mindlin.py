"""The reference's ``hertz-mindlin`` law (YADE's formulas) and the parameter mapping from Eq. (1)."""
import math

import numpy as np
import pytest

from reference.engine import Simulation
from reference.impact import impact, lee_force, mindlin_force
from reference.laws import hertz_mindlin
from reference.mapping import NU, mindlin_contact_parameters, mindlin_materials
from reference.scenes import load_scene


@pytest.mark.parametrize("preset", ["asym-shear", "vibrated-bottom"])
def test_mapping_gives_lee_kn_for_the_mean_pair(preset):
    scene = load_scene(preset)
    a = scene["particles"]["mean"]
    for kind in ("particle", "side", "bottom"):
        other = np.array([a]) if kind == "particle" else None
        p = mindlin_contact_parameters(scene, kind, np.array([a]), other)
        assert p["kno"][0] == pytest.approx(scene["contact"][kind]["kn"], rel=1e-9)
        if kind == "particle":  # like materials: kso/kno = 3(1-ν)/(2-ν)
            assert p["kso"][0] / p["kno"][0] == pytest.approx(3 * (1 - NU) / (2 - NU), rel=1e-9)
        assert p["mu"] == scene["contact"][kind]["mu"]


@pytest.mark.parametrize("normal", ["literal", "clamped"])
def test_mapped_betan_reproduces_lee_restitution_at_the_reference_speed(normal):
    from reference.mapping import V_REF, mean_pair
    scene = load_scene("asym-shear", {"options.normal": normal})
    mat = mindlin_materials(scene)
    for kind in ("particle", "bottom"):
        m_e, kn = mean_pair(scene, kind)
        gn = scene["contact"][kind]["gn"]
        lee = impact(lee_force(kn, gn, m_e), m_e, V_REF, end="overlap" if normal == "literal" else "force")
        yade = impact(mindlin_force(kn, mat["betan"][kind], m_e), m_e, V_REF, end="force")
        assert yade.restitution == pytest.approx(lee.restitution, abs=1e-6)
        # and the mismatch at other speeds is the documented model difference: Lee's e grows with v0
        slow_lee = impact(lee_force(kn, gn, m_e), m_e, 1.0, end="force").restitution
        slow_yade = impact(mindlin_force(kn, mat["betan"][kind], m_e), m_e, 1.0, end="force").restitution
        assert slow_lee < slow_yade


def test_mindlin_restitution_independent_of_speed_and_tsuji_formula():
    """Tsuji-type damping: e is independent of v0; for the δ = 0 criterion α = √5(−ln e)/√(π²+ln²e)."""
    kno, m, beta = 2e6, 0.0157, 0.3
    e_fast = impact(mindlin_force(kno, beta, m), m, 30.0, end="force").restitution
    e_slow = impact(mindlin_force(kno, beta, m), m, 3.0, end="force").restitution
    assert e_fast == pytest.approx(e_slow, rel=1e-6)
    e = 0.5
    alpha = math.sqrt(5) * (-math.log(e)) / math.sqrt(math.pi ** 2 + math.log(e) ** 2)
    beta_e = alpha / (2 * math.sqrt(1.5))  # YADE: α = 2 √1.5 β
    attract = impact(lambda d, dd: kno * d ** 1.5 + 2 * beta_e * math.sqrt(m * 1.5 * kno * math.sqrt(d)) * dd,
                     m, 10.0, end="overlap")
    assert attract.restitution == pytest.approx(e, rel=1e-4)


def test_mindlin_law_on_a_wall_impact_matches_the_ode(make_scene):
    v0 = 10.0
    scene = make_scene([[1.5, 0.1 + 1e-9]], [0.1], [[0.0, -v0]], **{"gravity": 0.0, "run.dt": 2e-6})
    sim = Simulation(scene, np.array([0.1]), np.array([[1.5, 0.1 + 1e-9]]), np.array([[0.0, -v0]]),
                     law="hertz-mindlin", integrator="leapfrog")
    sim.advance(3000)
    p = mindlin_contact_parameters(scene, "bottom", np.array([0.1]))
    expected = impact(mindlin_force(p["kno"][0], p["betan"], sim.field.mass[0]), sim.field.mass[0], v0, end="force")
    assert sim.integrator.vel[0, 1] / v0 == pytest.approx(expected.restitution, rel=5e-3)


def test_mindlin_shear_force_is_incremental_and_truncated():
    p = dict(kno=1e6, kso=1e6, betan=0.0, betas=0.0, mu=0.3)
    overlap = np.array([1e-3])
    hist, out = np.zeros(1), []
    for vs in [1.0] * 40 + [-1.0] * 40:
        fn, fs, hist = hertz_mindlin(overlap, np.zeros(1), np.array([vs]), np.ones(1), hist, p, 1e-4)
        out.append(fs[0])
    cap = 0.3 * fn[0]
    ks = 1e6 * math.sqrt(1e-3)
    assert out[0] == pytest.approx(-ks * 1e-4)
    assert min(out[:40]) == pytest.approx(-cap)                    # reached the cap and stayed there
    assert out[40] == pytest.approx(-cap + ks * 1e-4)              # unloads at once after reversal (truncated)
    clipped = hertz_mindlin(np.array([1e-5]), np.array([5.0]), np.zeros(1), np.ones(1), np.zeros(1),
                            dict(p, betan=0.5), 1e-4)[0]
    assert clipped[0] == 0.0  # no attraction
