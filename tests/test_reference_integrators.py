"""Tier 0, reference engine alone: integrators and kinematics."""
import math

import numpy as np
import pytest

from reference import walls
from reference.engine import Simulation
from reference.integrators import GEAR_CORRECTOR, GEAR_CORRECTOR_POSITION_ONLY_C0, Gear5


def test_free_fall_gear_is_exact(make_scene):
    scene = make_scene([[1.5, 5.0]], [0.1], [[0.3, 2.0]])
    sim = Simulation(scene, np.array([0.1]), np.array([[1.5, 5.0]]), np.array([[0.3, 2.0]]))
    sim.advance(1000)
    t = sim.t
    assert sim.integrator.pos[0] == pytest.approx([1.5 + 0.3 * t, 5.0 + 2.0 * t - 490.0 * t * t], abs=1e-12)


def test_free_fall_leapfrog_matches_yade_sequence(make_scene):
    """YADE's NewtonIntegrator: z_n = z_0 - g dt² n(n+1)/2 (velocity first, then position)."""
    scene = make_scene([[1.5, 5.0]], [0.1])
    sim = Simulation(scene, np.array([0.1]), np.array([[1.5, 5.0]]), np.zeros((1, 2)), integrator="leapfrog")
    sim.advance(100)
    dt = scene["run"]["dt"]
    assert sim.integrator.pos[0, 1] == pytest.approx(5.0 - 980.0 * dt ** 2 * 100 * 101 / 2, abs=1e-13)


class HarmonicField:
    """x'' = -ω² x for one disc in 2D; the minimal interface Gear5 uses."""

    def __init__(self, scene, omega, dt):
        self.scene, self.dt, self.mass = scene, dt, np.ones(1)
        self.omega2 = omega ** 2

    def evaluate(self, pos, vel, wall_pos, wall_vel, histories):
        return type("E", (), {"force": -self.omega2 * pos, "histories": histories})()

    def wall_positions(self, t):
        return np.zeros((1, 3, 2))

    wall_velocities = wall_positions


def oscillator_error(scene, dt, periods=2.0, consistent=True):
    omega = 2 * math.pi
    field = HarmonicField(scene, omega, dt)
    x0 = np.array([[1.0, 0.0]])
    fourth = omega ** 4 * x0 if consistent else np.zeros_like(x0)
    derivs = (-omega ** 2 * x0, np.zeros_like(x0), fourth, np.zeros_like(x0))  # x'', x''', x'''', x'''''
    corrector = np.array([GEAR_CORRECTOR_POSITION_ONLY_C0, *GEAR_CORRECTOR[1:]])
    gear = Gear5(field, x0, np.zeros_like(x0), 0.0, -omega ** 2 * x0, corrector=corrector, derivatives=derivs)
    steps = int(round(periods / dt))
    for k in range(steps):
        gear.step(k * dt, None)
    return abs(gear.pos[0, 0] - math.cos(omega * steps * dt))


