"""Time integrators: Gear's 6-value predictor–corrector (the paper's) and leapfrog (YADE's step order).

Both advance positions and velocities (N, 2) of the discs by one step of ``dt`` under contact forces from a
:class:`reference.forces.ForceField` and gravity (0, -g). Wall positions are exact functions of time.

* ``gear5``: scaled derivatives r_k = dt^k/k! d^k x/dt^k, k = 0..5 (array (6, N, 2)); Pascal-triangle
  predictor; forces from the predicted positions and velocities; corrector r_k += c_k Δ with
  Δ = dt²/2 a(r_p, v_p) − r_2p and c = (3/16, 251/360, 1, 11/18, 1/6, 1/60) (Allen & Tildesley, for
  velocity-dependent forces). Shear histories advance once per step, with the predicted velocity.
* ``leapfrog``: forces from x_n and v_{n-1/2} with the wall velocity (x_w(t_n) − x_w(t_n − dt))/dt, then
  v += dt a, x += dt v — YADE's ``NewtonIntegrator``.

Each is built from the field, the starting positions and velocities (N, 2), gravity g (cm/s²) and the contact
forces at t = 0 (N, 2, dyn); ``step(t, histories)`` evaluates the field once, with the contact histories of the
last accepted step, and returns that :class:`reference.forces.Evaluation`, which holds the new histories.
"""
from __future__ import annotations

import math

import numpy as np

GEAR_CORRECTOR = np.array([3.0 / 16.0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0])
GEAR_CORRECTOR_POSITION_ONLY_C0 = 3.0 / 20.0
PASCAL = np.array([[math.comb(col, row) for col in range(6)] for row in range(6)], float)


def taylor_predict(r: np.ndarray) -> np.ndarray:
    """Pascal-triangle predictor applied in place to scaled derivatives r (6, N, 2); returns r.

    Equal to ``PASCAL @ r`` as 15 additions in a fixed order, r_j += r_(j+1) for k = 0..4 and j = 4..k (the
    result does not depend on a BLAS kernel, unlike a matrix product, whose rounding varied with memory
    alignment). The additions of one wavefront s = k + 4 - j read only results of wavefront s - 1, so each
    wavefront is one slice addition (its input is read before it is written): 5 passes, the same sums.
    """
    for s in range(5):
        r[4 - s:5] += r[5 - s:6]
    return r


def per_component(mass: np.ndarray, gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """Each disc's mass and gravity (0, -g) as (N, 2) arrays, one value per force component: dividing and
    adding contiguous arrays gives the same values as broadcasting (N, 1) and (2,), several times faster."""
    return np.repeat(mass, 2).reshape(-1, 2), np.tile([0.0, -gravity], (len(mass), 1))


class Gear5:
    """Gear 6-value predictor–corrector for x'' = F(x, x')/m + g."""

    name = "gear5"

    def __init__(self, field, pos, vel, gravity, force, corrector=GEAR_CORRECTOR, derivatives=None):
        """``derivatives``: optional (a, x''', x'''', x''''') arrays (N, 2) for a consistent start;
        by default a comes from ``force``, the contact forces at t = 0, and the higher derivatives are 0."""
        self.field, self.dt = field, field.dt
        self.mass, self.gravity = per_component(field.mass, gravity)
        self.c = np.asarray(corrector, float)
        self.r = np.zeros((6,) + np.shape(pos))
        self.delta, self.correction = np.empty(np.shape(pos)), np.empty(self.r.shape)  # reused by every step
        self.r[0], self.r[1] = pos, np.asarray(vel) * self.dt
        if derivatives is None:
            derivatives = (self.acceleration(force), 0.0, 0.0, 0.0)
        for k, d in enumerate(derivatives, start=2):
            self.r[k] = d * self.dt ** k / math.factorial(k)

    def metadata(self) -> dict:
        return {"name": self.name, "corrector": self.c.tolist(), "values": 6}

    def acceleration(self, force, out=None):
        """force / m + g, (N, 2), cm/s², from the contact forces (N, 2), dyn; into ``out`` when given."""
        return np.add(np.divide(force, self.mass, out=out), self.gravity, out=out)

    @property
    def pos(self):
        return self.r[0]

    @property
    def vel(self):
        return self.r[1] / self.dt

    def step(self, t: float, histories):
        """Advance from t to t + dt; returns the evaluation at the predicted state."""
        predicted = taylor_predict(self.r)
        t1 = t + self.dt
        ev = self.field.evaluate(predicted[0], predicted[1] / self.dt, self.field.wall_positions(t1),
                                 self.field.wall_velocities(t1), histories)
        delta = self.acceleration(ev.force, out=self.delta)
        np.multiply(0.5 * self.dt ** 2, delta, out=delta)
        np.subtract(delta, predicted[2], out=delta)
        predicted += np.multiply(self.c[:, None, None], delta, out=self.correction)  # r_k += c_k Δ
        return ev

    def state(self) -> dict:
        return {"r": self.r.copy()}

    def restore(self, state: dict) -> None:
        self.r = state["r"].copy()


class Leapfrog:
    """YADE's leapfrog: v_{n+1/2} = v_{n-1/2} + dt a(x_n, v_{n-1/2}); x_{n+1} = x_n + dt v_{n+1/2}."""

    name = "leapfrog"

    def __init__(self, field, pos, vel, gravity, force=None):
        """``force`` is not used: every step begins with its own evaluation at x_n."""
        self.field, self.dt = field, field.dt
        self.mass, self.gravity = per_component(field.mass, gravity)
        self.pos, self.vel = np.array(pos, float), np.array(vel, float)

    def metadata(self) -> dict:
        return {"name": self.name, "order": "velocity then position (YADE NewtonIntegrator)"}

    def step(self, t: float, histories):
        """Advance from t to t + dt; returns the evaluation at x_n."""
        ev = self.field.evaluate(self.pos, self.vel, self.field.wall_positions(t), self.field.wall_step_velocities(t),
                                 histories)
        self.vel = self.vel + self.dt * (ev.force / self.mass + self.gravity)
        self.pos = self.pos + self.dt * self.vel
        return ev

    def state(self) -> dict:
        return {"pos": self.pos.copy(), "vel": self.vel.copy()}

    def restore(self, state: dict) -> None:
        self.pos, self.vel = state["pos"].copy(), state["vel"].copy()


INTEGRATORS = {"gear5": Gear5, "leapfrog": Leapfrog}
