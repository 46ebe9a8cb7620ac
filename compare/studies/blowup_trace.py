"""Trace a run's blow-up to its source: step the reference engine (lee1993, energy ledger on) from a packing,
keep every contact's forces and powers over the last ``window`` steps, and when the run blows up (or ends)
report what fed the energy: the ledger's terms over the window and the contacts that put energy in
(:mod:`compare.observables.contact_work`).

Usage: ``python -m compare.studies.blowup_trace SCENE --packing FILE [--set KEY=VALUE ...] [--integrator I]
[--steps N] [--window W] --out RESULT.json``. Not a study of the report: a diagnostic, run by hand.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections import deque

import numpy as np

from compare.observables import contact_work
from reference import engine, packing, walls
from reference.cli import command_line_scene
from reference.forces import BlowUp
from reference.integrators import GEAR_CORRECTOR, PASCAL

# the rows of a window table that the contacts are ranked by
RANKINGS = ("cap_feed", "friction_gain", "normal_gain", "max_overlap")
SAMPLE_EVERY = 25  # steps between ledger samples (the presets' sample_every)
LEDGER_TERMS = ("kinetic", "potential", "normal_elastic", "tangential_elastic", "damping", "stick_work",
                "slide_work", "wall_left", "wall_right", "wall_bottom")


class PhasedWalls(walls.WallMotion):
    """The scene's wall motions with every sine started at phase φ0: d(t) = A [sin(ωt + φ0) - sin φ0], so that
    each vibrating wall starts from its rest plane with velocity A ω cos φ0 (φ0 = -π/2: at rest, accelerating
    towards the box at A ω²). The scene schema has no phase; this is the drive such an option would give."""

    def __init__(self, scenes: list[dict], phase: float):
        super().__init__(scenes)
        self.phase = phase

    def normal_reach(self) -> np.ndarray:
        return (1.0 + abs(math.sin(self.phase))) * super().normal_reach()

    def positions(self, t: float) -> np.ndarray:
        return self.rest + self.velocity * t + self.amplitude * (np.sin(self.omega * t + self.phase)
                                                                 - math.sin(self.phase))

    def velocities(self, t: float) -> np.ndarray:
        return self.velocity + self.amplitude * self.omega * np.cos(self.omega * t + self.phase)


def shear_spring_amplification(omega_dt: float) -> float:
    """Growth factor per step (largest |eigenvalue|) of a stuck lee1993 tangential spring under the reference's
    Gear step, ω dt = sqrt(k_s / m_e) dt: the step predicts the scaled derivatives, adds v_pred dt to ds, takes
    the force -k_s ds and corrects (:class:`reference.integrators.Gear5` with :func:`reference.laws.lee1993`).
    Above 1 the contact's oscillation grows every step until the Coulomb cap bounds the force."""
    square = omega_dt * omega_dt

    def step(state: np.ndarray) -> np.ndarray:  # state: the 6 scaled derivatives (dt = 1), then ds
        predicted = PASCAL @ state[:6]
        ds = state[6] + predicted[1]
        return np.concatenate((predicted + GEAR_CORRECTOR * (-0.5 * square * ds - predicted[2]), [ds]))

    return float(np.abs(np.linalg.eigvals(np.column_stack([step(e) for e in np.eye(7)]))).max())


def shear_spring_threshold(low: float = 0.1, high: float = 2.0) -> float:
    """The largest ω dt at which :func:`shear_spring_amplification` stays 1 (to 1e-9), by bisection."""
    for _ in range(50):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if shear_spring_amplification(middle) <= 1 + 1e-9 else (low, middle)
    return low


def start(scene: dict, start_state: dict, integrator: str, phase: float | None = None) -> engine.Simulation:
    """A Simulation of the scene from a packing (radius, pos, vel), with the ledger and the contact records on;
    ``phase``: start the vibrating walls at this phase (:class:`PhasedWalls`, rad; None: the scene's sine)."""
    motion = None if phase is None else PhasedWalls([scene], phase)
    sim = engine.Simulation(scene, start_state["radius"], start_state["pos"], start_state["vel"], "lee1993",
                            integrator, ledger=True, wall_motion=motion)
    sim.field.keep_contacts = True
    sim.evaluation = sim.evaluate_at(sim.integrator.pos, sim.integrator.vel, 0.0)  # records for step 0
    return sim


