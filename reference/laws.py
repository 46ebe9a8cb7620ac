"""Contact laws: the force of one contact from its overlap, relative velocity and history.

Every function here works on M contacts at once. Conventions: for the force on disc i from j
(or from a wall), ``n`` points from j to i, ``s`` is n rotated clockwise by π/2, ``vn = v·n`` and ``vs = v·s``
with v = v_i - v_j, and the force on i is ``fn * n + fs * s`` (dyn); j gets the opposite.

* :func:`lee1993` is exactly Eq. (1) with the options ``normal`` (literal | clamped) and ``shear_history``
  (total | truncated). Its history is the shear displacement ds (cm).
* :func:`hertz_mindlin` is YADE's ``Law2_ScGeom_MindlinPhys_Mindlin`` in 2D for code-to-code checks: radius-
  dependent kno, Tsuji-type damping with betan, incremental shear force truncated at the cap, F_n clipped at 0.
  Its history is the elastic shear force (dyn). The rotation of that force with the contact is exact here
  (a scalar along s); YADE's is first order, a difference of O(dθ²) per step.
"""
from __future__ import annotations

import numpy as np


def lee1993(overlap, vn, vs, m_e, history, p, dt, normal="literal", shear_history="total"):
    """Eq. (1) of Lee (1993) for M contacts.

    overlap, vn, vs, m_e, history: (M,) arrays (cm, cm/s, cm/s, g, cm); p: dict of (M,) or scalar
    ``kn, ks, gn, gs, mu``; dt: time step (s). ``history`` is ds before this step; ds grows by vs·dt.
    Returns ``fn, fs, new_history``, each (M,).
    """
    fn = p["kn"] * overlap ** 1.5 - p["gn"] * m_e * vn
    if normal == "clamped":
        fn = np.maximum(fn, 0.0)
    ds = history + vs * dt
    cap = p["mu"] * np.abs(fn)
    spring = p["ks"] * np.abs(ds)
    fs = -p["gs"] * m_e * vs - np.sign(ds) * np.minimum(spring, cap)
    if shear_history == "truncated":
        ds = np.where(spring > cap, np.sign(ds) * cap / np.where(p["ks"] > 0, p["ks"], 1.0), ds)
    return fn, fs, ds


def hertz_mindlin(overlap, vn, vs, m_e, history, p, dt):
    """YADE's Hertz–Mindlin law (``Law2_ScGeom_MindlinPhys_Mindlin``) for M contacts, rotations blocked.

    p: dict with ``kno`` [dyn/cm^1.5], ``kso`` [dyn/cm^1.5], ``betan``, ``betas`` (dimensionless), ``mu``;
    history: elastic shear force along s before this step (dyn). Returns ``fn, fs, new_history``, each (M,).
    """
    root = np.sqrt(overlap)
    kn = 1.5 * p["kno"] * root
    ks = p["kso"] * root
    fn = p["kno"] * overlap * root - 2 * p["betan"] * np.sqrt(m_e * kn) * vn
    fn = np.maximum(fn, 0.0)
    elastic = history - ks * vs * dt
    cap = p["mu"] * fn
    sliding = np.abs(elastic) > cap
    elastic = np.where(sliding, np.sign(elastic) * cap, elastic)
    fs = np.where(sliding, elastic, elastic - 2 * p["betas"] * np.sqrt(m_e * ks) * vs)
    return fn, fs, elastic


LAWS = {"lee1993": lee1993, "hertz-mindlin": hertz_mindlin}
