"""One head-on impact of a damped Hertzian contact, integrated to high accuracy with SciPy.

Used to derive the Hertz–Mindlin parameter mapping (matching restitution) and as an independent reference
in tests. The contact obeys m δ'' = -F(δ, δ') from δ = 0, δ' = v0 until it ends: at δ = 0 when attraction is
allowed (``end='overlap'``), or as soon as F reaches 0 when it is not (``end='force'``; the clipped force then
stays 0 and the disc leaves with the velocity it has).

Every integration is bounded: at most :data:`MAX_EVALUATIONS` evaluations of the right-hand side, past which
:class:`ImpactNotEnded` is raised (an overdamped contact whose overlap only creeps back towards 0 never ends).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


# Right-hand sides per impact (about 0.2 s). Measured: 460 to 1,400 for the impacts of the presets' mapping and
# for Mindlin's at any β in [0, 20] and k_n in [1e3, 1e15]; at most 3,000 for Lee's at any damping that ends.
MAX_EVALUATIONS = 10_000


class ImpactNotEnded(ValueError):
    """The contact had not ended after :data:`MAX_EVALUATIONS` right-hand sides (or the horizon)."""


@dataclass(frozen=True)
class Impact:
    restitution: float     # e = |separation speed| / v0
    contact_time: float    # s
    max_overlap: float     # cm
    max_force: float       # dyn


def hertz_scale(m: float, k: float, v0: float) -> tuple[float, float]:
    """Undamped Hertz impact: δ_max = (5 m v0² / 4k)^{2/5} (cm) and the time scale δ_max / v0 (s)."""
    d0 = (5.0 * m * v0 ** 2 / (4.0 * k)) ** 0.4
    return d0, d0 / v0


def integrate(force, m: float, v0: float, end: str, rtol: float, dense: bool):
    """The solve_ivp solution of one impact (mass m in g, approach speed v0 > 0 in cm/s, ``force(δ, δ')`` in
    dyn) and its end: (solution, end time in s, end velocity in cm/s). Raises ImpactNotEnded."""
    d0, tau = hertz_scale(m, 1.0, v0)  # only sets a generous integration horizon
    calls = [0]

    def rhs(_, y):
        calls[0] += 1
        if calls[0] > MAX_EVALUATIONS:
            raise ImpactNotEnded(f"the contact had not ended after {MAX_EVALUATIONS} evaluations")
        return [y[1], -force(max(y[0], 0.0), y[1]) / m]

    def separated(_, y):
        return y[0] if end == "overlap" else force(max(y[0], 0.0), y[1])
    separated.terminal, separated.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1e6 * tau), [0.0, v0], events=separated, rtol=rtol, atol=1e-14 * max(d0, 1e-12),
                    dense_output=dense, first_step=tau * 1e-6, max_step=tau * 1e-2 + 1e-12)
    if not sol.t_events[0].size:
        raise ImpactNotEnded("the contact had not ended within the integration horizon")
    last = -1 if end == "overlap" else 0
    return sol, float(sol.t_events[0][last]), float(sol.y_events[0][last][1])


def restitution(force, m: float, v0: float, end: str = "overlap", rtol: float = 1e-11) -> float:
    """e = |separation speed| / v0 of one impact (as :func:`impact`, without sampling its history)."""
    _, _, v_end = integrate(force, m, v0, end, rtol, dense=False)
    return abs(v_end) / v0


def impact(force, m: float, v0: float, end: str = "overlap", rtol: float = 1e-11) -> Impact:
    """Integrate one impact with approach speed v0 > 0 (cm/s), mass m (g); ``force(δ, δ')`` in dyn."""
    sol, t_end, v_end = integrate(force, m, v0, end, rtol, dense=True)
    t = np.linspace(0.0, t_end, 4001)
    d, dd = sol.sol(t)
    f = np.array([force(max(a, 0.0), b) for a, b in zip(d, dd)])
    return Impact(abs(v_end) / v0, t_end, float(d.max()), float(f.max()))


def lee_force(k: float, gamma: float, m: float):
    """Eq. (1a) along the normal: F = k δ^{3/2} + γ m δ' (δ' > 0 while approaching)."""
    return lambda d, dd: k * d ** 1.5 + gamma * m * dd


def mindlin_force(kno: float, betan: float, m: float):
    """YADE Mindlin normal force: F = kno δ^{3/2} + 2 β sqrt(m · 1.5 kno sqrt δ) δ'."""
    return lambda d, dd: kno * d ** 1.5 + 2.0 * betan * math.sqrt(m * 1.5 * kno * math.sqrt(d)) * dd
