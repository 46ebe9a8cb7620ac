"""Tier 0, reference engine alone: Eq. (1) against analytic and independently integrated values.

Expected values: exact formulas (Hertz impact) and a restitution table integrated independently with scipy
(rtol 1e-11). Tolerance 0.5 % for impacts, which the time step dt = 2e-6 s (≈ 600 steps per contact) resolves
with margin; where it is cheap, a test also shows that the tolerance rejects a slightly wrong parameter.
"""
import math

import numpy as np
import pytest

from reference.engine import Simulation
from reference.laws import lee1993
from reference.particles import disc_masses

A = 0.1
RHO = 0.5
M = math.pi * RHO * A ** 2
HERTZ_C = 2.9432752  # t_c = C δ_max / v0


def impact_series(scene, integrator="gear5", steps=4000):
    """Run a contact and return times, overlap with the bottom wall and the wall's normal force, per step."""
    sim = Simulation(scene, np.array(scene["particles"]["radius"]), np.array(scene["particles"]["pos"]),
                     np.array(scene["particles"]["vel"]), integrator=integrator)
    t, overlap, force = [], [], []
    for _ in range(steps):
        sim.advance(1)
        t.append(sim.t)
        overlap.append(A - sim.integrator.pos[0, 1])
        force.append(sim.evaluation.wall_force[0, 2, 1])
    return np.array(t), np.array(overlap), np.array(force), sim


def contact_time(t, overlap):
    """Duration of the (first) contact, from linearly interpolated zero crossings of the overlap."""
    inside = np.flatnonzero(overlap > 0)
    k0, k1 = inside[0], inside[-1]
    t_on = t[k0 - 1] + (t[k0] - t[k0 - 1]) * (-overlap[k0 - 1]) / (overlap[k0] - overlap[k0 - 1])
    t_off = t[k1] + (t[k1 + 1] - t[k1]) * overlap[k1] / (overlap[k1] - overlap[k1 + 1])
    return t_off - t_on


def wall_impact_scene(make_scene, v0, kn=2e6, gn=0.0, normal="literal", dt=2e-6):
    return make_scene([[1.5, A + 1e-9]], [A], [[0.0, -v0]], **{
        "gravity": 0.0, "contact.bottom.kn": kn, "contact.bottom.gn": gn, "contact.bottom.mu": 0.0,
        "options.normal": normal, "run.dt": dt})


@pytest.mark.parametrize("integrator", ["gear5", "leapfrog"])
def test_hertz_impact_on_bottom_wall(make_scene, integrator):
    v0, k = 10.0, 2e6
    t, overlap, force, _ = impact_series(wall_impact_scene(make_scene, v0, kn=k), integrator, 1500)
    d_max = (5 * M * v0 ** 2 / (4 * k)) ** 0.4
    assert overlap.max() == pytest.approx(d_max, rel=5e-3)
    assert force.max() == pytest.approx(k * d_max ** 1.5, rel=5e-3)
    assert contact_time(t, overlap) == pytest.approx(HERTZ_C * d_max / v0, rel=5e-3)
    # δ_max ∝ k^-2/5: the 0.5 % tolerance rejects a k_n that is 2 % off
    d_wrong = (5 * M * v0 ** 2 / (4 * 1.02 * k)) ** 0.4
    assert abs(overlap.max() / d_wrong - 1) > 5e-3


def test_hertz_impact_of_two_discs(make_scene):
    v0, k = 20.0, 1e6
    scene = make_scene([[1.0, 1.0], [1.0 + 2 * A + 1e-9, 1.0]], [A, A], [[v0 / 2, 0.0], [-v0 / 2, 0.0]],
                       **{"gravity": 0.0, "contact.particle.gn": 0.0, "run.dt": 2e-6})
    sim = Simulation(scene, np.array([A, A]), np.array(scene["particles"]["pos"]),
                     np.array(scene["particles"]["vel"]))
    t, overlap, force = [], [], []
    for _ in range(1500):
        sim.advance(1)
        x = sim.integrator.pos
        t.append(sim.t)
        overlap.append(2 * A - (x[1, 0] - x[0, 0]))
        force.append(-sim.evaluation.force[0, 0])
    t, overlap, force = map(np.array, (t, overlap, force))
    m_e = M / 2
    d_max = (5 * m_e * v0 ** 2 / (4 * k)) ** 0.4
    assert overlap.max() == pytest.approx(d_max, rel=5e-3)
    assert force.max() == pytest.approx(k * d_max ** 1.5, rel=5e-3)
    assert contact_time(t, overlap) == pytest.approx(HERTZ_C * d_max / v0, rel=5e-3)
    # elastic: the discs separate with their approach speed
    assert sim.integrator.vel[1, 0] - sim.integrator.vel[0, 0] == pytest.approx(v0, rel=2e-3)


