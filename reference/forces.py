"""Force evaluation, in YADE's pipeline order: neighbour list → contact geometry → law → summed forces.

:class:`ForceField` holds what does not change during a run (radii, masses, parameter sets, law), for one system or for an *ensemble* of B independent systems (seeds, sweep points)
advanced together: their discs are concatenated, ``system`` (N,) tells which box each disc is in, and each
system has its own scene (walls, parameters). Systems never interact: the neighbour search sees each box
shifted along x by more than the contact reach.

``evaluate(pos, vel, wall_pos, wall_vel, histories)`` takes the contact histories of the last accepted step
(:class:`Histories`) and returns an :class:`Evaluation`: the net contact force on every disc, the force of each
wall on the particles of each system, and the histories after this evaluation. It never stores histories: the
caller (:class:`reference.engine.Simulation`) keeps those of the step it accepts, so an evaluation that is not
a step (the forces at t = 0) cannot advance them. The field itself holds only what follows from the
positions: the neighbour list and the per-pair parameters of its candidates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import walls
from .contacts import NeighbourList
from .laws import HISTORY_SHAPE, LAWS
from .mapping import mindlin_contact_parameters
from .particles import disc_masses
from .schedules import Schedules

PARAMETER_SETS = ("particle", "side", "bottom")  # contact kinds 0, 1, 2
WALL_KIND = np.array([1, 1, 2])                    # left, right -> side set; bottom -> bottom set
LEE_PARAMETERS = ("kn", "ks", "gn", "gs", "mu")
MAX_COORDINATE = 1e6  # cm: a disc this far away has been shot out by a diverging integration
SHARED_KEYS = (("run", "dt"), ("options", "normal"), ("options", "shear_history"), ("gravity",))


class BlowUp(RuntimeError):
    """The state became non-finite or discs overlap beyond the engine's bound.

    ``systems``: indices of the systems of the ensemble that blew up (None: not known, take all).
    """

    def __init__(self, message: str, systems=None):
        super().__init__(message)
        self.systems = None if systems is None else [int(b) for b in systems]


class BatchMismatch(ValueError):
    """Systems that cannot share one vectorised step (different time step, law options, gravity, ...)."""


@dataclass(frozen=True)
class Histories:
    """Contact histories (the law's, :data:`reference.laws.HISTORY_SHAPE` = H: ds in cm for lee1993): ``pair``
    (M, *H) for the candidate pairs whose sorted keys i*N + j are ``keys`` (M,) int64, ``wall`` (N, 3, *H) for
    each disc at each wall."""

    keys: np.ndarray
    pair: np.ndarray
    wall: np.ndarray


@dataclass(frozen=True)
class Evaluation:
    """Result of one force evaluation, for B systems. force (N, 2) dyn on each disc; wall_force (B, 3, 2) dyn,
    force of each wall on the particles; n_contacts (B,) particle–particle contacts; max_overlap_ratio (B,): the
    largest overlap / smaller radius of the contacts of each system; histories: the contact histories after
    this evaluation (those of the next step, if the step is accepted)."""

    force: np.ndarray
    wall_force: np.ndarray
    n_contacts: np.ndarray
    max_overlap_ratio: np.ndarray
    histories: Histories


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (M, 2) arrays, in a fixed order of operations (einsum's is not)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


def shared_value(scenes: list[dict], path: tuple) -> object:
    """A value that every scene of an ensemble must share (time step, law options, gravity)."""
    values = []
    for scene in scenes:
        node = scene
        for key in path:
            node = node[key]
        values.append(node)
    if any(v != values[0] for v in values):
        raise BatchMismatch(f"systems of one ensemble must share {'.'.join(path)}; got {values}")
    return values[0]


class ForceField:
    """Contact forces of B ≥ 1 systems of discs, each in the box of its own resolved scene."""

    def __init__(self, scenes: dict | list[dict], radius: np.ndarray, law: str = "lee1993", system=None):
        if law not in LAWS:
            raise ValueError(f"unknown law '{law}' (choose from {', '.join(LAWS)})")
        self.scenes = [scenes] if isinstance(scenes, dict) else list(scenes)
        self.scene = self.scenes[0]
        self.law_name, self.law, self.history_shape = law, LAWS[law], HISTORY_SHAPE[law]
        self.radius = np.asarray(radius, float)
        self.n, self.n_systems = len(self.radius), len(self.scenes)
        self.system = np.zeros(self.n, np.int64) if system is None else np.asarray(system, np.int64)
        for path in SHARED_KEYS:
            shared_value(self.scenes, path)
        opts = self.scene["options"]
        self.law_options = dict(normal=opts["normal"], shear_history=opts["shear_history"]) if law == "lee1993" else {}
        self.dt = self.scene["run"]["dt"]
        self.mass = self.per_system(lambda s, a: disc_masses(a, s["particles"]["density"], s["options"]["mass"]))
        self.neighbours = NeighbourList(self.radius, min(s["run"]["skin"] for s in self.scenes))
        self.x_offset = self.box_offsets()
        self.wall_motion = walls.WallMotion(self.scenes)
        self.wall_params = self.parameters_for_walls()
        self.schedules = Schedules(self.scenes, self.system)

    def no_histories(self) -> Histories:
        """The histories before any contact: no candidate pairs, every wall history 0."""
        return Histories(np.zeros(0, np.int64), np.zeros((0, *self.history_shape)),
                         np.zeros((self.n, 3, *self.history_shape)))

    def per_system(self, values_of) -> np.ndarray:
        """Concatenate ``values_of(scene, radii of its discs)`` over the systems, in disc order (N, ...)."""
        out = np.empty(self.n)
        for b, scene in enumerate(self.scenes):
            mine = self.system == b
            out[mine] = values_of(scene, self.radius[mine])
        return out

    def box_offsets(self) -> np.ndarray | None:
        """x shift of each disc that puts the boxes side by side, far beyond contact reach (None for B = 1)."""
        if self.n_systems == 1:
            return None
        gap = 2 * self.neighbours.reach + 1.0
        widths = np.array([s["box"]["width"] for s in self.scenes])
        starts = np.concatenate(([0.0], np.cumsum(widths + gap)[:-1]))
        return starts[self.system]

    # -- walls ------------------------------------------------------------------------------------
    def wall_positions(self, t: float) -> np.ndarray:
        """Wall reference points of every system at time t, (B, 3, 2)."""
        return self.wall_motion.positions(t)

    def wall_velocities(self, t: float) -> np.ndarray:
        """Exact wall velocities of every system at time t, (B, 3, 2)."""
        return self.wall_motion.velocities(t)

    def wall_step_velocities(self, t: float) -> np.ndarray:
        """Mean wall velocities over the step ending at t, (B, 3, 2) (leapfrog's pairing)."""
        return self.wall_motion.step_velocities(t, self.dt)

    # -- parameters -------------------------------------------------------------------------------
    def pair_parameters(self, i: np.ndarray, j: np.ndarray) -> dict:
        """Law parameters of candidate pairs (i, j): per pair (M,) arrays, or scalars when all systems agree."""
        if self.law_name == "lee1993":
            table = {k: np.array([s["contact"]["particle"][k] for s in self.scenes]) for k in LEE_PARAMETERS}
            return {k: (float(v[0]) if np.all(v == v[0]) else v[self.system[i]]) for k, v in table.items()}
        out = {k: np.empty(len(i)) for k in ("kno", "kso", "betan", "betas", "mu")}
        for b, scene in enumerate(self.scenes):
            mine = self.system[i] == b
            for k, v in mindlin_contact_parameters(scene, "particle", self.radius[i[mine]],
                                                   self.radius[j[mine]]).items():
                out[k][mine] = v
        return out

    def wall_parameters(self, scene: dict, kind: str, a: np.ndarray) -> dict:
        if self.law_name == "lee1993":
            return {k: scene["contact"][kind][k] for k in LEE_PARAMETERS}
        return mindlin_contact_parameters(scene, kind, a)

    def parameters_for_walls(self) -> dict:
        """Law parameters of every disc at every wall of its own box: dict of (N, 3) arrays."""
        names = ("kn", "ks", "gn", "gs", "mu") if self.law_name == "lee1993" else ("kno", "kso", "betan", "betas", "mu")
        out = {k: np.empty((self.n, 3)) for k in names}
        for w in range(3):
            kind = PARAMETER_SETS[WALL_KIND[w]]
            for k in names:
                out[k][:, w] = self.per_system(lambda s, a: self.wall_parameters(s, kind, a)[k])
        return out

    def set_step(self, step: int) -> None:
        """Make the parameters those of step ``step`` (a scheduled wall friction; nothing without a schedule)."""
        if self.schedules:
            self.schedules.apply(self.wall_params, step)

    # -- pipeline ---------------------------------------------------------------------------------
    def evaluate(self, pos: np.ndarray, vel: np.ndarray, wall_pos: np.ndarray, wall_vel: np.ndarray,
                 histories: Histories) -> Evaluation:
        """Contact forces for positions and velocities (N, 2); wall_pos and wall_vel (B, 3, 2); ``histories``
        those of the last accepted step (left unchanged; the new ones are in the result)."""
        search = pos if self.x_offset is None else np.column_stack((pos[:, 0] + self.x_offset, pos[:, 1]))
        if self.neighbours.update(search):
            wild = ~np.all(np.abs(search) < MAX_COORDINATE, axis=1)  # also catches NaN
            if wild.any():
                raise BlowUp(f"positions beyond {MAX_COORDINATE:g} cm (or non-finite) at a neighbour-list rebuild",
                             np.unique(self.system[wild]))
            self.adopt_neighbours()
        pair_history = histories.pair
        if histories.keys is not self.pair_keys:  # made for another candidate list: map ds onto this one
            pair_history = self.neighbours.carry(histories.keys, histories.pair)
        ci, cj, (px, py), ratio_pp, pair_history = self.pair_forces(pos, vel, pair_history)
        cw, wall, (wx, wy), ratio_w, wall_history = self.wall_forces(pos, vel, wall_pos, wall_vel, histories.wall)
        # one scatter for every contact: +f on i, -f on j, +f on the disc at a wall
        on = np.concatenate((ci, cj, cw))
        force = np.column_stack((np.bincount(on, np.concatenate((px, -px, wx)), self.n),
                                 np.bincount(on, np.concatenate((py, -py, wy)), self.n)))
        slot, bins = self.system[cw] * 3 + wall, 3 * self.n_systems
        wall_force = np.column_stack((np.bincount(slot, wx, bins), np.bincount(slot, wy, bins)))
        n_contacts = np.bincount(self.system[ci], minlength=self.n_systems)
        return Evaluation(force, wall_force.reshape(self.n_systems, 3, 2), n_contacts,
                          np.maximum(self.max_per_system(ratio_pp, ci), self.max_per_system(ratio_w, cw)),
                          Histories(self.pair_keys, pair_history, wall_history))

    def max_per_system(self, values: np.ndarray, disc: np.ndarray) -> np.ndarray:
        """Largest of ``values`` (C,) per system (B,), 0 where a system has none; ``disc`` (C,) must be
        non-decreasing (contacts come in disc order), so that each system's contacts are one segment."""
        out = np.zeros(self.n_systems)
        if len(values):
            system = self.system[disc]
            first = np.searchsorted(system, np.arange(self.n_systems))
            present = first < np.searchsorted(system, np.arange(self.n_systems), side="right")
            out[present] = np.maximum.reduceat(values, first[present])
        return out

    def adopt_neighbours(self) -> None:
        """Per-pair arrays that follow the neighbour list: keys, parameters, radius sums and minima."""
        i, j = self.neighbours.i, self.neighbours.j
        self.pair_keys = self.neighbours.keys
        self.pair_params = self.pair_parameters(i, j)
        self.radius_sum = self.radius[i] + self.radius[j]
        self.radius_min = np.minimum(self.radius[i], self.radius[j])
        self.wall_candidates = self.discs_near_walls(self.neighbours.pos_at_build)

    def discs_near_walls(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(disc, wall) pairs that may touch before the next rebuild: within radius + skin of the nearest
        position the wall can reach. Valid while no disc moves more than skin/2 (the rebuild criterion)."""
        if self.x_offset is not None:
            pos = np.column_stack((pos[:, 0] - self.x_offset, pos[:, 1]))
        rest = self.wall_motion.rest[:, np.arange(3), walls.AXIS][self.system]             # (N, 3)
        gap = (pos[:, walls.AXIS] - rest) * walls.NORMALS[np.arange(3), walls.AXIS]
        near = gap - self.wall_motion.normal_reach()[self.system] < self.radius[:, None] + self.neighbours.skin
        disc, wall = np.nonzero(near)
        return disc, wall

    def state(self, histories: Histories) -> dict:
        """Everything a checkpoint needs to continue bit-identically (arrays only): the neighbour list and
        ``histories``, which must belong to it (those of the last accepted step)."""
        nl = self.neighbours
        return {"pair_keys": histories.keys, "pair_history": histories.pair, "wall_history": histories.wall,
                "nl_pos_at_build": nl.pos_at_build if nl.pos_at_build is not None else np.zeros((0, 2)),
                "nl_builds": np.array(nl.builds)}

    def restore(self, state: dict) -> Histories:
        """Take the neighbour list of a :meth:`state`; returns its histories."""
        nl = self.neighbours
        nl.keys = state["pair_keys"].astype(np.int64)
        nl.i, nl.j = nl.keys // self.n, nl.keys % self.n
        nl.pos_at_build = state["nl_pos_at_build"] if len(state["nl_pos_at_build"]) else None
        nl.builds = int(state["nl_builds"])
        self.adopt_neighbours()
        return Histories(self.pair_keys, state["pair_history"].copy(), state["wall_history"].copy())

    @staticmethod
    def select_state(state: dict, keep: np.ndarray) -> dict:
        """The :meth:`state` of the discs where ``keep`` (N,) is True, as if they had run alone.

        Pair keys are renumbered for the kept discs (the map is monotone, so the keys stay sorted); the
        neighbour list of a subset of whole systems stays valid, so it is kept rather than rebuilt.
        """
        n = len(keep)
        new_index = np.cumsum(keep) - 1
        i, j = state["pair_keys"] // n, state["pair_keys"] % n
        pairs = keep[i]  # systems never share a pair, so j is kept with i
        at_build = state["nl_pos_at_build"]
        return {"pair_keys": new_index[i[pairs]] * int(keep.sum()) + new_index[j[pairs]],
                "pair_history": state["pair_history"][pairs], "wall_history": state["wall_history"][keep],
                "nl_pos_at_build": at_build[keep] if len(at_build) else at_build, "nl_builds": state["nl_builds"]}

    def normal_arg(self, nx: np.ndarray, ny: np.ndarray) -> dict:
        """The unit normals (C, 2) for a law whose history is a vector in the lab frame, which it turns with the
        contact (reference.laws, "Histories"); nothing for a law with a scalar history."""
        return {"n": np.column_stack((nx, ny))} if self.history_shape else {}

    def pair_forces(self, pos, vel, history):
        """Particle–particle contacts, given the ``history`` (M, *H) of the candidate pairs: (i, j, (fx, fy) on
        i, overlap / smaller radius, each (C,), new history (M, *H)).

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
                               history[touching], params, self.dt, **self.law_options, **self.normal_arg(nx, ny))
        out = np.zeros((len(i), *self.history_shape))
        out[touching] = new
        return ci, cj, (fn * nx + fs * ny, fn * ny - fs * nx), ov / self.radius_min[touching], out

    def wall_forces(self, pos, vel, wall_pos, wall_vel, history):
        """Disc–wall contacts, given the ``history`` (N, 3, *H): (disc, wall, (fx, fy) on the disc,
        overlap / radius, each (C,), new history (N, 3, *H))."""
        near, near_wall = self.wall_candidates
        axis, sign = walls.AXIS[near_wall], walls.NORMALS[near_wall, walls.AXIS[near_wall]]
        system = self.system[near]
        gap = (pos[near, axis] - wall_pos[system, near_wall, axis]) * sign
        overlap = self.radius[near] - gap
        touching = np.flatnonzero(overlap > 0)
        disc, wall, ov = near[touching], near_wall[touching], overlap[touching]
        n, s = walls.NORMALS[wall], walls.TANGENTS[wall]
        v = vel[disc] - wall_vel[system[touching], wall]
        flat = disc * 3 + wall  # one flat index instead of 2-D fancy indexing (N, 3) arrays
        params = {k: p.ravel()[flat] for k, p in self.wall_params.items()}
        per_slot = (3 * self.n, *self.history_shape)  # (N, 3, *H) as one row per (disc, wall)
        fn, fs, new = self.law(ov, dot(v, n), dot(v, s), self.mass[disc], history.reshape(per_slot)[flat],
                               params, self.dt, **self.law_options, **self.normal_arg(n[:, 0], n[:, 1]))
        out = np.zeros((self.n, 3, *self.history_shape))
        out.reshape(per_slot)[flat] = new
        return disc, wall, (fn * n[:, 0] + fs * s[:, 0], fn * n[:, 1] + fs * s[:, 1]), ov / self.radius[disc], out
