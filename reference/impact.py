"""One head-on impact of a damped Hertzian contact, integrated to high accuracy with SciPy.

Used to derive the Hertz–Mindlin parameter mapping (matching restitution) and as an independent reference
in tests. The contact obeys m δ'' = -F(δ, δ') from δ = 0, δ' = v0 until it ends: at δ = 0 when attraction is
allowed (``end='overlap'``), or as soon as F reaches 0 when it is not (``end='force'``; the clipped force then
stays 0 and the disc leaves with the velocity it has).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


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


def impact(force, m: float, v0: float, end: str = "overlap", rtol: float = 1e-11) -> Impact:
    """Integrate one impact with approach speed v0 > 0 (cm/s), mass m (g); ``force(δ, δ')`` in dyn."""
    d0, tau = hertz_scale(m, 1.0, v0)  # only sets a generous integration horizon

    def rhs(_, y):
        return [y[1], -force(max(y[0], 0.0), y[1]) / m]

    def separated(_, y):
        return y[0] if end == "overlap" else force(max(y[0], 0.0), y[1])
    separated.terminal, separated.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1e6 * tau), [0.0, v0], events=separated, rtol=rtol, atol=1e-14 * max(d0, 1e-12),
                    dense_output=True, first_step=tau * 1e-6, max_step=tau * 1e-2 + 1e-12)
    if not sol.t_events[0].size:
        raise RuntimeError("impact did not end within the integration horizon")
    t_end = sol.t_events[0][-1] if end == "overlap" else sol.t_events[0][0]
    v_end = sol.y_events[0][-1][1] if end == "overlap" else sol.y_events[0][0][1]
    t = np.linspace(0.0, t_end, 4001)
    d, dd = sol.sol(t)
    f = np.array([force(max(a, 0.0), b) for a, b in zip(d, dd)])
    return Impact(abs(v_end) / v0, float(t_end), float(d.max()), float(f.max()))


def lee_force(k: float, gamma: float, m: float):
    """Eq. (1a) along the normal: F = k δ^{3/2} + γ m δ' (δ' > 0 while approaching)."""
    return lambda d, dd: k * d ** 1.5 + gamma * m * dd


def mindlin_force(kno: float, betan: float, m: float):
    """YADE Mindlin normal force: F = kno δ^{3/2} + 2 β sqrt(m · 1.5 kno sqrt δ) δ'."""
    return lambda d, dd: kno * d ** 1.5 + 2.0 * betan * math.sqrt(m * 1.5 * kno * math.sqrt(d)) * dd
