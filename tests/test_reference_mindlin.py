"""The reference's ``hertz-mindlin`` law (YADE's formulas) and the parameter mapping from Eq. (1)."""
import math

import numpy as np
import pytest

from reference.engine import Simulation
from reference.impact import impact, lee_force, mindlin_force
from reference.laws import hertz_mindlin
from reference.mapping import NU, mindlin_contact_parameters, mindlin_materials
from reference.scenes import load_scene
from tests.support.impact import explicit_impact_scene, hertz_expectation, impact_dt, undamped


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


UP = np.array([[0.0, 1.0]])  # a fixed normal (a disc on the bottom wall): no turn


def test_mindlin_shear_force_is_incremental_and_truncated():
    p = dict(kno=1e6, kso=1e6, betan=0.0, betas=0.0, mu=0.3)
    overlap = np.array([1e-3])
    hist, out = np.zeros((1, 4)), []
    for vs in [1.0] * 40 + [-1.0] * 40:
        fn, fs, hist = hertz_mindlin(overlap, np.zeros(1), np.array([vs]), np.ones(1), hist, p, 1e-4, UP)
        out.append(fs[0])
    cap = 0.3 * fn[0]
    ks = 1e6 * math.sqrt(1e-3)
    assert out[0] == pytest.approx(-ks * 1e-4)
    assert min(out[:40]) == pytest.approx(-cap)                    # reached the cap and stayed there
    assert out[40] == pytest.approx(-cap + ks * 1e-4)              # unloads at once after reversal (truncated)
    clipped = hertz_mindlin(np.array([1e-5]), np.array([5.0]), np.zeros(1), np.ones(1), np.zeros((1, 4)),
                            dict(p, betan=0.5), 1e-4, UP)[0]
    assert clipped[0] == 0.0  # no attraction


# -- YADE's first-order turn of the elastic shear force (ScGeom::rotate) -------------------------------------
def turned(theta):
    """The unit normal (1, 0) turned anticlockwise by ``theta`` (rad), as (1, 2)."""
    return np.array([[math.cos(theta), math.sin(theta)]])


def in_space(v):
    """Plane vectors (M, 2) as 3-D vectors in z = 0 (M, 3)."""
    return np.column_stack((v, np.zeros(len(v))))


def test_first_order_turn_is_yades_cross_product_rule():
    """x - x × (n_old × n) with 3-D cross products, for random vectors and normals (seed 11); a new contact
    (n_old = 0) keeps its force. Each component is two products and two sums of numbers below 5: a few
    roundings of 5·1.1e-16 stay below 1e-14, while a flipped sign or an exact rotation would differ by
    ~|x|·sinθ ~ 0.1."""
    from reference.laws import first_order_turn
    rng = np.random.default_rng(11)
    x = rng.normal(size=(50, 2))
    n_old, n = (v / np.linalg.norm(v, axis=1)[:, None] for v in rng.normal(size=(2, 50, 2)))
    yade = in_space(x) - np.cross(in_space(x), np.cross(in_space(n_old), in_space(n)))
    np.testing.assert_allclose(first_order_turn(x, n_old, n), yade[:, :2], rtol=0, atol=1e-14)
    assert np.array_equal(first_order_turn(x, np.zeros_like(n), n), x)


def test_turned_shear_force_lengthens_and_leaves_the_tangent_line():
    """A contact at rest (vs = vn = 0, no damping, no cap) whose normal turns by θ: the elastic force a·s_old
    becomes a·(s_old + sinθ n_old), i.e. a(cosθ + sin²θ) along s and a·sinθ(cosθ - 1) along n (in fn, on top of
    the Hertz force). θ = 0.1 makes the first-order terms 5e-3 of a; round-off of these few operations is 1e-15
    of a, so rel 1e-12 separates them from an exact turn (fs = a, nothing along n) by nine orders."""
    p = dict(kno=1e6, kso=1e6, betan=0.0, betas=0.0, mu=1e9)
    overlap, a, theta = np.array([1e-3]), 7.0, 0.1
    history = np.array([[0.0, -a, 1.0, 0.0]])  # a·s for n = (1, 0), s = (0, -1)
    fn, fs, new = hertz_mindlin(overlap, np.zeros(1), np.zeros(1), np.ones(1), history, p, 1e-4, turned(theta))
    hertz = 1e6 * 1e-3 ** 1.5
    assert fs[0] == pytest.approx(a * (math.cos(theta) + math.sin(theta) ** 2), rel=1e-12)
    assert fn[0] - hertz == pytest.approx(a * math.sin(theta) * (math.cos(theta) - 1), rel=1e-9)
    assert np.array_equal(new[0, 2:], turned(theta)[0])  # the history keeps this step's normal


def test_turn_accumulates_over_the_contact_life():
    """K steps of a contact turning by dθ each: x - c(x_y, -x_x) is perpendicular to x, so each step multiplies
    the length by exactly sqrt(1 + sin²dθ), and after K steps |F_s| = a(1 + sin²dθ)^(K/2) (1.0050 for K = 100,
    dθ = 0.01; an exact turn keeps a). Round-off: ~K·1e-16 relative, so rel 1e-12."""
    p = dict(kno=1e6, kso=1e6, betan=0.0, betas=0.0, mu=1e9)
    overlap, a, d_theta, steps = np.array([1e-3]), 7.0, 0.01, 100
    history, hertz = np.array([[0.0, -a, 1.0, 0.0]]), 1e6 * 1e-3 ** 1.5
    for k in range(1, steps + 1):
        fn, fs, history = hertz_mindlin(overlap, np.zeros(1), np.zeros(1), np.ones(1), history, p, 1e-4,
                                        turned(k * d_theta))
    length = math.hypot(fs[0], fn[0] - hertz)
    assert length == pytest.approx(a * (1 + math.sin(d_theta) ** 2) ** (steps / 2), rel=1e-12)