# Restitution e(ζ) of Lee's damped law: literal (contact ends at δ = 0) and clamped (F ≥ 0).
TABLE = {0.1: (0.846675, 0.856712), 0.5: (0.396197, 0.496170), 1.0: (0.078442, 0.277862)}


@pytest.mark.parametrize("zeta", sorted(TABLE))
@pytest.mark.parametrize("normal", ["literal", "clamped"])
def test_lee_damping_restitution(make_scene, zeta, normal):
    v0, k = 10.0, 2e6
    gamma = zeta / ((5 * M / (4 * k)) ** 0.4 * v0 ** -0.2)
    _, overlap, _, sim = impact_series(wall_impact_scene(make_scene, v0, k, gamma, normal), steps=3000)
    assert overlap[-1] < 0, "the disc must have left the wall"
    e = sim.integrator.vel[0, 1] / v0
    expected = TABLE[zeta][0 if normal == "literal" else 1]
    # 0.5 % of e, or 5e-4 absolute for the nearly dead impact (e ≈ 0.08); the two readings differ by ≥ 1.2 %.
    assert e == pytest.approx(expected, rel=5e-3, abs=5e-4)


def test_total_and_truncated_shear_reversal():
    """Constant F_n; shear displacement driven to s_max > μF_n/k_s, then reversed."""
    kn, ks, mu, overlap = 1e6, 1e4, 0.5, 1e-3
    fn0 = kn * overlap ** 1.5
    cap, dt, v = mu * fn0, 1e-4, 1.0
    n_out = int(round(3 * cap / ks / (v * dt)))
    s_max = n_out * v * dt
    p = dict(kn=kn, ks=ks, gn=0.0, gs=0.0, mu=mu)
    curves = {}
    for rule in ("total", "truncated"):
        ds, force = np.zeros(1), []
        for vs in [v] * n_out + [-v] * (2 * n_out):
            _, fs, ds = lee1993(np.array([overlap]), np.zeros(1), np.array([vs]), np.ones(1), ds, p, dt,
                                shear_history=rule)
            force.append(fs[0])
        curves[rule] = np.array(force)
    r = v * dt * (np.arange(2 * n_out) + 1)   # reversal distance after the turn
    back_total, back_trunc = curves["total"][n_out:], curves["truncated"][n_out:]
    # total ds: stays at the cap (-cap, since ds > 0) until the reversal exceeds s_max - cap/ks
    still = r < s_max - cap / ks - 1e-9
    assert np.allclose(back_total[still], -cap)
    later = (r > s_max - cap / ks + 1e-9) & (r < s_max + cap / ks - 1e-9)
    assert np.allclose(back_total[later], -ks * (s_max - r[later]), rtol=1e-9)
    # truncated: falls at once with slope k_s, reaching +cap after a reversal of 2 cap / ks
    early = r < 2 * cap / ks - 1e-9
    assert np.allclose(back_trunc[early], -cap + ks * r[early], rtol=1e-9)
    assert back_trunc[np.argmax(r > 2 * cap / ks + 1e-9)] == pytest.approx(cap)


def test_clamped_normal_force_never_attracts_literal_does():
    p = dict(kn=1e6, ks=1e4, gn=1e3, gs=0.0, mu=0.2)
    args = (np.array([1e-5]), np.array([5.0]), np.zeros(1), np.ones(1), np.zeros(1), p, 1e-5)
    assert lee1993(*args, normal="literal")[0][0] < 0
    assert lee1993(*args, normal="clamped")[0][0] == 0.0


