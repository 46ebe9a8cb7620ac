"""Per-contact energy accounting over a window of steps: which contact fed the energy, and by which force.

Input: the per-step contact records of :meth:`reference.forces.Evaluation.contact_records` (one dict of (C,)
arrays per step, C the touching contacts of that step). A contact is named by a key that stays the same while
it lasts (:func:`contact_keys`): disc i and disc j of a pair, or disc i and a wall.

Per contact, over the steps of the window (rectangle rule, dt × the power of each step's evaluation), erg:

* ``stick``, ``slide``: the work of the spring-or-Coulomb tangential force f_t on the relative motion, ∫ f_t v_s
  dt, below and at the Coulomb cap (the ledger's ``tangential_work`` columns, contact by contact);
* ``cap_feed``: the part of ``slide`` done while the at-cap power was positive, ∫ max(f_t v_s, 0) dt at the
  cap: 0 for a Coulomb slider, which always opposes the slip; under the total-ds reading the cap force points
  against the accumulated ds and pushes along the motion after a reversal;
* ``normal``: the work of the elastic normal force, ∫ k_n δ^{3/2} v_n dt;
* ``damping``: the energy the viscous parts took out, ≥ 0;
* ``friction_gain`` = stick + slide + ΔE_t and ``normal_gain`` = normal + ΔE_n, with E_t = f_t² / 2 k_s and
  E_n = (2/5) k_n δ^{5/2} at the contact's first and last step in the window: what the force put into the
  motion beyond the energy its spring gave back. A passive friction law has friction_gain ≤ 0; an exact
  integration has normal_gain = 0, so a positive one is energy the time stepping made at that contact.

The ledger's powers are those of each step's evaluation (for Gear, at the predicted state); what the time
stepping itself adds shows as the ledger's closure residual. :func:`disc_gain` finds the discs that hold it.
"""
from __future__ import annotations

import numpy as np

WALL_NAMES = ("left", "right", "bottom")
SUMS = ("stick", "slide", "cap_feed", "normal", "damping")


def contact_keys(disc, other, wall, n: int) -> np.ndarray:
    """One int64 key per contact, (C,): disc (n + 3) + j for a pair (disc, j), disc (n + 3) + n + wall at a
    wall; disc, other, wall (C,) as in the records (other -1 at a wall, wall -1 for a pair); n discs."""
    disc = np.asarray(disc, np.int64)
    return disc * (n + 3) + np.where(np.asarray(wall) < 0, other, n + np.asarray(wall))


def describe_key(key: int, n: int) -> str:
    """A contact's key as text: 'disc 12 - disc 40' or 'disc 12 - bottom wall'."""
    disc, rest = divmod(int(key), n + 3)
    return f"disc {disc} - " + (f"disc {rest}" if rest < n else f"{WALL_NAMES[rest - n]} wall")


def contact_stiffness(records: dict, ks_pair: float, ks_side: float, ks_bottom: float) -> np.ndarray:
    """k_s of each contact, (C,), dyn/cm, from the three parameter sets (particle, sidewall, bottom)."""
    return np.choose(np.asarray(records["wall"]) + 1, (ks_pair, ks_side, ks_side, ks_bottom))


def step_powers(records: dict) -> dict:
    """Per-contact powers of one step's records, (C,) each, erg/s: ``stick`` and ``slide`` (f_t v_s below and at
    the cap), ``cap_feed`` (the at-cap power where it is positive), ``normal`` (k_n δ^{3/2} v_n) and ``damping``
    (taken out)."""
    sliding = np.asarray(records["sliding"], bool)
    tangential = np.asarray(records["tangential"], float)
    slide = np.where(sliding, tangential, 0.0)
    return {"stick": np.where(sliding, 0.0, tangential), "slide": slide, "cap_feed": np.maximum(slide, 0.0),
            "normal": records["elastic"] * records["vn"], "damping": np.asarray(records["damping"], float)}


