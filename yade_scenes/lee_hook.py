"""Law ``lee1993`` in YADE: exact Eq. (1), computed by :class:`LeeHook` for every contact that YADE detects.

YADE does everything it does for its native law except the force: the collider (``InsertionSortCollider``) lists
the pairs whose bounds overlap, ``InteractionLoop``'s Ig2 functors make contacts real and
``Law2_ScGeom_MindlinPhys_Mindlin`` ends them, ``NewtonIntegrator`` moves the discs and the walls' engines the walls.
That law's own force is exactly zero: the lee1993 materials (:data:`yade_scenes.build.PLACEHOLDER_YOUNG`, the
smallest positive double) make the Ip2's kno = 4/3 E* sqrt(R*) and kso (∝ G) exactly 0, since E* = E_1 E_2/(...)
and G = E/(2(1 + ν)) = E/3 fall below half the smallest double (E = 0 would make E* 0/0), and β_n = β_s = 0; so
the law adds ±0 to every force (tests/test_yade_lee_hook.py).

:meth:`LeeHook.forces`, a PyRunner right after InteractionLoop of step n (positions x_n, velocities v_{n-1/2}, as
the law sees them), computes Eq. (1) for all contacts at once in NumPy and adds each body's total with one
``O.forces.addF``. Its inputs per step: the positions of all bodies (two C++ calls,
``utils.coordsAndDisplacements``), their velocities (one ``State.vel`` each), and the collider's ``numAction``.
The candidates (every interaction in YADE's container, real or not) are read again only when that count has
changed, i.e. when the collider ran: between its runs the container does not change, and it holds every pair that
can touch before the next run (that is what lets YADE evaluate only those). Per candidate, once at that read:
the body ids, the radii, m_e, k_n, k_s, γ_n m_e, γ_s m_e and μ of its kind.

Geometry as YADE's Ig2 functors compute it: a pair's n = (x_2 - x_1)/d, overlap a_1 + a_2 - d with
d = sqrt(r_x² + r_y²); a wall's n = ±e_axis towards the disc (``sense = 0``), overlap a - |x_2 - x_wall| along the
wall's axis. A candidate is a contact while its overlap is > 0; its scalar shear displacement ds
(``options.shear_history``: ``total``, never truncated, or ``truncated`` at μ|F_n|/k_s) starts at 0 and grows by
(v·s) dt each step, s = n rotated clockwise, v = v_2 - v_1; it is 0 again once the contact opens.

Conventions: YADE's normal n points from body 1 to body 2 (id1 < id2) and the force on body 2 is
F_n n + F_s s, body 1 gets the opposite; so Lee's i is body 2, j body 1. A wall is always body 1 (ids 0, 1, 2);
its m_e is the disc's mass. CGS units.

Cost: several times the native law's per step; the measured ratio (the benchmark's yade-lee/yade-native) is in
compare/bench/measured.json, and compare/BENCHMARKS.md reports it. Of the hook's time at N = 150: positions and
velocities 38 %, the bincounts and the addF calls 30 %, geometry 23 %, Eq. (1) 9 %; the per-body Python (one
State.vel, one addF) is what remains.
"""
from __future__ import annotations

import numpy as np

from .layout import FIRST_PARTICLE, WALL_AXIS, WALL_KIND

KINDS = ("particle", "side", "bottom")
PARAMS = ("kn", "ks", "gn", "gs", "mu")