def test_gear_fifth_order_on_a_smooth_problem(make_scene):
    scene = make_scene([[1.5, 5.0]], [0.1])
    errors = [oscillator_error(scene, dt) for dt in (1 / 100, 1 / 200, 1 / 400)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert orders.min() >= 4.5, orders
    # the check can fail: starting the higher derivatives inconsistently drops the observed order
    bad = [oscillator_error(scene, dt, consistent=False) for dt in (1 / 200, 1 / 400)]
    assert math.log2(bad[0] / bad[1]) < 4.5


def test_momentum_conserved_in_an_oblique_pair_collision(make_scene):
    scene = make_scene([[1.0, 1.0], [1.25, 1.06]], [0.1, 0.15], [[10.0, 3.0], [-5.0, 0.0]],
                       **{"gravity": 0.0, "contact.particle.gs": 50.0})
    radius = np.array([0.1, 0.15])
    sim = Simulation(scene, radius, np.array(scene["particles"]["pos"]), np.array(scene["particles"]["vel"]))
    mass = sim.field.mass[:, None]
    p0 = (mass * sim.integrator.vel).sum(axis=0)
    touched = 0
    for _ in range(600):
        sim.advance(1)
        touched += int(sim.evaluation.n_contacts[0])
        assert np.allclose((mass * sim.integrator.vel).sum(axis=0), p0, rtol=0, atol=1e-12 * np.abs(p0).max())
    assert touched > 10  # the discs did collide
    assert not np.allclose(sim.integrator.vel[0], [10.0, 3.0])


def test_wall_kinematics_are_exact(make_scene):
    scene = make_scene([[5.0, 0.5]], [0.1], width=10.0, **{
        "walls.bottom.motion": "sine", "walls.bottom.amplitude": [0.0, 0.19], "walls.bottom.frequency": 20.0,
        "walls.right.motion": "velocity", "walls.right.velocity": [0.0, 0.2]})
    dt = scene["run"]["dt"]
    for n in (0, 1, 250, 999, 12345, 10 ** 6):
        t = n * dt
        pos = walls.positions(scene, t)
        assert pos[2, 1] == pytest.approx(0.19 * math.sin(2 * math.pi * 20 * n * dt), abs=1e-12)
        assert pos[1] == pytest.approx([10.0, 0.2 * t], abs=1e-15)
        assert walls.phase(scene, t) == pytest.approx((20 * t) % 1.0)
    # Γ = A (2πf)² / g of Fig. 2 and one period = 1000 steps
    assert 0.19 * (2 * math.pi * 20) ** 2 / 980 == pytest.approx(3.0616, abs=1e-4)
    assert 1 / (20 * dt) == pytest.approx(1000)


def test_taylor_predictor_is_the_pascal_matrix():
    from reference.integrators import PASCAL, taylor_predict
    r = np.random.default_rng(0).normal(size=(6, 7, 2))
    assert np.allclose(taylor_predict(r.copy()), np.tensordot(PASCAL, r, axes=1), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("integrator", ["gear5", "leapfrog"])
def test_an_evaluation_that_is_not_a_step_leaves_the_contact_histories(make_scene, integrator):
    """State is explicit: evaluating the forces of the current state (as for sample 0) returns new histories but
    keeps the accepted ones, so the run continues bit-identically. A disc rests on a bottom wall sliding at
    5 cm/s, so every step advances its shear displacement ds."""
    a, rest = 0.1, 0.1 - 5e-4
    scene = make_scene([[1.5, rest]], [a], [[0.0, 0.0]], **{
        "contact.bottom.mu": 0.2, "run.dt": 5e-6, "walls.bottom.motion": "velocity",
        "walls.bottom.velocity": [5.0, 0.0]})
    runs = [Simulation(scene, np.array([a]), np.array([[1.5, rest]]), np.zeros((1, 2)), integrator=integrator)
            for _ in range(2)]
    for sim in runs:
        sim.advance(200)
    kept = runs[0].histories
    extra = runs[0].evaluate_at(runs[0].integrator.pos, runs[0].integrator.vel, runs[0].t)
    assert runs[0].histories is kept and not np.array_equal(extra.histories.wall, kept.wall)
    for sim in runs:
        sim.advance(200)
    assert np.array_equal(runs[0].integrator.pos, runs[1].integrator.pos)
    assert np.array_equal(runs[0].histories.wall, runs[1].histories.wall) and runs[0].histories.wall[0, 2] != 0


@pytest.mark.parametrize("vibrating", [False, True])
def test_wall_motion_equals_its_full_formula_bit_for_bit(make_scene, vibrating):
    """Without a vibrating wall the sine terms are left out; the values must be those of the whole formula,
    x_w = rest + v t + A sin(2π f t) and v_w = v + A 2π f cos(2π f t), to the last bit (a batch with one
    vibrating box takes the whole formula for all)."""
    still = make_scene([[5.0, 0.5]], [0.1], width=10.0, **{
        "walls.left.motion": "velocity", "walls.left.velocity": [0.0, -0.3],
        "walls.right.motion": "velocity", "walls.right.velocity": [0.0, 0.2]})
    shaken = make_scene([[5.0, 0.5]], [0.1], width=8.0, **{
        "walls.bottom.motion": "sine", "walls.bottom.amplitude": [0.0, 0.19], "walls.bottom.frequency": 20.0})
    motion = walls.WallMotion([still, shaken] if vibrating else [still])
    assert motion.vibrating == vibrating
    for n in (0, 1, 250, 999, 12345):
        t = n * still["run"]["dt"]
        angle = motion.omega * t
        assert np.array_equal(motion.positions(t), motion.rest + motion.velocity * t + motion.amplitude * np.sin(angle))
        assert np.array_equal(motion.velocities(t), motion.velocity + motion.amplitude * motion.omega * np.cos(angle))
