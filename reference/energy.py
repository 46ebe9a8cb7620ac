"""The energy ledger of a run: where each system's energy goes, in erg, for the ``lee1993`` law.

State terms, from the state at a sample (each (B,) for B systems):

* kinetic Σ ½ m v² (the ``kinetic_energy`` series) and gravitational Σ m g y (y from the bottom's rest plane);
* normal elastic Σ (2/5) k_n δ^{5/2} = Σ (2/5) (k_n δ^{3/2}) δ over the contacts that touch, walls included: the
  Hertz spring stores only the elastic part of F_n, whatever the sign of the literal F_n;
* tangential elastic Σ f_t² / (2 k_s), f_t = -sign(ds) min(k_s |ds|, μ |F_n|) the spring-or-Coulomb part of F_s:
  k_s ds²/2 below the cap; at the cap the energy of a spring that holds the cap force, (μ F_n)² / (2 k_s), for
  both readings of ds (the total ds's own k_s ds²/2 is held by no force, so nothing could give it back).

Cumulative terms, integrals of powers over time (the :data:`POWERS` columns, (B,) each):

* ``damping``: energy taken out by the viscous parts, -∫ Σ [(F_n - k_n δ^{3/2}) v_n + (F_s - f_t) v_s] dt,
  ≥ 0 (normal damping, the shear damping γ_s, and in the clamped reading the clamp, which only removes force
  while separating);
* ``stick`` and ``slide``: the work ∫ Σ f_t v_s dt of the tangential spring-or-Coulomb force on the relative
  motion, while the contact is below the cap and while it is at the cap (negative: taken from the motion);
* ``wall_left``, ``wall_right``, ``wall_bottom``: the work of each wall on the discs, ∫ F_w · v_w dt, F_w the
  wall's force on the discs and v_w its prescribed velocity (positive: energy fed in).

With v_n = v·n = -dδ/dt the contact power F_n v_n + F_s v_s is -d(normal elastic)/dt - damping rate + f_t v_s,
so in continuous time the ledger closes exactly:
E_kin + E_pot + E_n - Σ W_walls + D - W_stick - W_slide = constant. The tangential elastic energy is the part of
-W_stick - W_slide still stored; the rest, -W_t - ΔE_t, is what friction has lost (negative would be a gain).

Accumulation: the trapezoidal rule over the powers of successive steps' evaluations (at the state each step's
forces were computed from), W += dt (P_n + P_{n+1}) / 2, second order in dt, as a running sum of the powers.
Checkpoints keep the running sums, one row per system (:meth:`Ledger.state`). Every sum over
contacts is a ``bincount`` in contact order, so a member of a batch gets the sums of its solo run bit for bit.
"""
from __future__ import annotations

import numpy as np

POWERS = ("damping", "stick", "slide", "wall_left", "wall_right", "wall_bottom")


def contact_powers(fn, fs, vn, vs, terms: dict, gs) -> tuple[np.ndarray, np.ndarray]:
    """Damping power (taken out) and tangential power (of f_t on the motion) of M contacts, (M,) each, erg/s.

    fn, fs: the applied forces along n and s (M,), dyn; vn, vs (M,), cm/s; ``terms``: :func:`reference.laws.lee1993`'s
    ``elastic`` and ``friction`` (M,), dyn; every force 0 where a contact does not touch; gs: γ_s, (M,) or a
    scalar (at 0 the viscous shear term, exactly 0, is left out).
    """
    friction = terms["friction"]
    damping = (terms["elastic"] - fn) * vn
    if not isinstance(gs, float) or gs != 0.0:
        damping += (friction - fs) * vs
    return damping, friction * vs


def power_sums(damping, tangential, sliding, system, wall_fx, wall_fy, wall_slot, n_systems: int) -> np.ndarray:
    """Per-system sums of one evaluation in one ``bincount``, (9 B,): damping, below-cap and at-cap tangential
    power (B each, erg/s; ``sliding`` (M,) bool picks the row of each contact's tangential power), then the
    walls' forces on the discs, (B, 3, 2) flattened (dyn).

    damping, tangential, sliding, system: (M,), system each contact's; wall_fx, wall_fy, wall_slot: (K,) for the
    wall contacts, wall_slot = 3 b + wall. Each bin adds its values in contact order.
    """
    b = n_systems
    wall_bin = 2 * wall_slot + 3 * b
    # one system: every contact's system is 0, so the tangential rows are 1 + sliding (the same slots)
    tangential_bin = 1 + sliding if b == 1 else system + b * (1 + sliding)
    slot = np.concatenate((system, tangential_bin, wall_bin, wall_bin + 1))
    return np.bincount(slot, np.concatenate((damping, tangential, wall_fx, wall_fy)), 9 * b)


