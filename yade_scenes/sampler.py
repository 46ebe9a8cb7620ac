"""Measurements of a running YADE scene, fed to the shared writer :class:`reference.outputs.Recorder`.

Sampling convention (the reference engine's): sample k is taken after k steps are complete, at t = k dt from
the start of the driven phase; positions and velocities are those after the step, ``wall_force`` is the force
computed during that step (``O.forces`` is reset only when the next step starts). Sample 0 uses the forces of
a step-0 evaluation at the initial state (:func:`yade_scenes.build.initial_evaluation`), not zeros.
Wall positions are the exact prescribed ones, :func:`reference.walls.positions` at t.

The :class:`Sampler` is a ``PyRunner`` placed after ``NewtonIntegrator`` with ``iterPeriod = sample_every`` and
``firstIterRun = sample_every - 1``: it runs at the end of the step during which O.iter = k - 1.
"""
from __future__ import annotations

import math
import time

import numpy as np

from reference import walls as ref_walls

from .build import FIRST_PARTICLE, BuiltScene, register_callable


class BlowUp(RuntimeError):
    """Non-finite particle positions or velocities."""


def wall_forces(O) -> np.ndarray:
    """Force of each wall (left, right, bottom) ON THE PARTICLES, shape (3, 2) dyn: minus O.forces.f(wall)."""
    out = np.empty((3, 2))
    for k in range(3):
        f = O.forces.f(k)
        out[k, 0], out[k, 1] = -f[0], -f[1]
    return out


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


class Sampler:
    """Records samples and snapshots into a Recorder; ``progress(k, total)`` is called at most every 0.5 s."""

    def __init__(self, built: BuiltScene, recorder, total_steps: int, progress=None):
        self.built, self.O, self.scene = built, built.O, built.scene
        self.recorder, self.total, self.progress = recorder, total_steps, progress
        run = self.scene["run"]
        self.dt, self.every, self.snap_every = run["dt"], run["sample_every"], run["snapshot_every"]
        self.states = [built.O.bodies[i].state for i in built.particle_ids]
        self.mass = np.asarray(built.mass, float)
        self.iter0 = built.O.iter
        self.last_progress = 0.0
        self.samples = 0
        self.seconds = 0.0                  # time spent in record(), s
        self.wall_deviation = np.zeros(3)   # max |YADE wall position - prescribed| per wall over the samples, cm

    def steps_done(self) -> int:
        """Steps completed in the driven phase when called from the end of a step (PyRunner after Newton)."""
        return self.O.iter - self.iter0 + 1

    def record(self, k: int) -> None:
        """Take sample k (after k steps) and, at the snapshot interval, a snapshot."""
        started = time.perf_counter()
        self.measure(k)
        self.seconds += time.perf_counter() - started

    def measure(self, k: int) -> None:
        pos, vel = positions_velocities(self.states)
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise BlowUp(f"non-finite positions or velocities at step {k}")
        t = k * self.dt
        ke = float(0.5 * np.sum(self.mass * np.einsum("ij,ij->i", vel, vel)))
        wall_pos = ref_walls.positions(self.scene, t)
        self.check_walls(wall_pos)
        self.recorder.sample(k, t, ref_walls.phase(self.scene, t), wall_pos, wall_forces(self.O),
                             particle_contacts(self.O), ke)
        if k % self.snap_every == 0:
            self.recorder.snapshot(k, pos, vel)
        self.samples += 1
        if self.progress is not None:
            now = time.perf_counter()
            if now - self.last_progress > 0.5 or k >= self.total:
                self.last_progress = now
                self.progress(k, self.total)

    def check_walls(self, wall_pos: np.ndarray) -> None:
        """Track the deviation of YADE's wall positions from the prescribed ones, wall_pos (3, 2) cm."""
        for k in range(3):
            p = self.O.bodies[k].state.pos
            dev = max(abs(p[0] - wall_pos[k, 0]), abs(p[1] - wall_pos[k, 1]))
            if dev > self.wall_deviation[k]:
                self.wall_deviation[k] = dev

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


def max_overlap_ratio(O) -> float:
    """Largest overlap / smaller radius over the real contacts (diagnostic; loops over all contacts)."""
    worst = 0.0
    for i in O.interactions:
        a = [O.bodies[j].shape.radius for j in (i.id1, i.id2) if j >= FIRST_PARTICLE]
        worst = max(worst, i.geom.penetrationDepth / min(a))
    return worst if math.isfinite(worst) else math.inf
