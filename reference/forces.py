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
from functools import cached_property

import numpy as np

from . import energy, walls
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
# Touching share of the candidates below which the law runs on the touching ones only: compacting costs a gather
# per constant, running on the candidates apart costs the law on them. Measured on 32 x 150 asym-shear with wider
# skins (same contacts, more candidates apart; whole steps, interleaved): compacting is 17 % slower at 64 %
# touching and 14 % faster at 53 %; the crossover is near 58 %.
COMPACT_BELOW = 0.6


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


class Evaluation:
    """Result of one force evaluation, for B systems: ``force`` (N, 2) dyn on each disc and ``histories``, the
    contact histories after this evaluation (those of the next step, if the step is accepted).

    The diagnostics, needed only at samples, are computed on first use from arrays this evaluation owns:
    ``wall_force`` (B, 3, 2) dyn, force of each wall on the particles of each system; ``n_contacts`` (B,)
    particle–particle contacts; ``max_overlap_ratio`` (B,), the largest overlap / smaller radius of the
    contacts of each system (0 where it has none).

    With a ledger (``ledger`` not None: the law's ``terms``, the contacts' |overlap| and systems, the walls'
    velocities (B, 3, 2) and the contact powers of :func:`reference.energy.contact_powers`): ``sums`` (9 B,),
    :func:`reference.energy.power_sums`, ``wall_vel`` and ``stored_energy`` (B, 2) erg, normal and tangential
    elastic.
    """

    def __init__(self, force: np.ndarray, histories: Histories, candidates: Candidates, overlap: np.ndarray,
                 touching: np.ndarray, contacts: ContactSet, weights: np.ndarray, ledger: dict | None = None,
                 kept: dict | None = None):
        self.force, self.histories = force, histories
        self._candidates, self._overlap, self._touching = candidates, overlap, touching
        self._contacts, self._weights, self._ledger, self._kept = contacts, weights, ledger, kept

    @property
    def wall_vel(self) -> np.ndarray:
        """The walls' velocities (B, 3, 2) that this evaluation used (with a ledger)."""
        return self._ledger["wall_vel"]

    @cached_property
    def stored_energy(self) -> np.ndarray:
        led = self._ledger
        return energy.stored_energies(led["overlap"], led["terms"], self._contacts.params["ks"], led["system"],
                                      self._candidates.n_systems)

    @cached_property
    def wall_force(self) -> np.ndarray:
        b = self._candidates.n_systems
        if self._ledger is not None:  # the same sums, in the same order
            return self.sums[3 * b:].reshape(b, 3, 2)
        return self._contacts.wall_force(self._weights, b)

    @cached_property
    def sums(self) -> np.ndarray:
        """The ledger's per-system sums, :func:`reference.energy.power_sums`."""
        led, contacts = self._ledger, self._contacts
        fx, fy = contacts.wall_weights(self._weights)
        return energy.power_sums(led["damping"], led["tangential"], led["terms"]["sliding"], led["system"], fx, fy,
                                 contacts.wall_slot, self._candidates.n_systems)

    def contact_records(self) -> dict:
        """The touching contacts one by one, (C,) each, in the contact list's order (pairs i < j by pair key,
        then (disc, wall) disc by disc), for an evaluation made with :attr:`ForceField.keep_contacts` (or
        ``keep_once``) set: ``disc`` the disc i; ``other`` the disc j of a pair, -1 at a wall; ``wall`` 0, 1, 2
        (left, right, bottom), -1 for a pair; ``overlap`` cm; ``fn``, ``fs`` (the applied forces along n and s,
        dyn); ``vn``, ``vs`` cm/s; with a ledger also ``elastic`` k_n δ^{3/2} and ``friction`` f_t, dyn,
        ``sliding`` (at the Coulomb cap) and the ledger's contact powers ``damping`` (taken out) and
        ``tangential`` (f_t v_s), erg/s."""
        led, kept, contacts, n = self._ledger, self._kept, self._contacts, self._candidates.n
        if kept is None:
            raise ValueError("this evaluation kept no contact records (ForceField.keep_contacts was not set)")
        # a Selection that ran the law on every candidate left those apart in, with zero forces
        keep = self._touching if len(self._touching) == len(contacts.m_e) else np.ones(len(contacts.m_e), bool)
        is_wall = np.arange(len(keep)) >= contacts.m
        far = contacts.gather[2] // 2  # the disc j, or n + 3 * system + wall
        values = {"disc": contacts.gather[0] // 2, "other": np.where(is_wall, -1, far),
                  "wall": np.where(is_wall, (far - n) % 3, -1), **kept}
        if led is not None:
            values.update(elastic=led["terms"]["elastic"], friction=led["terms"]["friction"],
                          sliding=led["terms"]["sliding"], damping=led["damping"], tangential=led["tangential"])
        out = {k: np.asarray(v)[keep] for k, v in values.items()}
        out["overlap"] = self._overlap[self._touching]  # the selected touching ones, in the same order
        return out

    def snapshot_contacts(self, part: slice) -> dict:
        """The touching contacts of the discs ``part`` (one system's, its first disc numbered 0) in the form of
        :meth:`reference.outputs.Recorder.snapshot`: ``i``, ``j`` (the other disc, or -1 - wall), ``fn``,
        ``fs``, ``overlap``, ``vn``."""
        rec = self.contact_records()
        start = part.start or 0
        mine = (rec["disc"] >= start) & (rec["disc"] < part.stop)  # systems never share a contact
        wall = rec["wall"][mine]
        return {"i": rec["disc"][mine] - start, "j": np.where(wall < 0, rec["other"][mine] - start, -1 - wall),
                **{k: rec[k][mine] for k in ("fn", "fs", "overlap", "vn")}}

    @cached_property
    def n_contacts(self) -> np.ndarray:
        c = self._candidates
        return np.bincount(c.pair_system[self._touching[:c.m]], minlength=c.n_systems)

    @cached_property
    def max_overlap_ratio(self) -> np.ndarray:
        c = self._candidates
        ratio = np.where(self._touching, self._overlap, 0.0) / c.contact_radius
        return np.maximum(segment_max(ratio[:c.m], c.pair_system, c.n_systems),
                          segment_max(ratio[c.m:], c.wall_system, c.n_systems))


