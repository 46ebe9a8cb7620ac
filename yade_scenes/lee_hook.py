"""Law ``lee1993`` in YADE: exact Eq. (1) through per-step overrides of the Hertz-Mindlin law's parameters.

YADE's ``Law2_ScGeom_MindlinPhys_Mindlin`` computes, per contact, F_n = kno δ^{3/2} - cn (v·n) with
cn = 2 β_n sqrt(m_e 1.5 kno sqrt δ), clipped at F_n >= 0, and an incremental shear force
F_s = rotate(F_s) - kso sqrt(δ) Δu_s truncated at μ|F_n|. :class:`LeeHook` makes that equal to Eq. (1):

``pre()`` (before InteractionLoop, at the positions x_n that the law will use): for every live contact
  kno = k_n, kso = k_s / sqrt(δ_n), β_n = γ_n m_e / (2 sqrt(m_e 1.5 k_n sqrt δ_n)) (so cn = γ_n m_e), β_s = 0,
  and shearElastic such that the law's turn of it with the contact yields exactly -k_s ds s_n, with the scalar ds
  that the hook keeps per contact (``total``: ds += Δu_s · s of the previous step, never truncated;
  ``truncated``: ds read back from the law's truncated elastic force). The law then adds -k_s Δu_s and applies
  the cap μ|F_n| with the total F_n. YADE's turn (``ScGeom::rotate``, x -= x × (n_{n-1} × n_n)) is first order:
  it lengthens the vector by sqrt(1 + dθ²) ≈ 1 + dθ²/2 per step. Handing it -k_s ds s_{n-1} instead made every
  shear force too large by dθ²/2 per step (up to ~3e-7 at the vibrated plate, where dθ ~ 1e-3), which the
  stiff contacts at the plate and the sidewalls amplified to 0.14 cm within 1000 steps of vibrated-bottom; with
  the inverse turn applied here the two engines agree to round-off.
``fix()`` (right after InteractionLoop): recomputes Eq. (1) exactly for the contacts that the law computed with
  the Ip2's values (made real in this step), for the contacts that YADE clipped although Eq. (1) is attractive
  (``normal = literal``), and adds γ_s m_e (v·s) to every contact when γ_s > 0; each correction is added with
  ``O.forces.addF`` to both bodies (NewtonIntegrator runs later in the step) and stored in the phys.

Conventions: YADE's normal n points from body 1 to body 2 and the force on body 2 is normalForce + shearForce;
so Lee's i is body 2, j body 1, v = v_2 - v_1, s = n rotated clockwise, force on i = F_n n + F_s s.
A wall is always body 1 (ids 0, 1, 2); its m_e is the disc's mass. CGS units.
"""
from __future__ import annotations

import math

import numpy as np

from .layout import FIRST_PARTICLE, WALL_AXIS, WALL_KIND
from .yadeimport import vector3

KINDS = ("particle", "side", "bottom")