def stored_energies(overlap, terms: dict, ks, system, n_systems: int) -> np.ndarray:
    """Normal and tangential elastic energy per system, (B, 2), erg: Σ 0.4 k_n δ^{3/2} δ and Σ f_t² / (2 k_s).

    overlap (M,) cm (any value where a contact does not touch: its forces are 0); ``terms``: the law's
    ``elastic`` and ``friction`` (M,), 0 where a contact does not touch; ks (M,) or a scalar, dyn/cm (a contact
    with k_s = 0 stores nothing); system (M,).
    """
    friction = terms["friction"]
    tangential = np.divide(friction * friction, 2.0 * np.asarray(ks, float), out=np.zeros(len(friction)),
                           where=np.asarray(ks) > 0)
    slot = np.concatenate((system, system + n_systems))
    values = np.concatenate((0.4 * terms["elastic"] * overlap, tangential))
    return np.bincount(slot, values, 2 * n_systems).reshape(2, n_systems).T


def potential_energy(mass, y, gravity: float, system, n_systems: int) -> np.ndarray:
    """Gravitational energy Σ m g y per system, (B,), erg; mass (N,) g, y (N,) cm, gravity g cm/s²."""
    return np.bincount(system, mass * gravity * y, n_systems)


def by_system(values: np.ndarray) -> np.ndarray:
    """Values in the layout of :func:`power_sums` (9 B,) as one row per system, (B, 9): damping, stick, slide,
    then the six wall components (left x, y, right x, y, bottom x, y)."""
    b = len(values) // 9
    return np.column_stack((values[:3 * b].reshape(3, b).T, values[3 * b:].reshape(b, 6)))


def flat(rows: np.ndarray) -> np.ndarray:
    """The inverse of :func:`by_system`: (B, 9) -> (9 B,)."""
    return np.concatenate((rows[:, :3].T.ravel(), rows[:, 3:].ravel()))


class Ledger:
    """The cumulative terms of B systems, integrated over the steps' evaluations by the trapezoidal rule.

    Each evaluation gives its :func:`power_sums` (9 B,) and the walls' velocities (B, 3, 2); its power vector
    is those sums with each wall force component times the wall's velocity component (9 B,, erg/s). With
    S = P_0 + ... + P_n, the integral to step n is dt (S - (P_0 + P_n) / 2), so that a step costs a product and
    a sum. :meth:`start` takes the evaluation at t = 0, :meth:`add` each step's.
    """

    def __init__(self, n_systems: int, dt: float):
        self.dt, self.weight, self.weight_of = dt, np.ones(9 * n_systems), None
        self.first = self.last = self.sum = np.zeros(9 * n_systems)

    def power(self, sums: np.ndarray, wall_vel: np.ndarray) -> np.ndarray:
        """The power vector (9 B,) of one evaluation."""
        if wall_vel is not self.weight_of:  # walls that do not vibrate pass one read-only array every step
            self.weight[len(sums) // 3:] = wall_vel.reshape(-1)
            self.weight_of = wall_vel if not wall_vel.flags.writeable else None
        return sums * self.weight

    def start(self, sums: np.ndarray, wall_vel: np.ndarray) -> None:
        """The evaluation at t = 0: nothing integrated yet."""
        self.first = self.last = self.power(sums, wall_vel)
        self.sum = self.first.copy()

    def add(self, sums: np.ndarray, wall_vel: np.ndarray) -> None:
        """One step: the :func:`power_sums` of its evaluation and the walls' velocities it used."""
        self.last = self.power(sums, wall_vel)
        self.sum += self.last

    @property
    def total(self) -> np.ndarray:
        """The integrals of the :data:`POWERS` from t = 0 to the last step, (B, 6), erg."""
        rows = by_system(self.dt * (self.sum - 0.5 * (self.first + self.last)))
        return np.column_stack((rows[:, :3], rows[:, 3::2] + rows[:, 4::2]))

    def state(self) -> dict:
        """The running sums, one row per system, (B, 9) each (:func:`by_system`)."""
        return {"sum": by_system(self.sum), "first": by_system(self.first), "last": by_system(self.last)}

    def restore(self, state: dict) -> None:
        self.sum, self.first, self.last = flat(state["sum"]), flat(state["first"]), flat(state["last"])
