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


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (M, 2) arrays, in a fixed order of operations (einsum's is not)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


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
        self.pair_keys = np.zeros(0, np.int64)
        self.wall_history = np.zeros((self.n, 3))
        self.wall_params = self.parameters_for_walls()
        self.latest: Evaluation | None = None

    # -- parameters -------------------------------------------------------------------------------
    def parameters(self, kind: str, i: np.ndarray, j: np.ndarray | None) -> dict:
        """Law parameters for contacts of one kind between discs i and j (j None for a wall), each (M,) or scalar."""
        if self.law_name == "lee1993":
            return {k: self.scene["contact"][kind][k] for k in ("kn", "ks", "gn", "gs", "mu")}
        return mindlin_contact_parameters(self.scene, kind, self.radius[i], None if j is None else self.radius[j])

    def parameters_for_walls(self) -> dict:
        """Law parameters of every disc at every wall: dict of (N, 3) arrays."""
        every = np.arange(self.n)
        per_wall = [self.parameters(PARAMETER_SETS[WALL_KIND[w]], every, None) for w in range(3)]
        return {k: np.column_stack([np.broadcast_to(p[k], self.n) for p in per_wall]) for k in per_wall[0]}

    # -- pipeline ---------------------------------------------------------------------------------
    def evaluate(self, pos: np.ndarray, vel: np.ndarray, wall_pos: np.ndarray, wall_vel: np.ndarray) -> Evaluation:
        """Contact forces for positions and velocities (N, 2); wall_pos and wall_vel (3, 2)."""
        if self.neighbours.update(pos):
            self.pair_history = self.neighbours.carry(self.pair_keys, self.pair_history)
            self.adopt_neighbours()
        ci, cj, f_pp, ratio_pp, pair_history = self.pair_forces(pos, vel)
        cw, wall, f_w, ratio_w, wall_history = self.wall_forces(pos, vel, wall_pos, wall_vel)
        # one scatter for every contact: +f on i, -f on j, +f on the disc at a wall
        on = np.concatenate((ci, cj, cw))
        f = np.concatenate((f_pp, -f_pp, f_w))
        force = np.column_stack((np.bincount(on, f[:, 0], self.n), np.bincount(on, f[:, 1], self.n)))
        wall_force = np.column_stack((np.bincount(wall, f_w[:, 0], 3), np.bincount(wall, f_w[:, 1], 3)))
        self.latest = Evaluation(force, wall_force, len(ci), max(ratio_pp, ratio_w), pair_history, wall_history)
        return self.latest

    def adopt_neighbours(self) -> None:
        """Per-pair arrays that follow the neighbour list: keys, parameters, radius sums and minima."""
        i, j = self.neighbours.i, self.neighbours.j
        self.pair_keys = self.neighbours.keys
        self.pair_params = self.parameters("particle", i, j)
        self.radius_sum = self.radius[i] + self.radius[j]
        self.radius_min = np.minimum(self.radius[i], self.radius[j])

    def state(self) -> dict:
        """Everything a checkpoint needs to continue bit-identically (arrays only)."""
        nl = self.neighbours
        return {"pair_keys": self.pair_keys, "pair_history": self.pair_history, "wall_history": self.wall_history,
                "nl_pos_at_build": nl.pos_at_build if nl.pos_at_build is not None else np.zeros((0, 2)),
                "nl_builds": np.array(nl.builds)}

    def restore(self, state: dict) -> None:
        nl = self.neighbours
        nl.keys = state["pair_keys"].astype(np.int64)
        nl.i, nl.j = nl.keys // self.n, nl.keys % self.n
        nl.pos_at_build = state["nl_pos_at_build"] if len(state["nl_pos_at_build"]) else None
        nl.builds = int(state["nl_builds"])
        self.adopt_neighbours()
        self.pair_history = state["pair_history"].copy()
        self.wall_history = state["wall_history"].copy()

    def commit(self) -> None:
        """Keep the contact histories of the latest evaluation (call once per accepted step)."""
        self.pair_history = self.latest.pair_history
        self.wall_history = self.latest.wall_history

    def pair_forces(self, pos, vel):
        """Particle–particle contacts: (i, j, force on i (C, 2), overlap ratio, history (M,)).

        Real arithmetic only: numpy's SIMD kernels for complex abs/division differ from its scalar ones in the
        last bit, which would make runs depend on memory alignment.
        """
        i, j = self.neighbours.i, self.neighbours.j
        rx, ry = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
        dist = np.sqrt(rx * rx + ry * ry)
        overlap = self.radius_sum - dist
        touching = np.flatnonzero(overlap > 0)
        ci, cj, ov = i[touching], j[touching], overlap[touching]
        nx, ny = rx[touching] / dist[touching], ry[touching] / dist[touching]
        vx, vy = vel[ci, 0] - vel[cj, 0], vel[ci, 1] - vel[cj, 1]
        mi, mj = self.mass[ci], self.mass[cj]
        params = {k: (p[touching] if isinstance(p, np.ndarray) else p) for k, p in self.pair_params.items()}
        # s = (ny, -nx): v·s = vx ny - vy nx
        fn, fs, new = self.law(ov, vx * nx + vy * ny, vx * ny - vy * nx, mi * mj / (mi + mj),
                               self.pair_history[touching], params, self.dt, **self.law_options)
        history = np.zeros(len(i))
        history[touching] = new
        ratio = float((ov / self.radius_min[touching]).max()) if len(ov) else 0.0
        return ci, cj, np.column_stack((fn * nx + fs * ny, fn * ny - fs * nx)), ratio, history

    def wall_forces(self, pos, vel, wall_pos, wall_vel):
        """Disc–wall contacts: (disc, wall, force on the disc (C, 2), overlap ratio, history (N, 3))."""
        overlap = self.radius[:, None] - walls.gaps(pos, wall_pos)  # (N, 3)
        disc, wall = np.nonzero(overlap > 0)
        n, s = walls.NORMALS[wall], walls.TANGENTS[wall]
        v = vel[disc] - wall_vel[wall]
        ov = overlap[disc, wall]
        params = {k: p[disc, wall] for k, p in self.wall_params.items()}
        fn, fs, new = self.law(ov, dot(v, n), dot(v, s), self.mass[disc],
                               self.wall_history[disc, wall], params, self.dt, **self.law_options)
        history = np.zeros((self.n, 3))
        history[disc, wall] = new
        ratio = float((ov / self.radius[disc]).max()) if len(ov) else 0.0
        return disc, wall, fn[:, None] * n + fs[:, None] * s, ratio, history