def uniform_as_scalar(values: np.ndarray) -> np.ndarray | float:
    """``values`` (C,), or their one value as a float when all are equal: the law multiplies by a scalar
    with the same result and reads one array less."""
    return float(values[0]) if len(values) and np.all(values == values[0]) else values


def segment_max(values: np.ndarray, system: np.ndarray, n_systems: int) -> np.ndarray:
    """Largest of ``values`` (C,) per system (B,), 0 where a system has none (values are >= 0); ``system``
    (C,) must be non-decreasing, so that each system's values are one segment."""
    out = np.zeros(n_systems)
    if len(values):
        first = np.searchsorted(system, np.arange(n_systems))
        present = first < np.searchsorted(system, np.arange(n_systems), side="right")
        out[present] = np.maximum.reduceat(values, first[present])
    return out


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

    def __init__(self, scenes: dict | list[dict], radius: np.ndarray, law: str = "lee1993", system=None,
                 ledger: bool = False):
        """``ledger``: every evaluation also gives the energy ledger's powers and stored energies (lee1993 only)."""
        if law not in LAWS:
            raise ValueError(f"unknown law '{law}' (choose from {', '.join(LAWS)})")
        self.scenes = [scenes] if isinstance(scenes, dict) else list(scenes)
        self.scene = self.scenes[0]
        self.law_name, self.law, self.history_shape = law, LAWS[law], HISTORY_SHAPE[law]
        if ledger and law != "lee1993":
            raise ValueError(f"the energy ledger needs the lee1993 law, not '{law}'")
        self.ledger = ledger
        self.keep_contacts = False  # each evaluation keeps its contacts' forces and velocities (contact_records)
        self.keep_once = False      # the next evaluation keeps them (a snapshot's); cleared by that evaluation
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
        self.shift = None if self.x_offset is None else np.column_stack((self.x_offset, np.zeros(self.n)))
        self.wall_motion = walls.WallMotion(self.scenes)
        self.wall_params = self.parameters_for_walls()
        self.schedules = Schedules(self.scenes, self.system)
        self.candidates = None  # made at the first neighbour-list build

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
            if self.candidates is not None:
                self.candidates.take_wall_parameter(self.wall_params, "mu")

    # -- pipeline ---------------------------------------------------------------------------------
    def evaluate(self, pos: np.ndarray, vel: np.ndarray, wall_pos: np.ndarray, wall_vel: np.ndarray,
                 histories: Histories) -> Evaluation:
        """Contact forces for positions and velocities (N, 2); wall_pos and wall_vel (B, 3, 2); ``histories``
        those of the last accepted step (left unchanged; the new ones are in the result).

        The law runs once on the candidates of a :class:`Selection` (pairs and walls together): on every
        candidate, those that do not touch getting exact zeros (force and history), or on the touching ones
        only; either way each disc's force is the sum of its contacts' forces in the order of the contact list
        (pairs as i, pairs as j, walls), with or without zeros in between.
        """
        self.update_neighbours(pos)
        c = self.candidates
        pair_history = histories.pair
        if histories.keys is not self.pair_keys:  # made for another candidate list: map ds onto this one
            pair_history = self.neighbours.carry(histories.keys, histories.pair)
        overlap, rx, ry, dist = c.overlaps(pos, wall_pos)
        touching = overlap > 0
        chosen = Selection(c, touching)
        contacts = chosen.contacts
        vn, vs = contacts.kinematics(chosen.pick_pairs(rx), chosen.pick_pairs(ry), chosen.pick_pairs(dist), vel,
                                     wall_vel)
        # |overlap|: the touching ones as they are, and for any others a value that pow computes at full speed
        # (it is slow at 0 and below); what the law makes of it is multiplied by 0
        size = np.abs(chosen.pick(overlap))
        terms = {} if self.ledger else None
        asked = {} if terms is None else {"terms": terms}
        fn, fs, new = self.law(size, vn, vs, contacts.m_e, chosen.pick(c.histories(pair_history, histories.wall)),
                               contacts.params, self.dt, **self.law_options,
                               **self.normal_arg(contacts.nx, contacts.ny), **asked)
        fn, fs = chosen.weighted(fn), chosen.weighted(fs)
        kept = {"fn": fn, "fs": fs, "vn": vn.copy(), "vs": vs.copy()} if self.keep_contacts or self.keep_once else None
        self.keep_once = False
        ledger = None if terms is None else self.ledger_of(chosen, terms, fn, fs, vn, vs, size, wall_vel)
        weights = contacts.force_weights(fn, fs)  # overwrites vn, vs (scratch): the ledger and kept have read them
        # one scatter for every contact and both components: +f on i, -f on j, +f on the disc at a wall
        force = np.bincount(contacts.scatter, weights, 2 * self.n).reshape(self.n, 2)
        new = chosen.spread(chosen.only_touching(new))  # +0 where apart, as a new contact
        return Evaluation(force, Histories(self.pair_keys, new[:c.m], c.wall_histories(new[c.m:])), c, overlap,
                          touching, contacts, weights, ledger, kept)

    def ledger_of(self, chosen: Selection, terms: dict, fn, fs, vn, vs, size, wall_vel) -> dict:
        """What an :class:`Evaluation` needs for the energy ledger, from the law's ``terms`` (made 0 where apart,
        like fn and fs) and the selected contacts' velocities and |overlap| (C',); wall_vel (B, 3, 2)."""
        for key in ("elastic", "friction"):
            chosen.weighted(terms[key])
        damping, tangential = energy.contact_powers(fn, fs, vn, vs, terms, chosen.contacts.params["gs"])
        return {"terms": terms, "overlap": size, "system": chosen.pick(self.candidates.system), "wall_vel": wall_vel,
                "damping": damping, "tangential": tangential}

    def update_neighbours(self, pos: np.ndarray) -> None:
        """Rebuild the neighbour list and the candidates when a disc has moved too far; raise :class:`BlowUp`
        on positions beyond :data:`MAX_COORDINATE` at a rebuild."""
        if not self.neighbours.stale(pos, self.shift):
            return
        search = pos if self.x_offset is None else np.column_stack((pos[:, 0] + self.x_offset, pos[:, 1]))
        wild = ~np.all(np.abs(search) < MAX_COORDINATE, axis=1)  # also catches NaN
        if wild.any():
            raise BlowUp(f"positions beyond {MAX_COORDINATE:g} cm (or non-finite) at a neighbour-list rebuild",
                         np.unique(self.system[wild]))
        self.neighbours.build(search)
        self.adopt_neighbours()

    def adopt_neighbours(self) -> None:
        """The candidates that follow the neighbour list: pair keys, wall candidates and their constants."""
        self.pair_keys = self.neighbours.keys
        disc, wall = self.discs_near_walls(self.neighbours.pos_at_build)
        self.candidates = Candidates(self, self.neighbours.i, self.neighbours.j, disc, wall)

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