def ledger_sample(sim: engine.Simulation) -> dict:
    """The ledger's :data:`LEDGER_TERMS` of system 0 now, erg, with the step."""
    terms = sim.energy_terms()[0]
    walls, tangential = terms["wall_work"], terms["tangential_work"]
    return {"step": sim.step_count, "kinetic": float(sim.kinetic_energy()[0]),
            "potential": terms["potential_energy"], "normal_elastic": terms["normal_elastic_energy"],
            "tangential_elastic": terms["tangential_elastic_energy"], "damping": terms["damping_dissipation"],
            "stick_work": float(tangential[0]), "slide_work": float(tangential[1]), "wall_left": float(walls[0]),
            "wall_right": float(walls[1]), "wall_bottom": float(walls[2])}


def residual(sample: dict) -> float:
    """The ledger's balance B of one sample (erg); its change is the closure residual."""
    return (sample["kinetic"] + sample["potential"] + sample["normal_elastic"] + sample["damping"]
            - sample["wall_left"] - sample["wall_right"] - sample["wall_bottom"] - sample["stick_work"]
            - sample["slide_work"])


def drive(sim: engine.Simulation, steps: int, window: int, ks: tuple) -> dict:
    """Step until ``steps`` or a blow-up, one step at a time, keeping the last ``window`` steps' contact
    records and a ledger sample every :data:`SAMPLE_EVERY` steps, checking for a blow-up every
    ``run.sample_every`` steps as :func:`reference.engine.drive` does; ks: the (particle, side, bottom) k_s, dyn/cm.
    Returns ``failure`` (the message, None if it survived), ``samples``, the window's ``steps``, ``keys``,
    ``records`` and ``ks`` (per step), and each disc's ``disc_gain`` (N,) over the window, erg."""
    kept = deque(maxlen=window)
    samples, n, check_every = [ledger_sample(sim)], sim.field.n, sim.scene["run"]["sample_every"]
    failure = None
    mass, gravity = sim.field.mass, sim.scene["gravity"]
    while sim.step_count < steps:
        before = sim.integrator.vel.copy()
        sim.advance(1)
        rec, vel = sim.evaluation.contact_records(), sim.integrator.vel
        kept.append((sim.step_count, contact_work.contact_keys(rec["disc"], rec["other"], rec["wall"], n), rec,
                     contact_work.contact_stiffness(rec, *ks),
                     contact_work.disc_power(sim.evaluation.force, mass, gravity, before, vel),
                     0.5 * mass * (before * before).sum(axis=1), 0.5 * mass * (vel * vel).sum(axis=1)))
        if sim.step_count % check_every == 0:  # where the engine's run loop checks: at its samples
            try:
                sim.check()
            except BlowUp as err:
                failure = str(err)
        if sim.step_count % SAMPLE_EVERY == 0 or failure:
            samples.append(ledger_sample(sim))
        if failure:
            break
    steps_, keys, records, stiffness, powers, kinetic_before, kinetic_after = zip(*kept)
    return {"failure": failure, "samples": samples, "steps": list(steps_), "keys": list(keys),
            "records": list(records), "ks": list(stiffness),
            "disc_gain": contact_work.disc_gain(kinetic_before[0], kinetic_after[-1], np.array(powers), sim.field.dt)}


def window_terms(samples: list[dict], steps: int) -> dict:
    """Each ledger term's change over the last ``steps`` steps of the samples (erg), with ``residual``."""
    last = samples[-1]
    first = next(s for s in samples if s["step"] >= last["step"] - steps)
    out = {k: last[k] - first[k] for k in LEDGER_TERMS}
    out.update(residual=residual(last) - residual(first), from_step=first["step"], to_step=last["step"])
    return out