def tilted_gravity_run(make_scene, theta_deg, mu, steps, g=980.0):
    """A disc resting on the bottom wall under gravity tilted by θ (the plane tilted by θ, in its own frame)."""
    k = 2e6
    rest = A - (M * g * math.cos(math.radians(theta_deg)) / k) ** (2 / 3)
    scene = make_scene([[1.5, rest]], [A], [[0.0, 0.0]], **{"contact.bottom.mu": mu, "run.dt": 5e-6,
                                                             "gravity": g})
    sim = Simulation(scene, np.array([A]), np.array([[1.5, rest]]), np.zeros((1, 2)))
    th = math.radians(theta_deg)
    sim.integrator.gravity = np.array([g * math.sin(th), -g * math.cos(th)])
    xs = []
    for _ in range(steps):
        sim.advance(1)
        xs.append(sim.integrator.pos[0, 0])
    return np.array(xs), sim


def test_static_friction_sticks_with_the_spring_displacement(make_scene):
    mu, theta = 0.5, 10.0  # tan θ = 0.18 < μ/2: the undamped tangential oscillation stays below the cap
    xs, sim = tilted_gravity_run(make_scene, theta, mu, 4000)
    ds_eq = M * 980 * math.sin(math.radians(theta)) / 1e4
    # undamped oscillation about ds_eq (γ_s = 0), amplitude ds_eq: mean over whole periods is ds_eq
    period = 2 * math.pi * math.sqrt(M / 1e4) / 5e-6
    whole = int(period * int(len(xs) / period))
    assert (xs[:whole] - 1.5).mean() == pytest.approx(ds_eq, rel=2e-2)
    assert (xs - 1.5).max() == pytest.approx(2 * ds_eq, rel=2e-2)


def test_sliding_acceleration_on_a_tilted_plane(make_scene):
    mu, theta = 0.2, 30.0
    xs, sim = tilted_gravity_run(make_scene, theta, mu, 4000)
    t = 5e-6 * (np.arange(len(xs)) + 1)
    late = t > 0.005  # after the spring reached the cap
    accel = 2 * np.polyfit(t[late], xs[late], 2)[0]
    th = math.radians(theta)
    assert accel == pytest.approx(980 * (math.sin(th) - mu * math.cos(th)), rel=5e-3)
    assert abs(accel - 980 * (math.sin(th) - 1.01 * mu * math.cos(th))) > 1e-3 * 980 * (math.sin(th) - mu * math.cos(th))


def test_disc_dragged_by_a_moving_wall_slides_at_mu_g(make_scene):
    """A disc at rest on a bottom wall moving sideways at u: it slides with acceleration μ g until it co-moves."""
    mu, u, g = 0.2, 5.0, 980.0
    rest = A - (M * g / 2e6) ** (2 / 3)
    scene = make_scene([[1.5, rest]], [A], [[0.0, 0.0]], **{
        "contact.bottom.mu": mu, "run.dt": 5e-6, "walls.bottom.motion": "velocity",
        "walls.bottom.velocity": [u, 0.0], "options.shear_history": "truncated"})
    sim = Simulation(scene, np.array([A]), np.array([[1.5, rest]]), np.zeros((1, 2)))
    vs = []
    for _ in range(8000):
        sim.advance(1)
        vs.append(sim.integrator.vel[0, 0])
    vs = np.array(vs)
    t = 5e-6 * (np.arange(len(vs)) + 1)
    sliding = (vs > 0.2 * u) & (vs < 0.8 * u)
    accel = np.polyfit(t[sliding], vs[sliding], 1)[0]
    assert accel == pytest.approx(mu * g, rel=5e-3)
    # then it sticks (truncated spring) and moves with the wall, up to an undamped spring oscillation
    assert vs[-2000:].mean() == pytest.approx(u, abs=0.05)


def test_masses_follow_the_mass_option():
    a = np.array([0.1, 0.2])
    assert np.allclose(disc_masses(a, 0.5, "disc"), 0.5 * np.pi * a ** 2)
    assert np.allclose(disc_masses(a, 0.5, "sphere"), 0.5 * 4 / 3 * np.pi * a ** 3)