def test_cap_bounds_the_length_of_the_shear_vector():
    """The cap mu·F_n scales the whole elastic vector, its part along n included (YADE compares the squared
    norm): a history of 0.8 cap along s and 0.8 cap along n (length 1.13 cap) comes out as cap/√2 along each;
    a cap on the s component alone would leave 0.8 cap."""
    p = dict(kno=1e6, kso=1e6, betan=0.0, betas=0.0, mu=0.3)
    overlap = np.array([1e-3])
    hertz = 1e6 * 1e-3 ** 1.5
    cap = 0.3 * hertz
    history = np.array([[0.8 * cap, -0.8 * cap, 1.0, 0.0]])  # 0.8 cap along n = (1, 0) and along s = (0, -1)
    fn, fs, _ = hertz_mindlin(overlap, np.zeros(1), np.zeros(1), np.ones(1), history, p, 1e-4, turned(0.0))
    assert fs[0] == pytest.approx(cap / math.sqrt(2), rel=1e-12)
    assert fn[0] - hertz == pytest.approx(cap / math.sqrt(2), rel=1e-9)


# -- the mapping at the scene's actual radii: with damping and friction off the native law is exact Hertz --------
def track_impact(scene, law="hertz-mindlin"):
    """Step the reference one step at a time; returns (max overlap, contact steps, final velocities (N, 2))."""
    from reference.packing import explicit_packing
    packing = explicit_packing(scene)
    sim = Simulation(scene, packing["radius"], packing["pos"], packing["vel"], law=law, integrator="leapfrog")
    radius, overlaps = packing["radius"], []
    for _ in range(scene["run"]["steps"]):
        pos = sim.integrator.pos
        overlaps.append(radius[0] - pos[0, 1] if len(radius) == 1
                        else radius.sum() - float(np.linalg.norm(pos[1] - pos[0])))
        sim.advance(1)
    overlaps = np.array(overlaps)
    return overlaps.max(), int((overlaps > 0).sum()), np.array(sim.integrator.vel)


@pytest.mark.parametrize("a", [0.05, 0.12, 1.0])
def test_native_wall_impact_is_exact_hertz_at_any_radius(a):
    """One disc onto the bottom wall: kno = Lee's kn at the scene's own radius, so δ_max, t_c and e = 1 are
    Hertz's. With the mapping taken from particles.mean (0.1) a = 1 cm runs ~3x too stiff (δ_max 35 % low)."""
    v0, kn = 20.0, 2e6
    m = math.pi * 0.5 * a * a
    dt = impact_dt(m, kn, v0)
    d_max, _, t_c = hertz_expectation(m, kn, v0)
    scene = explicit_impact_scene([[0.5 * 3 * a, a + 20 * v0 * dt]], [a], [[0.0, -v0]], 3 * a, dt,
                                  int(1.6 * t_c / dt) + 40, undamped("bottom", kn))
    p = mindlin_contact_parameters(scene, "bottom", np.array([a]))
    assert p["kno"][0] == pytest.approx(kn, rel=1e-9) and p["betan"] == 0.0
    d, contact_steps, vel = track_impact(scene)
    assert d == pytest.approx(d_max, rel=5e-3)
    assert contact_steps * dt == pytest.approx(t_c, rel=5e-3)
    assert vel[0, 1] / v0 == pytest.approx(1.0, abs=2e-3)


@pytest.mark.parametrize("a", [0.07, 1.0])
def test_native_pair_impact_is_exact_hertz_at_any_radius(a):
    """Two equal discs head-on at relative speed v0: m_e = m/2, kno = Lee's k_n for the scene's own pair."""
    v0, kn = 20.0, 2e6
    m_e = 0.5 * math.pi * 0.5 * a * a
    dt = impact_dt(m_e, kn, v0)
    d_max, _, t_c = hertz_expectation(m_e, kn, v0)
    gap = 20 * v0 * dt
    pos = [[2 * a, 3 * a], [4 * a + gap, 3 * a]]
    scene = explicit_impact_scene(pos, [a, a], [[v0 / 2, 0.0], [-v0 / 2, 0.0]], 7 * a, dt,
                                  int(1.6 * t_c / dt) + 40, undamped("particle", kn))
    p = mindlin_contact_parameters(scene, "particle", np.array([a]), np.array([a]))
    assert p["kno"][0] == pytest.approx(kn, rel=1e-9)
    d, contact_steps, vel = track_impact(scene)
    assert d == pytest.approx(d_max, rel=5e-3)
    assert contact_steps * dt == pytest.approx(t_c, rel=5e-3)
    assert (vel[1, 0] - vel[0, 0]) / v0 == pytest.approx(1.0, abs=2e-3)


def test_mapping_takes_the_mean_of_explicit_radii():
    from reference.mapping import reference_radius
    scene = explicit_impact_scene([[0.3, 0.3], [0.7, 0.3]], [0.1, 0.2], [], 1.0, 1e-6, 10, {})
    assert scene["particles"]["mean"] != pytest.approx(0.15)  # the schema's default, not the discs' mean
    assert reference_radius(scene) == pytest.approx(0.15)
    assert reference_radius(load_scene("asym-shear")) == load_scene("asym-shear")["particles"]["mean"]