def stored(records: dict, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normal and tangential elastic energy of each contact, (C,) each, erg: 0.4 k_n δ^{3/2} δ and f_t² / 2 k_s."""
    friction = records["friction"]
    return 0.4 * records["elastic"] * records["overlap"], np.divide(friction * friction, 2.0 * ks,
                                                                    out=np.zeros(len(ks)), where=ks > 0)


def window_table(steps: list[int], keys: list[np.ndarray], records: list[dict], ks: list[np.ndarray],
                 dt: float) -> dict:
    """Per-contact totals over a window of consecutive steps, one row per contact seen, (K,) each.

    steps: the step number of each record; keys, records, ks: per step, (C_t,) each (:func:`contact_keys`,
    :meth:`~reference.forces.Evaluation.contact_records`, :func:`contact_stiffness`); dt in s. Rows: ``key``;
    ``first``, ``last`` (steps) and ``touching`` (number of steps); the :data:`SUMS` (erg); ``max_overlap`` (cm);
    ``at_cap`` (steps at the Coulomb cap); ``friction_gain``, ``normal_gain`` (erg, module docstring).
    """
    all_keys = np.concatenate(keys)
    unique, row = np.unique(all_keys, return_inverse=True)
    k = len(unique)
    step_of = np.concatenate([np.full(len(x), s) for s, x in zip(steps, keys)])
    powers = [step_powers(r) for r in records]
    table = {"key": unique, "touching": np.bincount(row, minlength=k)}
    for name in SUMS:
        table[name] = dt * np.bincount(row, np.concatenate([p[name] for p in powers]), k)
    table["at_cap"] = np.bincount(row, np.concatenate([r["sliding"] for r in records]).astype(float), k)
    table["max_overlap"] = np.zeros(k)
    np.maximum.at(table["max_overlap"], row, np.concatenate([r["overlap"] for r in records]))
    energy_n, energy_t = zip(*(stored(r, s) for r, s in zip(records, ks)))
    index, first, last = np.arange(len(row)), np.empty(k, np.int64), np.empty(k, np.int64)
    last[row] = index  # records in step order; of repeated indices the last assignment wins: the latest record
    first[row[::-1]] = index[::-1]  # and here the earliest
    for name, values in (("normal", np.concatenate(energy_n)), ("friction", np.concatenate(energy_t))):
        table[f"{name}_stored_change"] = values[last] - values[first]
    table["first"], table["last"] = step_of[first], step_of[last]
    table["friction_gain"] = table["stick"] + table["slide"] + table.pop("friction_stored_change")
    table["normal_gain"] = table["normal"] + table.pop("normal_stored_change")
    return table


def top_feeders(table: dict, n: int, count: int = 5, by: str = "friction_gain") -> list[dict]:
    """The ``count`` contacts of a :func:`window_table` with the largest ``by`` (erg), as dicts with a ``contact``
    text (:func:`describe_key`) and that row's values (floats)."""
    best = np.argsort(-table[by], kind="stable")[:count]
    return [{"contact": describe_key(table["key"][i], n), **{name: float(v[i]) for name, v in table.items()
                                                             if name != "key"}} for i in best]


def complete_lives(table: dict, window_first: int, window_last: int) -> np.ndarray:
    """Rows of a :func:`window_table` whose contact began and ended inside the window (bool (K,)): seen
    first after its first step and last before its last, so that its whole life is in the sums."""
    return (table["first"] > window_first) & (table["last"] < window_last)


def positive_friction_share(table: dict, window_first: int, window_last: int) -> dict:
    """How often the tangential force did net positive work over a whole contact life, among the contacts
    that lived and ended inside the window (:func:`complete_lives`; at both ends f_t = 0, so the life's net
    work is stick + slide): ``lives``, ``share_of_contacts``, ``share_of_time`` (of their touching steps),
    ``gain`` (erg, the sum of the positive lives' work) and ``loss`` (erg, minus the sum of the others')."""
    whole = complete_lives(table, window_first, window_last)
    work = (table["stick"] + table["slide"])[whole]
    time = table["touching"][whole].astype(float)
    positive = work > 0
    return {"lives": int(whole.sum()), "share_of_contacts": float(positive.mean()) if len(work) else float("nan"),
            "share_of_time": float(time[positive].sum() / time.sum()) if len(work) else float("nan"),
            "gain": float(work[positive].sum()), "loss": float(-work[~positive].sum())}


def disc_power(force, mass, gravity: float, vel_before, vel_after) -> np.ndarray:
    """Power of the contact forces and gravity on each disc over one step, (N,), erg/s: (F + m g) · v̄, with
    force (N, 2) dyn of the step's evaluation, mass (N,) g, gravity g cm/s² (pointing down) and v̄ the mean of
    the velocities (N, 2, cm/s) before and after the step."""
    v = 0.5 * (vel_before + vel_after)
    return force[:, 0] * v[:, 0] + (force[:, 1] - mass * gravity) * v[:, 1]


def disc_gain(kinetic_first, kinetic_last, powers, dt: float) -> np.ndarray:
    """Kinetic energy each disc gained beyond the work done on it over a window, (N,), erg: ΔE_kin - dt Σ P,
    from its kinetic energy (N,) at the window's ends and the :func:`disc_power` of each step (S, N). 0 up to
    the integration error; a disc the time stepping feeds has a large positive gain."""
    return kinetic_last - kinetic_first - dt * np.sum(powers, axis=0)