class ContactSet:
    """Contacts the law runs on, M pairs then K (disc, wall) contacts, with what each needs besides its overlap:
    ``gather`` (4, M + K) flat indices of the velocities of both sides, x_i, y_i, x_j, y_j, in the discs'
    (N, 2) velocities followed by the walls' (B, 3, 2) (for a wall contact: the disc's, then the wall's);
    ``wall_slot`` (K,) the row 3 * system + wall; ``wall_normal`` (2, K); ``m_e`` (M + K,) effective mass, g;
    ``params`` the law's parameters, (M + K,) each or a scalar. ``nx, ny`` (M + K,) hold the unit normals (the
    pairs': written by :meth:`kinematics`). ``scatter`` gives the (N, 2) flat index that each force component
    of :meth:`force_weights` adds to: the order of each disc's sum (its pairs as i, as j, its walls).
    """

    def __init__(self, gather, pairs: int, wall_slot, wall_normal, m_e, params):
        self.gather, self.wall_slot, self.wall_normal = gather, wall_slot, wall_normal
        self.m_e, self.params = m_e, params
        self.m, self.k = pairs, len(wall_slot)
        c = self.m + self.k
        self.nx, self.ny = np.empty(c), np.empty(c)
        self.nx[self.m:], self.ny[self.m:] = wall_normal
        self.vx, self.vy = np.empty(c), np.empty(c)
        self.scratch = np.empty((2, c))
        g, m = gather, self.m  # rows 0 and 2 of g are 2 i and 2 j (or 2 disc), rows 1 and 3 those + 1
        self.scatter = np.concatenate((g[0, :m], g[2, :m], g[0, m:], g[1, :m], g[3, :m], g[1, m:]))

    def subset(self, index: np.ndarray, pairs: int) -> ContactSet:
        """The contacts ``index`` (C',) of this set, ascending, of which the first ``pairs`` are pairs."""
        w = index[pairs:] - self.m
        return ContactSet(self.gather.take(index, axis=1), pairs, self.wall_slot.take(w),
                          self.wall_normal.take(w, axis=1), self.m_e.take(index),
                          {k: v if isinstance(v, float) else v.take(index) for k, v in self.params.items()})

    def kinematics(self, rx, ry, dist, vel: np.ndarray, wall_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normal and tangential relative velocity, (M + K,) each, cm/s, from the pairs' separations
        r_i - r_j (rx, ry, dist: (M,), cm), the velocities (N, 2) and the walls' (B, 3, 2); writes the pairs'
        normals into ``nx, ny``. n points from j (or the wall) to i, s = (ny, -nx): v·s = vx ny - vy nx."""
        m, nx, ny, vx, vy = self.m, self.nx, self.ny, self.vx, self.vy
        np.divide(rx, dist, out=nx[:m])
        np.divide(ry, dist, out=ny[:m])
        v = np.concatenate((vel.reshape(-1), wall_vel.reshape(-1))).take(self.gather)
        np.subtract(v[0], v[2], out=vx)
        np.subtract(v[1], v[3], out=vy)
        a, b = self.scratch
        vn = np.add(np.multiply(vx, nx, out=a), vy * ny, out=a)
        vs = np.subtract(np.multiply(vx, ny, out=b), vy * nx, out=b)
        return vn, vs

    def force_weights(self, fn: np.ndarray, fs: np.ndarray) -> np.ndarray:
        """The force components of every contact in the order of :attr:`scatter`: x then y, each as
        (+f of the pairs on i, -f on j, +f of the walls), (2 (2M + K),), dyn; from fn, fs (M + K,) along n, s."""
        m, length = self.m, 2 * self.m + self.k
        out = np.empty(2 * length)
        a, b = self.scratch
        for start, (p, q, sign) in zip((0, length), ((self.nx, self.ny, np.add), (self.ny, self.nx, np.subtract))):
            np.multiply(fn, p, out=a)  # x: fn nx + fs ny; y: fn ny - fs nx
            np.multiply(fs, q, out=b)
            sign(a[:m], b[:m], out=out[start:start + m])
            np.negative(out[start:start + m], out=out[start + m:start + 2 * m])
            sign(a[m:], b[m:], out=out[start + 2 * m:start + length])
        return out

    def wall_weights(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The x and y components of the wall contacts' forces on their discs, (K,) each, dyn, in
        :meth:`force_weights`."""
        length = 2 * self.m + self.k
        return weights[2 * self.m:length], weights[length + 2 * self.m:]

    def wall_force(self, weights: np.ndarray, n_systems: int) -> np.ndarray:
        """Force of each wall on the particles of each of the B systems, (B, 3, 2), dyn, from
        :meth:`force_weights`."""
        bins = 3 * n_systems
        fx, fy = self.wall_weights(weights)
        return np.column_stack((np.bincount(self.wall_slot, fx, bins),
                                np.bincount(self.wall_slot, fy, bins))).reshape(n_systems, 3, 2)


class Selection:
    """The candidates that the law runs on in one step, from ``touching`` (C,): every candidate, those apart
    weighted by 0 (``index`` None), or, when fewer than :data:`COMPACT_BELOW` of them touch, only the
    touching ones (``index`` (C',) into the candidates, ascending: pairs, then walls). Either way each
    touching contact's arithmetic is the same, and each disc's sum adds its contacts in the same order (the
    zeros left out add nothing). ``contacts`` is the :class:`ContactSet` of the selected candidates.
    """

    def __init__(self, candidates: Candidates, touching: np.ndarray):
        self.touching = touching
        if np.count_nonzero(touching) < COMPACT_BELOW * len(touching):
            self.index = np.flatnonzero(touching)
            self.contacts = candidates.all.subset(self.index, int(np.searchsorted(self.index, candidates.m)))
        else:
            self.index, self.contacts = None, candidates.all
            self.factor = touching.astype(float)  # 1 or 0

    def pick(self, values: np.ndarray) -> np.ndarray:
        """The selected rows of per-candidate ``values`` (C, ...)."""
        return values if self.index is None else values.take(self.index, axis=0)

    def pick_pairs(self, values: np.ndarray) -> np.ndarray:
        """The selected rows of per-pair ``values`` (M,)."""
        return values if self.index is None else values.take(self.index[:self.contacts.m])

    def only_touching(self, values: np.ndarray) -> np.ndarray:
        """Per-contact ``values`` (C', ...) with those of the candidates apart made +0."""
        if self.index is None:
            return np.where(self.touching.reshape(-1, *(1,) * (values.ndim - 1)), values, 0.0)
        return values

    def weighted(self, values: np.ndarray) -> np.ndarray:
        """Per-contact forces ``values`` (C',) times 1 where touching, 0 where apart (in place): f * 1 is f and
        f * 0 a zero, which leaves every sum as it is."""
        if self.index is None:
            np.multiply(values, self.factor, out=values)
        return values

    def spread(self, values: np.ndarray) -> np.ndarray:
        """Per-candidate values (C, ...) from the selected ones (C', ...), +0 for the others."""
        if self.index is None:
            return values
        out = np.zeros((len(self.touching), *values.shape[1:]))
        out[self.index] = values
        return out


class Candidates:
    """Every contact that may occur before the next neighbour-list rebuild, as one flat list of C = M + K
    candidates: the M candidate pairs (i < j, in pair-key order) then the K (disc, wall) candidates (disc
    by disc, walls in order), with everything that stays fixed until the rebuild, so that a step gathers,
    computes and scatters each quantity in one pass over all of them (or over the touching ones, see
    :class:`Selection`).

    ``all`` is the :class:`ContactSet` of every candidate; ``contact_radius`` (C,) the smaller radius (a pair)
    or the disc's (a wall), cm. Flat indices address (N, 2) arrays as 2 * disc + axis and (B, 3, 2) wall
    arrays as 2 * (3 * system + wall) + axis.

    Real arithmetic only: numpy's SIMD kernels for complex abs/division differ from its scalar ones in the
    last bit, which would make runs depend on memory alignment. Each quantity is computed with the same
    operations, in the same order, as for a single contact.
    """

    def __init__(self, field: ForceField, i: np.ndarray, j: np.ndarray, disc: np.ndarray, wall: np.ndarray):
        self.n, self.n_systems, self.history_shape = field.n, field.n_systems, field.history_shape
        self.m, self.k = len(i), len(disc)
        axis = walls.AXIS[wall]
        self.radius_sum = field.radius[i] + field.radius[j]
        self.pair_system, self.wall_system = field.system[i], field.system[disc]
        self.system = np.concatenate((self.pair_system, self.wall_system))          # (C,)
        self.wall_flat = disc * 3 + wall                                            # a row of (N, 3) arrays
        wall_slot = self.wall_system * 3 + wall                                     # a row of (B, 3) arrays
        self.wall_gather, self.wall_point = 2 * disc + axis, 2 * wall_slot + axis
        self.wall_sign, self.wall_radius = walls.NORMALS[wall, axis], field.radius[disc]
        self.contact_radius = np.concatenate((np.minimum(field.radius[i], field.radius[j]), self.wall_radius))
        mi, mj = field.mass[i], field.mass[j]
        params = {k: uniform_as_scalar(np.concatenate((np.broadcast_to(v, (self.m,)),
                                                       field.wall_params[k].ravel()[self.wall_flat])))
                  for k, v in field.pair_parameters(i, j).items()}
        self.pair_gather = np.stack((2 * i, 2 * i + 1, 2 * j, 2 * j + 1))          # (4, M): x_i, y_i, x_j, y_j
        at_wall = np.stack((2 * disc, 2 * disc + 1, 2 * (self.n + wall_slot), 2 * (self.n + wall_slot) + 1))
        self.all = ContactSet(np.concatenate((self.pair_gather, at_wall), axis=1), self.m, wall_slot,
                              walls.NORMALS[wall].T, np.concatenate((mi * mj / (mi + mj), field.mass[disc])),
                              params)

    def take_wall_parameter(self, wall_params: dict, key: str) -> None:
        """Take parameter ``key`` of the wall candidates again from ``wall_params`` (N, 3) (a schedule)."""
        params = self.all.params
        values = np.array(np.broadcast_to(params[key], (self.m + self.k,)))
        values[self.m:] = wall_params[key].ravel()[self.wall_flat]
        params[key] = values

    def histories(self, pair: np.ndarray, wall: np.ndarray) -> np.ndarray:
        """The candidates' histories (C, *H) from those of the pairs (M, *H) and of the walls (N, 3, *H)."""
        return np.concatenate((pair, wall.reshape(3 * self.n, *self.history_shape)[self.wall_flat]))

    def wall_histories(self, new: np.ndarray) -> np.ndarray:
        """The (N, 3, *H) wall histories from the wall candidates' (K, *H); 0 at every other (disc, wall)."""
        out = np.zeros((self.n, 3, *self.history_shape))
        out.reshape(3 * self.n, *self.history_shape)[self.wall_flat] = new
        return out

    def overlaps(self, pos: np.ndarray, wall_pos: np.ndarray):
        """Overlap of every candidate, (C,), cm, from positions (N, 2) and the walls' (B, 3, 2), and the pairs'
        separations r_i - r_j: rx, ry, |r|, (M,) each, cm."""
        m, overlap = self.m, np.empty(self.m + self.k)
        g = pos.reshape(-1).take(self.pair_gather)
        rx, ry = g[0] - g[2], g[1] - g[3]
        dist = np.sqrt(rx * rx + ry * ry)
        np.subtract(self.radius_sum, dist, out=overlap[:m])
        gap = (pos.reshape(-1).take(self.wall_gather) - wall_pos.reshape(-1).take(self.wall_point)) * self.wall_sign
        np.subtract(self.wall_radius, gap, out=overlap[m:])
        return overlap, rx, ry, dist