def disc_context(sim: engine.Simulation, disc: int) -> dict:
    """Where a disc is now: radius (cm), position (cm, from the left wall and the plate's rest plane), speed."""
    pos, vel = sim.integrator.pos[disc], sim.integrator.vel[disc]
    return {"disc": disc, "radius": float(sim.field.radius[disc]), "x": float(pos[0]), "y": float(pos[1]),
            "speed": float(np.hypot(*vel))}


def disc_contacts(table: dict, disc: int, n: int) -> list[dict]:
    """The contacts of one disc in a window table: name, steps touching and at the cap, and the works (erg)."""
    mine = np.flatnonzero(table["key"] // (n + 3) == disc)
    mine = np.union1d(mine, np.flatnonzero(table["key"] % (n + 3) == disc))
    return [{"contact": contact_work.describe_key(table["key"][i], n), "touching": int(table["touching"][i]),
             "at_cap": int(table["at_cap"][i]), "stick": float(table["stick"][i]), "slide": float(table["slide"][i]),
             "cap_feed": float(table["cap_feed"][i]), "max_overlap": float(table["max_overlap"][i])} for i in mine]


def report(sim: engine.Simulation, result: dict, count: int = 5) -> dict:
    """The findings of :func:`drive`: ledger terms over the last 100 steps and the whole window, the contacts
    that fed the most (by :data:`RANKINGS`) and the discs that gained the most beyond the work done on them,
    with where they are, and the share of complete contact lives in the window whose tangential work was
    positive."""
    n, steps = sim.field.n, result["steps"]
    table = contact_work.window_table(steps, result["keys"], result["records"], result["ks"], sim.field.dt)
    feeders = {by: contact_work.top_feeders(table, n, count, by) for by in RANKINGS}
    for rows in feeders.values():
        for row in rows:
            disc = int(row["contact"].split()[1])
            row["disc_now"] = disc_context(sim, disc)
    return {"failure": result["failure"], "last_step": sim.step_count, "window": [steps[0], steps[-1]],
            "ledger_last_100": window_terms(result["samples"], 100),
            "ledger_window": window_terms(result["samples"], steps[-1] - steps[0]),
            "window_totals": {name: float(table[name].sum()) for name in
                              (*contact_work.SUMS, "friction_gain", "normal_gain")},
            "feeders": feeders,
            "gaining_discs": [dict(disc_context(sim, int(d)), gain=float(result["disc_gain"][d]),
                                   contacts=disc_contacts(table, int(d), n))
                              for d in np.argsort(-result["disc_gain"])[:count]],
            "positive_friction": contact_work.positive_friction_share(table, steps[0], steps[-1]),
            "kinetic_max": max(s["kinetic"] for s in result["samples"])}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m compare.studies.blowup_trace", description=__doc__)
    parser.add_argument("scene")
    parser.add_argument("--packing", required=True)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--integrator", default="gear5", choices=("gear5", "leapfrog"))
    parser.add_argument("--steps", type=int, help="steps to run (default: the scene's run.steps)")
    parser.add_argument("--window", type=int, default=500, help="steps of per-contact records kept (default 500)")
    parser.add_argument("--phase", type=float, help="start the vibrating walls at this phase, rad (-1.5708: "
                        "from rest; default: the scene's sine, at its peak velocity)")
    parser.add_argument("--out", required=True, help="JSON file of the findings")
    args = parser.parse_args(argv)
    scene = command_line_scene(args.scene, args.overrides, args.steps)
    sim = start(scene, packing.load_packing(args.packing, scene), args.integrator, args.phase)
    ks = tuple(scene["contact"][kind]["ks"] for kind in ("particle", "side", "bottom"))
    result = drive(sim, scene["run"]["steps"], args.window, ks)
    found = {"scene": args.scene, "set": args.overrides, "packing": args.packing, "integrator": args.integrator,
             "phase": args.phase,
             "dt": scene["run"]["dt"], "options": scene["options"], **report(sim, result)}
    with open(args.out, "w") as out:
        json.dump(found, out, indent=1)
    print(json.dumps({k: found[k] for k in ("failure", "last_step", "ledger_last_100")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
