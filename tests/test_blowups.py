"""The blow-up tracer (compare/studies/blowup_trace.py) and its per-contact accounting
(compare/observables/contact_work.py), on planted scenes whose energy source is known.

Planted source: discs on a plate shaken along x (A = 0.05 cm, 20 Hz: A ω² = 790 cm/s² > μ g = 196 cm/s²) slide
one way and the other every half cycle. Under the total-ds reading of Eq. (1b) the cap force keeps pointing
against the accumulated ds, so after each reversal it pushes along the motion and feeds energy (the ledger's
own test measures this: tests/test_energy_ledger.py); the truncated spring never does. A big disc (a = 0.1)
and a small one (a = 0.05) share the plate: the work scales with the mass, so the big disc's contact must rank
first. Deterministic: explicit starts, no random numbers; about 5000 steps in all.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from compare.observables import contact_work
from compare.studies import blowup_trace
from tests.support.yade_runs import tiny_scene

G, KN, KS, MU = 980.0, 2e6, 1e4, 0.2
RADII = (0.1, 0.05)
STEPS = 2500  # two cycles at dt = 2e-5


def resting_height(a: float) -> float:
    """Centre height of a disc of radius a resting on the bottom under gravity (density 0.5), cm."""
    return a - (0.5 * math.pi * a * a * G / KN) ** (2.0 / 3.0)


def shaken_pair(shear_history: str) -> dict:
    """The planted scene of the module docstring, 2500 steps of 2e-5 s."""
    walls = {"bottom": {"motion": "sine", "amplitude": [0.05, 0.0], "frequency": 20.0}}
    return tiny_scene([[3.0, resting_height(RADII[0])], [7.0, resting_height(RADII[1])]], RADII,
                      [[0.0, 0.0], [0.0, 0.0]], width=10.0, dt=2e-5, gravity=G, steps=STEPS, sample_every=25,
                      contact={"bottom": {"mu": MU, "kn": KN, "ks": KS}}, walls=walls,
                      options={"shear_history": shear_history})


def traced(shear_history: str) -> tuple:
    """(simulation, drive result, window table) of the planted scene, the window being the whole run."""
    scene = shaken_pair(shear_history)
    sim = blowup_trace.start(scene, scene["particles"], "gear5")
    result = blowup_trace.drive(sim, STEPS, STEPS, (1e4, 1e4, KS))
    table = contact_work.window_table(result["steps"], result["keys"], result["records"], result["ks"], 2e-5)
    return sim, result, table


def test_the_records_of_an_evaluation_are_its_touching_contacts_and_sum_to_the_ledgers_powers():
    scene = shaken_pair("total")
    sim = blowup_trace.start(scene, scene["particles"], "gear5")
    sim.advance(300)
    rec = sim.evaluation.contact_records()
    assert sorted(zip(rec["disc"].tolist(), rec["wall"].tolist())) == [(0, 2), (1, 2)]
    assert np.all(rec["other"] == -1) and np.all(rec["overlap"] > 0)
    sums = sim.evaluation.sums  # one system: damping, stick, slide power, then the wall forces
    assert rec["damping"].sum() == pytest.approx(sums[0], rel=1e-12, abs=1e-12)
    assert np.where(rec["sliding"], 0, rec["tangential"]).sum() == pytest.approx(sums[1], rel=1e-12, abs=1e-12)
    assert np.where(rec["sliding"], rec["tangential"], 0).sum() == pytest.approx(sums[2], rel=1e-12, abs=1e-12)
    # the bottom wall's force on the discs is the sum of the contacts' forces along its normal (0, 1)
    assert rec["fn"].sum() == pytest.approx(sums[3 + 5], rel=1e-12)


def test_the_tracer_names_the_contact_that_feeds_energy_under_the_total_shear_displacement():
    sim, result, table = traced("total")
    best = contact_work.top_feeders(table, sim.field.n, 2, by="cap_feed")
    assert [row["contact"] for row in best] == ["disc 0 - bottom wall", "disc 1 - bottom wall"]
    assert best[0]["cap_feed"] > 0.05  # erg; ½ m (A ω)² = 0.31 erg per half cycle for the big disc
    assert best[0]["cap_feed"] > 2 * best[1]["cap_feed"] > 0  # the work scales with the mass (ratio 4)
    # the per-contact work adds up to the ledger's tangential work over the same steps (rectangle against
    # trapezoidal rule: they differ by the first and last half steps only)
    terms = blowup_trace.window_terms(result["samples"], STEPS)
    ledger_work = terms["stick_work"] + terms["slide_work"]
    assert (table["stick"] + table["slide"]).sum() == pytest.approx(ledger_work, rel=1e-2)


def test_under_the_truncated_history_no_contact_gains_energy_from_friction():
    _, _, table = traced("truncated")
    lost = -(table["stick"] + table["slide"]).sum()
    assert lost > 0.1  # erg: it slid
    assert table["cap_feed"].max() <= 1e-9 * lost
    assert table["friction_gain"].max() <= 1e-9 * lost


def test_positive_friction_share_counts_only_lives_inside_the_window():
    table = {"first": np.array([0, 5, 6, 7]), "last": np.array([20, 9, 12, 30]),
             "touching": np.array([21, 5, 7, 24]), "stick": np.array([1.0, 2.0, -1.0, 5.0]),
             "slide": np.array([0.0, -1.0, -0.5, 0.0])}
    share = contact_work.positive_friction_share(table, 0, 30)  # rows 1 and 2 lived inside (0, 30)
    assert share["lives"] == 2 and share["share_of_contacts"] == 0.5
    assert share["share_of_time"] == pytest.approx(5 / 12)
    assert share["gain"] == pytest.approx(1.0) and share["loss"] == pytest.approx(1.5)


def test_contact_keys_name_pairs_and_walls():
    keys = contact_work.contact_keys([3, 3, 0], [7, -1, 1], [-1, 2, -1], 10)
    assert len(set(keys.tolist())) == 3
    assert [contact_work.describe_key(k, 10) for k in keys] == ["disc 3 - disc 7", "disc 3 - bottom wall",
                                                                  "disc 0 - disc 1"]


def test_phased_walls_start_the_plate_from_rest_and_phase_zero_is_the_scenes_sine():
    scene = tiny_scene([[0.5, 0.2]], [0.1], walls={"bottom": {"motion": "sine", "amplitude": [0.0, 0.2],
                                                              "frequency": 10.0}})
    from_rest, plain = blowup_trace.PhasedWalls([scene], -math.pi / 2), blowup_trace.walls.WallMotion([scene])
    assert np.array_equal(from_rest.positions(0.0), plain.rest) and np.abs(from_rest.velocities(0.0)).max() < 1e-12
    assert from_rest.positions(0.05)[0, 2, 1] == pytest.approx(0.4)  # half a cycle: 2 A above the rest plane
    assert from_rest.normal_reach()[0, 2] == pytest.approx(0.4)
    same = blowup_trace.PhasedWalls([scene], 0.0)
    for t in (0.0, 0.013, 0.07):
        assert np.allclose(same.positions(t), plain.positions(t), rtol=0, atol=1e-15)
        assert np.allclose(same.velocities(t), plain.velocities(t), rtol=0, atol=1e-12)


def stuck_disc_speed(a: float, steps: int) -> float:
    """Largest |v_x| (cm/s) over the last 4 of ``steps`` Gear steps (dt = 5e-5) of a disc of radius a held on the
    bottom by a stiff tangential spring far below its cap (k_s = 1e6, μ = 1e4), launched along it at 1 cm/s."""
    scene = tiny_scene([[0.5, resting_height(a)]], [a], [[1.0, 0.0]], width=1.0, dt=5e-5, gravity=G, steps=steps,
                       contact={"bottom": {"mu": 1e4, "kn": KN, "ks": 1e6}})
    sim = blowup_trace.start(scene, scene["particles"], "gear5")
    sim.advance(steps - 4)
    speeds = []
    for _ in range(4):
        sim.advance(1)
        speeds.append(abs(sim.integrator.vel[0, 0]))
    return max(speeds)


def test_the_shear_spring_amplification_predicts_the_engines_stuck_contact():
    """Below the predicted bound (ω dt = 0.40 for a = 0.1) the stuck spring does not grow; above it (ω dt = 0.67
    for a = 0.06) the engine's stuck disc grows by the predicted factor per step (a mode that flips sign every
    step, until the Coulomb cap bounds its force)."""
    threshold = blowup_trace.shear_spring_threshold()
    assert 0.5 < threshold < 0.65
    assert stuck_disc_speed(0.1, 30) < 1.05
    omega_dt = 5e-5 * math.sqrt(1e6 / (0.5 * math.pi * 0.06 ** 2))
    factor = blowup_trace.shear_spring_amplification(omega_dt)
    assert omega_dt > threshold and factor > 1.1
    assert stuck_disc_speed(0.06, 30) / stuck_disc_speed(0.06, 20) == pytest.approx(factor ** 10, rel=0.2)
