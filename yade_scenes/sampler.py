"""Measurements of a running YADE scene, fed to the shared writer :class:`reference.outputs.Recorder`.

Sampling convention (the reference engine's): sample k is taken after k steps are complete, at t = k dt from
the start of the driven phase; positions and velocities are those after the step, ``wall_force`` is the force
computed during that step (``O.forces`` is reset only when the next step starts). Sample 0 uses the forces of
a step-0 evaluation at the initial state (:func:`yade_scenes.build.initial_evaluation`), not zeros.
Wall positions are YADE's own (the walls' bodies, moved by YADE's engines); the phase φ = f t mod 1 is that of
the first vibrating wall (bottom first), NaN without vibration.

The :class:`Sampler` is a ``PyRunner`` placed after ``NewtonIntegrator`` with ``iterPeriod = sample_every`` and
``firstIterRun = sample_every - 1``: it runs at the end of the step during which O.iter = k - 1.

A sample costs a few YADE calls in C++ and no loop over the discs or contacts in Python (which cost 3 ms per
sample at N = 800, a third of 25 steps): the kinetic energy is ``utils.kineticEnergy`` (½ Σ m v², the discs do
not rotate and the walls have no mass), positions, velocities and the contacts (:func:`step_contacts`: the
forces of the step just done, which the sample's ``wall_force`` sums) are read only at the snapshots, and the
blow-up check runs on bounds (:func:`overlap_bound`) that fall back to the exact per-contact loop only when they
come near the limit.
"""
from __future__ import annotations

import math
import time

import numpy as np

from reference.engine import MAX_OVERLAP_RATIO   # the reference's blow-up bound, and why 0.9
from reference.scenes.drive import drive_frequency

from .build import BuiltScene, register_callable
from .layout import FIRST_PARTICLE, WALL_AXIS


def wall_forces(O) -> np.ndarray:
    """Force of each wall (left, right, bottom) ON THE PARTICLES, shape (3, 2) dyn: minus O.forces.f(wall)."""
    out = np.empty((3, 2))
    for k in range(3):
        f = O.forces.f(k)
        out[k, 0], out[k, 1] = -f[0], -f[1]
    return out


def wall_positions(O) -> np.ndarray:
    """Reference point of each wall (left, right, bottom) as YADE has moved it, shape (3, 2) cm."""
    out = np.empty((3, 2))
    for k in range(3):
        p = O.bodies[k].state.pos
        out[k, 0], out[k, 1] = p[0], p[1]
    return out


def drive_phase(scene: dict, t: float) -> float:
    """Phase φ = f t mod 1 of the drive (:func:`reference.scenes.drive.drive_frequency`), NaN without one."""
    f = drive_frequency(scene)
    return math.nan if f is None else (f * t) % 1.0


def particle_contacts(O) -> int:
    """Number of real particle-particle contacts (walls excluded)."""
    walls = sum(1 for w in range(FIRST_PARTICLE) for i in O.bodies[w].intrs() if i.isReal)
    return O.interactions.countReal() - walls