class LeeHook:
    """Per-step parameter overrides and corrections for exact Eq. (1); see the module docstring.

    radius, mass: (N,) cm and g of the discs, body ids FIRST_PARTICLE + k.
    """

    def __init__(self, yade, O, scene: dict, radius, mass):
        self.O, self.Vector3 = O, vector3(yade)
        self.dt = scene["run"]["dt"]
        self.literal = scene["options"]["normal"] == "literal"
        self.total = scene["options"]["shear_history"] == "total"
        c = scene["contact"]
        # per body id: radius, mass (walls: None)
        self.radius = [None] * FIRST_PARTICLE + [float(a) for a in radius]
        self.mass = [None] * FIRST_PARTICLE + [float(m) for m in mass]
        # parameter set per wall id, and for particle pairs
        self.wall_params = [self.params(c[WALL_KIND[k]]) for k in range(FIRST_PARTICLE)]
        self.pair_params = self.params(c["particle"])
        self.any_gs = any(c[k]["gs"] > 0 for k in KINDS)
        # (id1, id2) -> [iterMadeReal, ds (cm), last step included in ds, k_s, C]; fix() stores the first three
        self.ds: dict = {}
        self.corrections = 0        # contact-steps corrected by fix()

    @staticmethod
    def params(p: dict) -> tuple:
        """(k_n, k_s, γ_n, γ_s, μ) of one parameter set."""
        return (p["kn"], p["ks"], p["gn"], p["gs"], p["mu"])

    def state(self) -> dict:
        """The per-contact shear history as arrays, for a checkpoint between steps (after step n-1, O.iter = n).

        ``lee_keys`` (K, 2) body ids; ``lee_entries`` (K, 5) [iterMadeReal, ds (cm), last step in ds, k_s, C],
        NaN where an entry has only its first three (a contact that fix() made in step n-1). The increment of
        step n-1, which pre() of step n would read from ``geom.shearInc``, is folded into ds here, with the
        same arithmetic: YADE does not save ``shearInc`` (it is 0 after ``O.load``).
        """
        n = self.O.iter
        for I in self.O.interactions:
            entry = self.ds.get((I.id1, I.id2))
            if self.total and entry is not None and len(entry) == 5 and entry[0] == I.iterMadeReal \
                    and entry[2] == n - 2:
                nrm, inc = I.geom.normal, I.geom.shearInc
                entry[1] += inc[0] * nrm[1] + inc[1] * -nrm[0]     # s_{n-1} = (n_y, -n_x), as in pre()
                entry[2] = n - 1
        keys = sorted(self.ds)
        rows = [list(self.ds[k]) + [math.nan] * (5 - len(self.ds[k])) for k in keys]
        return {"lee_keys": np.array(keys, np.int64).reshape(-1, 2), "lee_entries": np.array(rows, float).reshape(-1, 5),
                "lee_corrections": np.array(self.corrections)}

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state` (Python ints and floats again, as pre() and fix() left them)."""
        self.ds = {}
        for (id1, id2), row in zip(state["lee_keys"].tolist(), state["lee_entries"].tolist()):
            entry = [int(row[0]), row[1], int(row[2])]
            self.ds[(id1, id2)] = entry if math.isnan(row[3]) else entry + [row[3], row[4]]
        self.corrections = int(state["lee_corrections"])

    def contact_params(self, id1: int, id2: int) -> tuple:
        """(k_n, k_s, γ_n, γ_s, μ, m_e) of the contact between bodies id1 < id2."""
        if id1 < FIRST_PARTICLE:
            return self.wall_params[id1] + (self.mass[id2],)
        m1, m2 = self.mass[id1], self.mass[id2]
        return self.pair_params + (m1 * m2 / (m1 + m2),)

    def pre(self) -> None:
        """Before InteractionLoop of step n: set kno, kso, β_n, β_s and shearElastic of every live contact.

        Per-contact constants (k_n, k_s and C = γ_n m_e / (2 sqrt(1.5 m_e k_n)), so that β_n = C δ^{-1/4}) are
        kept in the contact's entry; kno and β_s persist in the phys, so they are set once per contact.
        """
        O, V = self.O, self.Vector3
        n = O.iter
        pos = [b.state.pos for b in O.bodies]
        radius, total = self.radius, self.total
        old, new = self.ds, {}
        sqrt, hypot = math.sqrt, math.hypot
        for I in O.interactions:
            id1, id2 = I.id1, I.id2                            # YADE stores id1 < id2; walls are 0, 1, 2
            p2 = pos[id2]
            geom = I.geom
            nrm = geom.normal                                  # n_{n-1}, from the previous step
            nx, ny = nrm[0], nrm[1]
            sx, sy = ny, -nx                                   # s_{n-1}: the previous step's shear direction
            if id1 < FIRST_PARTICLE:
                ax = WALL_AXIS[id1]
                delta = radius[id2] - abs(p2[ax] - pos[id1][ax])
                turn = 0.0                                     # a wall's normal never turns
            else:
                p1 = pos[id1]
                rx, ry = p2[0] - p1[0], p2[1] - p1[1]
                dist = hypot(rx, ry)
                delta = radius[id1] + radius[id2] - dist
                turn = (nx * ry - ny * rx) / dist              # (n_{n-1} x n_n)_z, as the Ig2 will compute it
                nx, ny = rx / dist, ry / dist                  # n_n
            if delta <= 0.0:
                continue            # the law will end this contact
            key, made = (id1, id2), I.iterMadeReal
            entry = old.get(key)
            phys = I.phys
            if entry is None or entry[0] != made or len(entry) == 3:
                # first time the hook sees this contact: made real by the step-0 evaluation at this very
                # iteration (its increment is still to come), or in step n-1 (then fix() left its ds)
                if entry is not None and entry[0] == made:
                    ds, through = entry[1], entry[2]
                elif made == n:
                    ds, through = 0.0, n - 1
                else:
                    inc = geom.shearInc
                    ds, through = inc[0] * sx + inc[1] * sy, n - 1
                kn, ks, gn, gs, mu, me = self.contact_params(id1, id2)
                entry = [made, ds, through, ks, gn * me / (2.0 * sqrt(1.5 * me * kn))]
                phys.kno = kn
                phys.betas = 0.0
            ks = entry[3]
            root = sqrt(delta)
            phys.kso = ks / root
            phys.betan = entry[4] / sqrt(root)
            if not total:
                el = phys.shearElastic
                entry[1] = -(el[0] * sx + el[1] * sy) / ks if ks > 0 else 0.0
                entry[2] = n - 1
            elif entry[2] == n - 2:
                inc = geom.shearInc
                entry[1] += inc[0] * sx + inc[1] * sy          # increment of step n-1
                entry[2] = n - 1
            new[key] = entry
            # the law first turns shearElastic with the contact, x -= x × (n_{n-1} × n_n), i.e. x -> R x with
            # R = [[1, -turn], [turn, 1]] (first order: it lengthens x by sqrt(1 + turn²) per step); so it is given
            # R^{-1} of -k_s ds s_n and starts from exactly that
            c = ks * entry[1] / (1.0 + turn * turn)
            phys.shearElastic = V(c * (turn * nx - ny), c * (nx + turn * ny), 0.0)
        self.ds = new

    def fix(self) -> None:
        """After InteractionLoop of step n: exact Eq. (1) where the law could not produce it."""
        O, V = self.O, self.Vector3
        n, dt = O.iter, self.dt
        forces, bodies = O.forces, O.bodies
        for I in O.interactions:
            made = I.iterMadeReal
            phys = I.phys
            fresh = made == n
            if not fresh and not self.any_gs and not (self.literal and phys.normalForce.squaredNorm() == 0.0):
                continue
            id1, id2 = I.id1, I.id2
            geom = I.geom
            delta = geom.penetrationDepth
            if delta <= 0.0:
                continue
            kn, ks, gn, gs, mu, me = self.contact_params(id1, id2)
            nvec = geom.normal                                  # from id1 (Lee's j) to id2 (Lee's i)
            s = V(nvec[1], -nvec[0], 0.0)
            v = bodies[id2].state.vel - bodies[id1].state.vel
            vn, vs = v.dot(nvec), v.dot(s)
            fn = kn * delta ** 1.5 - gn * me * vn
            if not self.literal and fn < 0.0:
                fn = 0.0
            key = (id1, id2)
            entry = self.ds.get(key)
            ds_old = entry[1] if (entry is not None and entry[0] == made and not fresh) else 0.0
            ds = ds_old + vs * dt
            cap = mu * abs(fn)
            spring = ks * abs(ds)
            sgn = (ds > 0.0) - (ds < 0.0)
            fs = -gs * me * vs - sgn * min(spring, cap)
            if not self.total and spring > cap:
                ds = sgn * cap / ks
            force = nvec * fn + s * fs                          # on id2 (Lee's i)
            delta_f = force - (phys.normalForce + phys.shearForce)
            forces.addF(id2, delta_f)
            forces.addF(id1, -delta_f)
            phys.normalForce = nvec * fn
            phys.shearForce = s * fs
            phys.shearElastic = s * (-ks * ds)
            if fresh:
                self.ds[key] = [made, ds, n]                   # pre() completes the entry
            self.corrections += 1
