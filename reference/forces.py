"""Force evaluation, in YADE's pipeline order: neighbour list → contact geometry → law → summed forces.

:class:`ForceField` holds what does not change during a run (radii, masses, parameter sets, law) and the
contact histories. ``evaluate(pos, vel, wall_pos, wall_vel)`` returns the net contact force on every disc and
the force of each wall on the particles; ``commit()`` keeps the contact histories of that evaluation, so that
an integrator can evaluate more than once per step without advancing the history twice.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import walls
from .contacts import NeighbourList
from .laws import LAWS
from .mapping import mindlin_contact_parameters
from .particles import disc_masses

PARAMETER_SETS = ("particle", "side", "bottom")  # contact kinds 0, 1, 2
WALL_KIND = np.array([1, 1, 2])                    # left, right -> side set; bottom -> bottom set


@dataclass
class Evaluation:
    """Result of one force evaluation. force (N, 2) dyn; wall_force (3, 2) dyn on the particles;
    n_contacts: particle–particle contacts; max_overlap_ratio: largest overlap / smaller radius."""

    force: np.ndarray
    wall_force: np.ndarray
    n_contacts: int
    max_overlap_ratio: float
    pair_history: np.ndarray
    wall_history: np.ndarray


class ForceField:
    """Contact forces of one system of N discs in the box of a resolved scene."""

    def __init__(self, scene: dict, radius: np.ndarray, law: str = "lee1993"):
        if law not in LAWS:
            raise ValueError(f"unknown law '{law}' (choose from {', '.join(LAWS)})")
        self.scene, self.law_name, self.law = scene, law, LAWS[law]
        self.radius = np.asarray(radius, float)
        self.n = len(self.radius)
        opts = scene["options"]
        self.mass = disc_masses(self.radius, scene["particles"]["density"], opts["mass"])
        self.law_options = dict(normal=opts["normal"], shear_history=opts["shear_history"]) if law == "lee1993" else {}
        self.dt = scene["run"]["dt"]
        self.neighbours = NeighbourList(self.radius, scene["run"]["skin"])
        self.pair_history = np.zeros(0)
        self.wall_history = np.zeros((self.n, 3))
        self.wall_params = self.parameters_for_walls()
        self.latest: Evaluation | None = None

    # -- parameters -------------------------------------------------------------------------------
    def parameters(self, kind: str, i: np.ndarray, j: np.ndarray | None) -> dict:
        """Law parameters for contacts of one kind between discs i and j (j None for a wall), each (M,) or scalar."""
        if self.law_name == "lee1993":
            return {k: self.scene["contact"][kind][k] for k in ("kn", "ks", "gn", "gs", "mu")}
        return mindlin_contact_parameters(self.scene, kind, self.radius[i], None if j is None else self.radius[j])

    def parameters_for_walls(self) -> list[dict]:
        every = np.arange(self.n)
        return [self.parameters(PARAMETER_SETS[WALL_KIND[w]], every, None) for w in range(3)]

    # -- pipeline ---------------------------------------------------------------------------------
    def evaluate(self, pos: np.ndarray, vel: np.ndarray, wall_pos: np.ndarray, wall_vel: np.ndarray) -> Evaluation:
        """Contact forces for positions and velocities (N, 2); wall_pos and wall_vel (3, 2)."""
        if self.neighbours.update(pos):
            old_keys = getattr(self, "pair_keys", np.zeros(0, np.int64))
            self.pair_history = self.neighbours.carry(old_keys, self.pair_history)
            self.pair_keys = self.neighbours.keys
            self.pair_params = self.parameters("particle", self.neighbours.i, self.neighbours.j)
        force = np.zeros((self.n, 2))
        n_pp, ratio_pp, pair_history = self.pair_forces(pos, vel, force)
        wall_force, ratio_w, wall_history = self.wall_forces(pos, vel, wall_pos, wall_vel, force)
        self.latest = Evaluation(force, wall_force, n_pp, max(ratio_pp, ratio_w), pair_history, wall_history)
        return self.latest

    def commit(self) -> None:
        """Keep the contact histories of the latest evaluation (call once per accepted step)."""
        self.pair_history = self.latest.pair_history
        self.wall_history = self.latest.wall_history

    def pair_forces(self, pos, vel, force):
        """Add particle–particle forces into ``force`` (N, 2); returns (contacts, overlap ratio, history (M,))."""
        i, j = self.neighbours.i, self.neighbours.j
        history = np.zeros(len(i))
        r = pos[i] - pos[j]
        dist = np.sqrt(np.einsum("ij,ij->i", r, r))
        overlap = self.radius[i] + self.radius[j] - dist
        touching = np.flatnonzero(overlap > 0)
        if len(touching) == 0:
            return 0, 0.0, history
        ci, cj, ov = i[touching], j[touching], overlap[touching]
        n = r[touching] / dist[touching, None]
        s = np.column_stack((n[:, 1], -n[:, 0]))
        v = vel[ci] - vel[cj]
        m_e = self.mass[ci] * self.mass[cj] / (self.mass[ci] + self.mass[cj])
        params = {k: (p[touching] if np.ndim(p) else p) for k, p in self.pair_params.items()}
        fn, fs, new = self.law(ov, np.einsum("ij,ij->i", v, n), np.einsum("ij,ij->i", v, s), m_e,
                               self.pair_history[touching], params, self.dt, **self.law_options)
        history[touching] = new
        f = fn[:, None] * n + fs[:, None] * s
        for axis in (0, 1):
            force[:, axis] += np.bincount(ci, f[:, axis], self.n) - np.bincount(cj, f[:, axis], self.n)
        ratio = float((ov / np.minimum(self.radius[ci], self.radius[cj])).max())
        return len(touching), ratio, history

    def wall_forces(self, pos, vel, wall_pos, wall_vel, force):
        """Add disc–wall forces into ``force``; returns (wall forces (3, 2), overlap ratio, history (N, 3))."""
        overlap = self.radius[:, None] - walls.gaps(pos, wall_pos)  # (N, 3)
        history = np.zeros((self.n, 3))
        wall_force = np.zeros((3, 2))
        ratio = 0.0
        for w in range(3):
            touching = np.flatnonzero(overlap[:, w] > 0)
            if len(touching) == 0:
                continue
            n = walls.NORMALS[w]
            s = np.array([n[1], -n[0]])
            v = vel[touching] - wall_vel[w]
            params = {k: (p[touching] if np.ndim(p) else p) for k, p in self.wall_params[w].items()}
            ov = overlap[touching, w]
            fn, fs, new = self.law(ov, v @ n, v @ s, self.mass[touching], self.wall_history[touching, w],
                                   params, self.dt, **self.law_options)
            history[touching, w] = new
            f = fn[:, None] * n + fs[:, None] * s
            force[touching] += f
            wall_force[w] = f.sum(axis=0)
            ratio = max(ratio, float((ov / self.radius[touching]).max()))
        return wall_force, ratio, history
