"""Tier 0: the energy ledger of the reference engine (reference/energy.py) and its reader
(compare/observables/energy.py).

Scenes are one or two discs with explicit starts (deterministic: no random numbers), gear5, written through the
run writer and read back. Tolerances:

* Closure (a). The residual R(t) of the ledger is the integrator's energy error plus the trapezoidal rule's error
  on the powers, both O(dt²) here (measured orders 2 to 3: the Hertz force's onset, F ∝ t^{3/2}, and the damping
  force's jump at contact limit the integrator's order; the trapezoidal rule is second order). So halving dt
  must divide max |R| by at least 2^1.5 (order ≥ 1.5), and at dt = 4 µs (about 250 steps per contact) max |R|
  must stay below 1e-4 of the energy that went through the ledger (measured: about 4e-6). A sign error in any
  term leaves an O(1) residual that does not shrink with dt and fails both.
* Friction (b, d). A passive Coulomb slider cannot feed energy: its at-cap power -μ|F_n| |v_s| ≤ 0, so the
  cumulative at-cap work never rises. Between samples it may rise by round-off only: 1e-9 of the work done.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from compare.observables import energy as ledger_reader
from reference import energy, engine
from reference.outputs import LEDGER_KEYS, load_run
from tests.support.yade_runs import tiny_scene

A, G = 0.1, 980.0
MASS = 0.5 * math.pi * A * A  # disc mass at density 0.5, g
ORDER_AT_LEAST = 1.5
CLOSURE_SHARE = 1e-4
ROUND_OFF = 1e-9


def run_scene(scene: dict, out, ledger: bool = True) -> dict:
    """Run an explicit-start scene through the engine and its writer; the series read back."""
    p = scene["particles"]
    engine.run(scene, np.array(p["radius"]), np.array(p["pos"]), np.array(p["vel"]), out, ledger=ledger)
    return load_run(out)[1]


def frictionless_scene(dt: float) -> dict:
    """Two damped discs, μ = 0 everywhere, dropped onto a plate vibrating at 20 Hz under gravity (20 ms): the
    walls do work, damping dissipates, contacts open and close (disc–plate and disc–disc)."""
    contact = {"bottom": {"mu": 0.0, "gn": 500.0}, "particle": {"mu": 0.0, "gn": 500.0}, "side": {"mu": 0.0}}
    walls = {"bottom": {"motion": "sine", "amplitude": [0.0, 0.05], "frequency": 20.0}}
    steps = int(round(0.02 / dt))
    return tiny_scene([[0.5, A + 0.005], [0.5, 3 * A + 0.02]], [A, A], [[0.0, -20.0], [0.0, 0.0]], dt=dt,
                      gravity=G, steps=steps, sample_every=steps // 40, contact=contact, walls=walls)


def closure(tmp_path, dt: float) -> tuple[float, float]:
    """(max |R|, throughput) of the frictionless scene at time step dt, erg."""
    series = run_scene(frictionless_scene(dt), tmp_path / f"dt{dt:g}")
    totals = ledger_reader.window_totals(series, 0)
    return float(np.abs(ledger_reader.closure_residual(series)).max()), totals["throughput"]


def closes(tmp_path, dt: float = 4e-6) -> tuple[bool, float, float, float]:
    """Whether the ledger closes to the integrator's error (module docstring): (verdict, max |R| at dt and at
    dt/2, throughput)."""
    coarse, throughput = closure(tmp_path, dt)
    fine, _ = closure(tmp_path, dt / 2)
    return coarse / fine >= 2 ** ORDER_AT_LEAST and coarse <= CLOSURE_SHARE * throughput, coarse, fine, throughput


def test_the_ledger_closes_to_the_integrators_error_without_friction(tmp_path):
    ok, coarse, fine, throughput = closes(tmp_path)
    assert throughput > 5.0  # erg: the walls and the damping moved energy (about 5.6 in, 3.8 out)
    assert ok, f"max |R| {coarse:.3g} erg at dt, {fine:.3g} at dt/2, throughput {throughput:.3g}"


def flip_damping(original):
    return lambda *args: tuple(s * v for s, v in zip((-1.0, 1.0), original(*args)))


def flip_bottom_wall(original):
    def total(self):
        out = original.fget(self).copy()
        out[:, 5] *= -1.0
        return out
    return property(total)


@pytest.mark.parametrize("plant", ["damping", "bottom wall"])
def test_a_planted_sign_error_fails_the_closure(tmp_path, monkeypatch, plant):
    if plant == "damping":
        monkeypatch.setattr(energy, "contact_powers", flip_damping(energy.contact_powers))
    else:
        monkeypatch.setattr(energy.Ledger, "total", flip_bottom_wall(energy.Ledger.total))
    ok, coarse, fine, throughput = closes(tmp_path)
    assert not ok, f"planted {plant} sign error not detected (max |R| {coarse:.3g}, {fine:.3g} erg)"
    assert coarse > 0.3 * throughput  # the residual is of the planted term's size (twice it), not round-off


def resting_height(kn: float) -> float:
    """Centre height of a disc resting on the bottom under gravity: a - (m g / k_n)^{2/3}, cm."""
    return A - (MASS * G / kn) ** (2.0 / 3.0)


def sliding_scene(v0: float = 30.0) -> dict:
    """One disc resting on the bottom (μ = 0.2, truncated history), launched along it at v0: it slides in one
    direction, decelerating at μ g, until it sticks (about 0.15 s)."""
    steps = 20000
    return tiny_scene([[0.5, resting_height(2e6)]], [A], [[v0, 0.0]], width=10.0, dt=1e-5, gravity=G, steps=steps,
                      sample_every=100, contact={"bottom": {"mu": 0.2}}, options={"shear_history": "truncated"})


def test_friction_takes_energy_out_of_monotone_sliding(tmp_path):
    v0 = 30.0
    terms = ledger_reader.ledger(run_scene(sliding_scene(v0), tmp_path / "slide"))
    slide, loss = terms["slide_work"], terms["friction_loss"]
    scale = 0.5 * MASS * v0 ** 2
    assert np.all(np.diff(slide) <= ROUND_OFF * scale), "at-cap work rose during monotone sliding"
    assert np.all(loss >= -ROUND_OFF * scale)
    # all the kinetic energy goes into sliding friction: -W_slide = ½ m v0² (the normal contact is at rest)
    assert -slide[-1] == pytest.approx(scale, rel=1e-3)
    # stuck at the end, it rocks on the undamped tangential spring with at most the cap's energy (μ m g)² / 2 k_s
    assert terms["kinetic"][-1] + terms["tangential_elastic"][-1] <= (0.2 * MASS * G) ** 2 / (2 * 1e4)


def shaken_plate_scene(shear_history: str) -> dict:
    """One disc on a plate shaken along x (A = 0.05 cm, 20 Hz: A ω² = 790 cm/s² > μ g = 196 cm/s²), so that it
    slides one way, then the other, every half cycle (three cycles)."""
    walls = {"bottom": {"motion": "sine", "amplitude": [0.05, 0.0], "frequency": 20.0}}
    return tiny_scene([[5.0, resting_height(2e6)]], [A], [[0.0, 0.0]], width=10.0, dt=1e-5, gravity=G, steps=15000,
                      sample_every=50, contact={"bottom": {"mu": 0.2}}, walls=walls,
                      options={"shear_history": shear_history})


def rises_and_falls(work: np.ndarray) -> tuple[float, float]:
    """The sums of the rises and of the falls of a cumulative work series (T,) between samples, erg."""
    step = np.diff(work)
    return float(step[step > 0].sum()), float(-step[step < 0].sum())


def test_the_total_shear_displacement_lets_friction_feed_energy_and_the_truncated_does_not(tmp_path):
    """Under Eq. (1b) with the total ds the cap force points against the accumulated ds, so after the sliding
    reverses it pushes along the motion: the at-cap work rises (a gain) until ds has come back. The truncated
    spring is cut back to the cap, unloads on reversal and slides against the motion: its at-cap work never
    rises, and friction as a whole never gains energy. Measured here: the total-ds cap gives back 99 % of what
    it takes (1.17 of 1.18 erg over three cycles), the truncated one nothing (it takes 1.78 erg)."""
    total = ledger_reader.ledger(run_scene(shaken_plate_scene("total"), tmp_path / "total"))
    truncated = ledger_reader.ledger(run_scene(shaken_plate_scene("truncated"), tmp_path / "truncated"))
    gained, lost = rises_and_falls(truncated["slide_work"])
    assert lost > 1.0  # erg: it slid (½ m (A ω)² = 0.31 erg per half cycle is the scale)
    assert gained <= ROUND_OFF * lost
    assert np.all(truncated["friction_loss"] >= -ROUND_OFF * lost)
    gained, lost = rises_and_falls(total["slide_work"])
    assert gained > 0.5 * lost, f"the total-ds cap fed {gained:.3g} erg back of {lost:.3g} taken"


def test_a_batch_member_has_its_solo_ledger_bit_for_bit(tmp_path):
    scenes = [frictionless_scene(8e-6), shaken_plate_scene("total")]
    members = [engine.Member(s, np.array(s["particles"]["radius"]), np.array(s["particles"]["pos"]),
                             np.array(s["particles"]["vel"]), tmp_path / f"b{k}") for k, s in enumerate(scenes)]
    for s in scenes:  # one batch needs one dt and one sampling
        s["run"].update(dt=8e-6, steps=2000, sample_every=50, snapshot_every=50)
    engine.run_batch(members, ledger=True)
    for k, s in enumerate(scenes):
        solo = run_scene(s, tmp_path / f"s{k}")
        batched = load_run(tmp_path / f"b{k}")[1]
        for key in LEDGER_KEYS + ("wall_force", "kinetic_energy"):
            assert np.array_equal(batched[key], solo[key]), key


def test_the_ledger_changes_no_force_and_old_runs_load_without_it(tmp_path):
    scene = shaken_plate_scene("total")
    scene["run"].update(steps=3000)
    with_ledger = run_scene(scene, tmp_path / "on")
    without = run_scene(scene, tmp_path / "off", ledger=False)
    assert not ledger_reader.has_ledger(without) and not any(k in without for k in LEDGER_KEYS)
    for key in ("snap_pos", "snap_vel", "wall_force", "kinetic_energy"):
        assert np.array_equal(with_ledger[key], without[key]), key
    with pytest.raises(ValueError, match="no energy ledger"):
        ledger_reader.ledger(without)


def test_a_resumed_run_continues_its_ledger_bit_for_bit(tmp_path):
    scene = shaken_plate_scene("total")
    scene["run"].update(steps=3000, checkpoint_every=1000)
    whole = run_scene(scene, tmp_path / "whole")
    p = scene["particles"]
    start = (np.array(p["radius"]), np.array(p["pos"]), np.array(p["vel"]))
    members = [engine.Member(scene, *start, tmp_path / "cut")]
    checkpoint = tmp_path / "cut" / engine.CHECKPOINT
    stop = {}

    def interrupt(done, total):
        if done >= 2000 and not stop:
            stop["at"] = done
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        engine.run_batch(members, progress=interrupt, checkpoint=checkpoint, ledger=True)
    engine.run_batch(members, checkpoint=checkpoint, resume=True, ledger=True)
    resumed = load_run(tmp_path / "cut")[1]
    for key in LEDGER_KEYS:
        assert np.array_equal(resumed[key], whole[key]), key


def test_window_totals_report_each_terms_change_over_the_window():
    steps = np.arange(0, 500, 100)
    series = {"step": steps, "kinetic_energy": np.array([5.0, 4.0, 3.0, 2.0, 1.0]),
              "potential_energy": np.zeros(5), "normal_elastic_energy": np.zeros(5),
              "tangential_elastic_energy": np.array([0.0, 0.5, 0.5, 0.5, 0.5]), "damping_dissipation": np.zeros(5),
              "wall_work": np.zeros((5, 3)), "tangential_work": np.column_stack((np.zeros(5), -np.arange(5.0)))}
    totals = ledger_reader.window_totals(series, 100, 300)
    assert totals["kinetic"] == -2.0 and totals["slide_work"] == -2.0 and totals["friction_loss"] == 2.0
    assert totals["residual"] == 0.0 and totals["throughput"] == 2.0
    assert np.array_equal(ledger_reader.closure_residual(series), np.zeros(5))
    with pytest.raises(ValueError, match="fewer than two samples"):
        ledger_reader.window_totals(series, 450)


def test_the_run_command_records_the_ledger_and_the_summary_shows_it(tmp_path):
    import json
    import subprocess
    import sys
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-m", "reference", "run", "asym-shear", "--quiet", "--steps", "2000", "--set",
                    "observables.transient_steps=1000", "--set", "box.n=30", "--ledger", "--out", str(out)],
                   check=True, capture_output=True)
    res = subprocess.run([sys.executable, "-m", "compare", "summary", str(out), "--json"], capture_output=True,
                         text=True, check=True)
    e = json.loads(res.stdout)[str(out)]["energy"]
    assert set(ledger_reader.TERMS) <= set(e)
    assert e["wall_left"] != 0.0 and e["wall_right"] != 0.0  # the sheared sidewalls do work
    text = subprocess.run([sys.executable, "-m", "compare", "summary", str(out)], capture_output=True, text=True,
                          check=True).stdout
    assert "energy over the window:" in text
    bad = subprocess.run([sys.executable, "-m", "reference", "run", "asym-shear", "--law", "hertz-mindlin",
                          "--ledger", "--out", str(tmp_path / "mindlin")], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "--ledger needs the lee1993 law" in bad.stderr