def positions_velocities(states) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of the discs, each (N, 2) cm and cm/s, from their State objects."""
    flat = []
    add = flat.extend
    for s in states:            # one Vector3 each for pos and vel: the fastest Python access measured
        p, v = s.pos, s.vel
        add((p[0], p[1], v[0], v[1]))
    a = np.array(flat, float).reshape(-1, 4)
    return a[:, :2], a[:, 2:]


def step_contacts(O, hook) -> dict:
    """The contacts of the step just done, in the form of :meth:`reference.outputs.Recorder.snapshot` (i the
    disc of body 2, j that of body 1 or -1 - wall; F_n, F_s the force on body 2 along n, from body 1 to body 2,
    and along s, n turned clockwise; overlap; v·n): lee1993's from its hook (its ``contact_records``),
    the native law's from ``O.interactions`` (the real ones that overlap, F = ``phys.normalForce +
    phys.shearForce`` split along n and s, v·n NaN: YADE keeps no relative velocity of its law's), pairs
    then walls, each part by (id1, id2) so that the order does not depend on YADE's container."""
    if hook is not None:
        return hook.contact_records()
    rows = []
    add = rows.extend
    for i in O.interactions:            # the real interactions: one Python pass (10-15 µs each), at the snapshots
        geom = i.geom
        depth = geom.penetrationDepth
        if depth > 0.0:
            phys = i.phys
            n, f = geom.normal, phys.normalForce + phys.shearForce
            add((i.id1, i.id2, depth, n[0], n[1], f[0], f[1]))
    a = np.array(rows, float).reshape(-1, 7)
    id1, id2 = a[:, 0].astype(np.int64), a[:, 1].astype(np.int64)
    order = np.lexsort((id2, id1, id1 < FIRST_PARTICLE))
    a, id1, id2 = a[order], id1[order], id2[order]
    nx, ny, fx, fy = a[:, 3], a[:, 4], a[:, 5], a[:, 6]
    return {"i": id2 - FIRST_PARTICLE, "j": np.where(id1 < FIRST_PARTICLE, -1 - id1, id1 - FIRST_PARTICLE),
            "fn": fx * nx + fy * ny, "fs": fx * ny - fy * nx, "overlap": a[:, 2], "vn": np.full(len(a), np.nan)}