class LeeHook:
    """Exact Eq. (1) for every contact, applied after YADE's InteractionLoop; see the module docstring.

    radius, mass: (N,) cm and g of the discs, body ids FIRST_PARTICLE + k.
    """

    def __init__(self, yade, O, scene: dict, radius, mass):
        self.O, self.coords = O, yade.utils.coordsAndDisplacements    # yade.utils: imported with YADE
        self.dt = scene["run"]["dt"]
        self.literal = scene["options"]["normal"] == "literal"
        self.total = scene["options"]["shear_history"] == "total"
        c = scene["contact"]
        # per body id (walls first): radius, mass (walls: 0, never used)
        self.radius = np.concatenate((np.zeros(FIRST_PARTICLE), np.asarray(radius, float)))
        self.mass = np.concatenate((np.zeros(FIRST_PARTICLE), np.asarray(mass, float)))
        self.n_bodies = len(self.radius)
        # (3, 5): k_n, k_s, γ_n, γ_s, μ of each kind in KINDS order; the kind of wall w is WALL_KIND[w]
        self.kind_params = np.array([[float(c[k][p]) for p in PARAMS] for k in KINDS])
        self.wall_kind = np.array([KINDS.index(WALL_KIND[w]) for w in range(FIRST_PARTICLE)])
        self.wall_axis = np.asarray(WALL_AXIS[:FIRST_PARTICLE])
        self.codes = np.zeros(0, np.int64)      # (C,) id1 * n_bodies + id2 of the candidates, ascending
        self.ds = np.zeros(0)                   # (C,) cm, ds after the last step; 0 where apart
        self.touching = np.zeros(0, bool)       # (C,) the candidates in contact at the last step
        self.seen_action = None                 # the collider's numAction at the last read of the candidates
        self.collider = None                    # taken at the first step (the engine list holds the hook)
        self.last = None                        # overlap, F_n, F_s, v·n (C,) of the last step's candidates

    def take_scene(self) -> None:
        """Take the bodies' State objects and the collider from YADE's current scene; the candidates are read
        again in this step."""
        self.states = [b.state for b in self.O.bodies]
        self.collider = next(e for e in self.O.engines if e.label == "collider")
        self.seen_action = None

    def state(self) -> dict:
        """The shear history as arrays, for a checkpoint between steps: ``lee_keys`` (K, 2) body ids and
        ``lee_ds`` (K,) cm of the K contacts of the last step."""
        return {"lee_keys": self.contacts(), "lee_ds": self.ds[self.touching]}

    def contacts(self) -> np.ndarray:
        """Body ids (id1, id2) of the contacts of the last step, (K, 2)."""
        codes = self.codes[self.touching]
        return np.column_stack((codes // self.n_bodies, codes % self.n_bodies))

    def contact_records(self) -> dict:
        """The contacts of the last step, pairs then walls, each part by (id1, id2), in the form of
        :meth:`reference.outputs.Recorder.snapshot`: ``i`` the disc of body 2, ``j`` that of body 1 or -1 - wall,
        ``fn``, ``fs`` (on body 2 along n, from body 1 to body 2, and along s, n turned clockwise), dyn,
        ``overlap`` cm and ``vn`` (v_2 - v_1)·n cm/s, as Eq. (1) was given them."""
        overlap, fn, fs, vn = self.last
        on = self.touching
        id1, id2 = self.id1[on], self.id2[on]
        return {"i": id2 - FIRST_PARTICLE, "j": np.where(id1 < FIRST_PARTICLE, -1 - id1, id1 - FIRST_PARTICLE),
                "fn": fn[on], "fs": fs[on], "overlap": overlap[on], "vn": vn[on]}

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state` in YADE's reloaded scene."""
        keys = state["lee_keys"].astype(np.int64)
        self.codes = keys[:, 0] * self.n_bodies + keys[:, 1]
        self.ds = state["lee_ds"].astype(float)
        self.touching = np.ones(len(self.ds), bool)
        self.collider = None        # ``O.load`` made new bodies and engines

    def read_candidates(self) -> None:
        """Every interaction in YADE's container as a candidate, pairs first and then wall contacts, each part
        sorted by (id1, id2) so that the force sums do not depend on the container's order; ds carried over by
        key from the previous candidates (or a checkpoint); the per-candidate constants."""
        # a flat list: NumPy converts it 3x faster than a list of (id1, id2) tuples (measured, 2200 interactions)
        ids = np.array([k for i in self.O.interactions.all(False) for k in (i.id1, i.id2)], np.int64).reshape(-1, 2)
        codes = np.unique(ids[:, 0] * self.n_bodies + ids[:, 1])
        wall = codes // self.n_bodies < FIRST_PARTICLE
        codes = np.concatenate((codes[~wall], codes[wall]))
        ds = np.zeros(len(codes))
        if len(self.codes):
            order = np.argsort(self.codes)
            old = self.codes[order]
            at = np.minimum(np.searchsorted(old, codes), len(old) - 1)
            found = old[at] == codes
            ds[found] = self.ds[order[at[found]]]
        self.codes, self.ds = codes, ds
        self.set_constants(codes // self.n_bodies, codes % self.n_bodies, int(np.count_nonzero(~wall)))
        self.seen_action = self.collider.numAction

    def set_constants(self, id1: np.ndarray, id2: np.ndarray, pairs: int) -> None:
        """Index arrays and parameters of the candidates: ``id1, id2`` (C,) body ids, the first ``pairs`` of
        them disc pairs, the rest (disc, wall) with the wall as id1."""
        self.id1, self.id2, self.pairs = id1, id2, pairs
        w1, d2 = id1[pairs:], id2[pairs:]
        self.reach = np.concatenate((self.radius[id1[:pairs]] + self.radius[id2[:pairs]], self.radius[d2]))
        axis = self.wall_axis[w1]
        self.wall_coord = (axis * self.n_bodies + d2, axis * self.n_bodies + w1)   # into the (2, B) positions
        self.wall_x = (axis == 0).astype(float)                                  # n = sign (wall_x, wall_y)
        self.wall_y = 1.0 - self.wall_x
        m1, m2 = self.mass[id1[:pairs]], self.mass[id2[:pairs]]
        m_e = np.concatenate((m1 * m2 / (m1 + m2), self.mass[d2]))
        kn, ks, gn, gs, mu = self.kind_params[np.concatenate((np.zeros(pairs, int), self.wall_kind[w1]))].T
        self.kn, self.ks, self.mu = kn, ks, mu
        self.gn_me, self.neg_gs_me = gn * m_e, -gs * m_e                   # as Eq. (1) multiplies: (γ m_e) v
        self.ks_or_1 = np.where(ks > 0.0, ks, 1.0)                         # truncation divides by it
        self.scatter = np.concatenate((id2, id1))                          # force on body 2, then on body 1

    def body_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (2, B) cm and velocities (B, 2) cm/s of all bodies, walls included, by body id."""
        x, y = self.coords(0)[0], self.coords(1)[0]
        flat = []
        add = flat.extend
        for s in self.states:        # one Vector3 per body: the fastest Python access measured
            v = s.vel
            add((v[0], v[1]))
        return np.array((x, y)), np.array(flat).reshape(-1, 2)

    def geometry(self, pos: np.ndarray, vel: np.ndarray) -> tuple:
        """Overlap, n_x, n_y, v·n and v·s of every candidate, (C,) each (cm, 1, 1, cm/s, cm/s)."""
        id1, id2 = self.id1[:self.pairs], self.id2[:self.pairs]
        rx, ry = pos[0, id2] - pos[0, id1], pos[1, id2] - pos[1, id1]
        dist = np.sqrt(rx * rx + ry * ry)
        flat = pos.reshape(-1)
        gap = flat[self.wall_coord[0]] - flat[self.wall_coord[1]]
        sign = np.where(gap > 0.0, 1.0, -1.0)
        overlap = self.reach - np.concatenate((dist, np.abs(gap)))
        nx = np.concatenate((rx / dist, sign * self.wall_x))
        ny = np.concatenate((ry / dist, sign * self.wall_y))
        v = vel[self.id2] - vel[self.id1]
        vx, vy = v[:, 0], v[:, 1]
        return overlap, nx, ny, vx * nx + vy * ny, vx * ny - vy * nx

    def law(self, overlap, vn, vs) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (1) for every candidate: F_n, F_s (C,) dyn, and ds updated; 0 for the candidates apart."""
        touching = overlap > 0.0
        lit = touching.astype(float)        # 1 or 0: f * 1 is f, and a candidate apart gets exact zeros
        fn = (self.kn * np.abs(overlap) ** 1.5 - self.gn_me * vn) * lit
        if not self.literal:
            fn = np.maximum(fn, 0.0)
        ds = (self.ds + vs * self.dt) * lit
        cap = self.mu * np.abs(fn)
        spring = self.ks * np.abs(ds)
        fs = (self.neg_gs_me * vs - np.sign(ds) * np.minimum(spring, cap)) * lit
        if not self.total:
            ds = np.where(spring > cap, np.sign(ds) * cap / self.ks_or_1, ds)
        self.ds, self.touching = ds, touching
        return fn, fs

    def forces(self) -> None:
        """After InteractionLoop of step n: Eq. (1) for every contact, each body's total added to O.forces."""
        if self.collider is None:
            self.take_scene()
        if self.collider.numAction != self.seen_action:
            self.read_candidates()
        pos, vel = self.body_state()
        overlap, nx, ny, vn, vs = self.geometry(pos, vel)
        fn, fs = self.law(overlap, vn, vs)
        self.last = (overlap, fn, fs, vn)                      # for a snapshot's contact records
        fx, fy = fn * nx + fs * ny, fn * ny - fs * nx          # on body 2 (Lee's i)
        b = self.n_bodies
        tx = np.bincount(self.scatter, np.concatenate((fx, -fx)), b)
        ty = np.bincount(self.scatter, np.concatenate((fy, -fy)), b)
        add = self.O.forces.addF
        on = np.flatnonzero((tx != 0.0) | (ty != 0.0))
        for k, a, c in zip(on.tolist(), tx[on].tolist(), ty[on].tolist()):
            add(k, (a, c, 0.0))
