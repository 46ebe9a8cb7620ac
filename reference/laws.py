"""Contact laws: the force of one contact from its overlap, relative velocity and history.

Every function here works on M contacts at once. Conventions: for the force on disc i from j
(or from a wall), ``n`` points from j to i, ``s`` is n rotated clockwise by π/2, ``vn = v·n`` and ``vs = v·s``
with v = v_i - v_j, and the force on i is ``fn * n + fs * s`` (dyn); j gets the opposite.

* :func:`lee1993` is exactly Eq. (1) with the options ``normal`` (literal | clamped) and ``shear_history``
  (total | truncated). Its history is the shear displacement ds (cm).
* :func:`hertz_mindlin` is YADE's ``Law2_ScGeom_MindlinPhys_Mindlin`` in 2D for code-to-code checks: radius-
  dependent kno, Tsuji-type damping with betan, incremental shear force truncated at the cap, F_n clipped at 0.

Histories. A law's history is what it keeps per contact between steps; :data:`HISTORY_SHAPE` gives the shape of
one contact's (``()``: a scalar, history (M,); ``(4,)``: history (M, 4)), and a new contact starts from zeros.
A scalar history is a component along s: it turns with the contact exactly. A vector history is kept in the lab
frame, and its law also takes the unit normal ``n`` (M, 2) to turn it: hertz-mindlin keeps, as YADE does, the
elastic shear force (lab x, y, dyn) and the normal of the step that made it (x, y), and turns the force by YADE's
first-order rotation (:func:`first_order_turn`), which lengthens it by sqrt(1 + dθ²) and leaves it slightly out
of the tangent line; that small normal part is applied as YADE applies it, inside ``fn``.
"""
from __future__ import annotations

import numpy as np


def lee1993(overlap, vn, vs, m_e, history, p, dt, normal="literal", shear_history="total", terms=None):
    """Eq. (1) of Lee (1993) for M contacts.

    overlap, vn, vs, m_e, history: (M,) arrays (cm, cm/s, cm/s, g, cm); p: dict of (M,) or scalar
    ``kn, ks, gn, gs, mu``; dt: time step (s). ``history`` is ds before this step; ds grows by vs·dt.
    Returns ``fn, fs, new_history``, each (M,). ``terms``: a dict that, when given, receives the parts of the
    force that the energy ledger (:mod:`reference.energy`) needs, (M,) each: ``elastic`` k_n δ^{3/2} (dyn),
    ``friction`` the spring-or-Coulomb part of fs, -sign(ds) min(k_s |ds|, μ |F_n|) (dyn), and ``sliding``
    (bool) where it is at the cap, k_s |ds| > μ |F_n| (where the truncated history is cut back).
    """
    elastic = p["kn"] * overlap ** 1.5
    fn = elastic - p["gn"] * m_e * vn
    if normal == "clamped":
        fn = np.maximum(fn, 0.0)
    ds = history + vs * dt
    cap = p["mu"] * np.abs(fn)
    spring = p["ks"] * np.abs(ds)
    friction = np.sign(ds) * np.minimum(spring, cap)
    fs = -p["gs"] * m_e * vs - friction
    if terms is not None:
        terms.update(elastic=elastic, friction=-friction, sliding=spring > cap)
    if shear_history == "truncated":
        ds = np.where(spring > cap, np.sign(ds) * cap / np.where(p["ks"] > 0, p["ks"], 1.0), ds)
    return fn, fs, ds


def first_order_turn(force, n_old, n):
    """YADE's turn of a contact vector with its normal (``ScGeom::rotate``, rotations blocked: no twist).

    force, n_old, n: (M, 2); n_old is the unit normal when ``force`` was made (zeros for a new contact: no
    turn), n the current one. x -= x × (n_old × n): in the plane n_old × n = c e_z, x × c e_z = c (x_y, -x_x).
    First order in the turn angle: not normalised, not projected onto the tangent line. Returns (M, 2).
    """
    c = n_old[:, 0] * n[:, 1] - n_old[:, 1] * n[:, 0]
    return np.column_stack((force[:, 0] - force[:, 1] * c, force[:, 1] + force[:, 0] * c))


def hertz_mindlin(overlap, vn, vs, m_e, history, p, dt, n):
    """YADE's Hertz–Mindlin law (``Law2_ScGeom_MindlinPhys_Mindlin``) for M contacts, rotations blocked.

    overlap, vn, vs, m_e: (M,) (cm, cm/s, cm/s, g); p: dict of (M,) or scalar ``kno`` [dyn/cm^1.5], ``kso``
    [dyn/cm^1.5], ``betan``, ``betas`` (dimensionless), ``mu``; dt (s); n: unit normals (M, 2); history (M, 4):
    the elastic shear force (dyn, lab frame) and the normal it was made with (zeros for a new contact). In
    YADE's order: turn the force with the contact, add -ks·vs·dt along s, clip the damped F_n at 0, cap the
    force's length at mu·F_n, add the shear damping where it does not slide. Returns ``fn, fs, new_history``:
    the force's components along n and s, (M,) each, and (M, 4).
    """
    root = np.sqrt(overlap)
    kn = 1.5 * p["kno"] * root
    ks = p["kso"] * root
    fn = p["kno"] * overlap * root - 2 * p["betan"] * np.sqrt(m_e * kn) * vn
    fn = np.maximum(fn, 0.0)
    s = np.column_stack((n[:, 1], -n[:, 0]))
    elastic = first_order_turn(history[:, :2], history[:, 2:], n) - (ks * vs * dt)[:, None] * s
    cap = p["mu"] * fn
    length_sq = elastic[:, 0] * elastic[:, 0] + elastic[:, 1] * elastic[:, 1]
    sliding = length_sq > cap * cap
    elastic = np.where(sliding[:, None], elastic * (cap / np.sqrt(np.where(sliding, length_sq, 1.0)))[:, None],
                       elastic)
    damping = np.where(sliding, 0.0, 2 * p["betas"] * np.sqrt(m_e * ks) * vs)
    along_n = elastic[:, 0] * n[:, 0] + elastic[:, 1] * n[:, 1]
    along_s = elastic[:, 0] * s[:, 0] + elastic[:, 1] * s[:, 1]
    return fn + along_n, along_s - damping, np.column_stack((elastic, n))


LAWS = {"lee1993": lee1993, "hertz-mindlin": hertz_mindlin}
HISTORY_SHAPE = {"lee1993": (), "hertz-mindlin": (4,)}