class Sampler:
    """Records samples and snapshots into a Recorder; ``progress(k, total)`` is called at most every 0.5 s.

    At every sample it also checks the run as the reference engine does (non-finite state, an overlap beyond
    :data:`MAX_OVERLAP_RATIO` of the smaller radius); a failed check is kept in ``failure`` and stops YADE, so
    that the run stops after this step (an exception inside a PyRunner would only surface as "PyRunner error").
    """

    def __init__(self, built: BuiltScene, recorder, total_steps: int, progress=None):
        self.built, self.O, self.scene = built, built.O, built.scene
        self.recorder, self.total, self.progress = recorder, total_steps, progress
        run = self.scene["run"]
        self.dt, self.every, self.snap_every = run["dt"], run["sample_every"], run["snapshot_every"]
        self.radius = [math.inf] * FIRST_PARTICLE + [float(a) for a in built.radius]   # per body id, cm
        self.r_max = float(max(built.radius))
        from yade import utils      # importable only once YADE is (yadeimport, or the yade launcher)
        self.utils = utils
        self.refresh()
        self.last_progress = 0.0
        self.samples = 0
        self.seconds = 0.0                  # time spent in record(), s
        self.failure = None                 # why the run stopped, or None
        self.max_overlap_bound = 0.0        # largest bound of overlap / smaller radius at the samples

    def refresh(self) -> None:
        """Take the discs' State objects from YADE's current scene (again after ``O.load``)."""
        self.states = [self.O.bodies[i].state for i in self.built.particle_ids]

    def state(self) -> dict:
        """Series so far and counters, for a checkpoint."""
        return {**self.recorder.state(), "sampler_counts": np.array([self.samples, self.seconds,
                                                                     self.max_overlap_bound])}

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state` in YADE's reloaded scene."""
        self.refresh()
        self.recorder.restore(state)
        samples, self.seconds, self.max_overlap_bound = state["sampler_counts"].tolist()
        self.samples = int(samples)

    def steps_done(self) -> int:
        """Steps completed in the driven phase when called from the end of a step (PyRunner after Newton)."""
        return self.O.iter + 1

    def record(self, k: int) -> None:
        """Take sample k (after k steps) and, at the snapshot interval, a snapshot."""
        started = time.perf_counter()
        self.measure(k)
        self.seconds += time.perf_counter() - started

    def measure(self, k: int) -> None:
        # a non-finite velocity makes the kinetic energy non-finite (masses > 0), and positions become non-finite
        # only through velocities (pos += v dt), which stay non-finite once they are
        ke = float(self.utils.kineticEnergy())
        snap = k % self.snap_every == 0
        if snap:
            pos, vel = positions_velocities(self.states)
        if not math.isfinite(ke) or (snap and not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)))):
            self.stop(f"non-finite positions or velocities at step {k}")
            return
        bound = overlap_bound(self.O, self.utils, self.r_max)
        self.max_overlap_bound = max(self.max_overlap_bound, bound)
        # the exact loop 1 % below the limit, so that the round-off of the bound can never hide a crossing
        if bound > 0.99 * MAX_OVERLAP_RATIO:
            ratio = max_overlap_ratio(self.O, self.radius)
            if ratio > MAX_OVERLAP_RATIO:
                self.stop(f"overlap of {ratio:.2f} radii at step {k} (bound {MAX_OVERLAP_RATIO}); "
                          "reduce run.dt or check the stiffnesses")
                return
        t = k * self.dt
        self.recorder.sample(k, t, drive_phase(self.scene, t), wall_positions(self.O), wall_forces(self.O),
                             particle_contacts(self.O), ke)
        if snap:
            self.recorder.snapshot(k, pos, vel, step_contacts(self.O, self.built.hook))
        self.samples += 1
        if self.progress is not None:
            now = time.perf_counter()
            if now - self.last_progress > 0.5 or k >= self.total:
                self.last_progress = now
                self.progress(k, self.total)

    def stop(self, why: str) -> None:
        """Record the failure and let YADE stop after this step."""
        self.failure = why
        self.O.stopAtIter = self.O.iter + 1     # O.pause() here would leave O.run(n, True) waiting forever

    def __call__(self) -> None:
        self.record(self.steps_done())

    def engine(self, yade):
        """The PyRunner that calls this sampler after the sample_every-th, 2·sample_every-th, ... step."""
        first = self.O.iter + self.every - 1
        # a PeriodicEngine with firstIterRun = 0 first fires at iteration 1 unless initRun is set
        return yade.wrapper.PyRunner(command=register_callable("sampler", self), iterPeriod=self.every,
                                     firstIterRun=first, initRun=first == 0, label="sampler")


def attach_sampler(yade, built: BuiltScene, sampler: Sampler) -> None:
    """Append the sampler's PyRunner at the end of the engine list (after NewtonIntegrator)."""
    engine = sampler.engine(yade)
    built.O.engines = list(built.O.engines) + [engine]
    built.engines["sampler"] = engine


def overlap_bound(O, utils, r_max: float) -> float:
    """An upper bound of every contact's overlap / smaller radius, from three C++ reductions.

    Disc pairs: YADE's ``maxOverlapRatio`` is max δ / h with h = 2 r_1 r_2 / (r_1 + r_2), the harmonic mean,
    and min(r_1, r_2) >= h / 2, so 2 max δ/h bounds δ / min(r_1, r_2). Walls: a disc of radius r at distance d
    of a wall overlaps it by r - d, so δ / r = 1 - d / r <= 1 - d_min / r_max, with d_min the distance of the
    nearest centre (``aabbExtrema`` of the centres) when all discs lie on one side of the wall; inf otherwise.
    ``r_max``: the largest disc radius, cm.
    """
    bound = 2.0 * utils.maxOverlapRatio()
    lo, hi = utils.aabbExtrema(0.0, True)
    for k, axis in enumerate(WALL_AXIS):
        w = O.bodies[k].state.pos[axis]
        gap = lo[axis] - w if w <= lo[axis] else w - hi[axis] if w >= hi[axis] else -math.inf
        bound = max(bound, 1.0 - gap / r_max)
    return bound if math.isfinite(bound) else math.inf


def max_overlap_ratio(O, radius: list) -> float:
    """Largest overlap / smaller radius over the real contacts (inf when not finite); ``radius`` per body id
    (cm, inf for the walls)."""
    worst = 0.0
    for i in O.interactions:
        worst = max(worst, i.geom.penetrationDepth / min(radius[i.id1], radius[i.id2]))
    return worst if math.isfinite(worst) else math.inf
