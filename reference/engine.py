"""The reference engine: a scene, a starting configuration, a law and an integrator → a run directory.

Data flow: scene (resolved) + packing → :class:`ForceField` + integrator → samples and snapshots in a
:class:`reference.outputs.Recorder` → ``meta.json`` + ``series.npz``.
"""
from __future__ import annotations

import numpy as np

from . import walls
from .forces import ForceField
from .integrators import INTEGRATORS
from .outputs import Recorder

ENGINE = "reference"
MAX_OVERLAP_RATIO = 0.5  # an overlap beyond half the smaller radius means the run has blown up


class BlowUp(RuntimeError):
    """The state became non-finite or discs overlap beyond MAX_OVERLAP_RATIO."""


def engine_version() -> str:
    from .outputs import PROJECT_VERSION
    return f"reference {PROJECT_VERSION} (numpy {np.__version__})"


class Simulation:
    """One system advancing under a law and an integrator; t = 0 is the start of the driven phase."""

    def __init__(self, scene, radius, pos, vel, law="lee1993", integrator="gear5"):
        if integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator '{integrator}' (choose from {', '.join(INTEGRATORS)})")
        self.scene = scene
        self.field = ForceField(scene, radius, law)
        self.integrator = INTEGRATORS[integrator](self.field, np.asarray(pos, float), np.asarray(vel, float),
                                                  scene["gravity"])
        self.step_count = 0

    @property
    def t(self) -> float:
        return self.step_count * self.field.dt

    def advance(self, steps: int) -> None:
        for _ in range(steps):
            self.integrator.step(self.t)
            self.step_count += 1

    def kinetic_energy(self) -> float:
        v = self.integrator.vel
        return float(0.5 * np.sum(self.field.mass * (v[:, 0] ** 2 + v[:, 1] ** 2)))

    def check(self) -> None:
        """Raise :class:`BlowUp` on non-finite positions or an overlap beyond the bound."""
        latest = self.field.latest
        if not np.all(np.isfinite(self.integrator.pos)) or not np.all(np.isfinite(self.integrator.vel)):
            raise BlowUp(f"non-finite positions or velocities at step {self.step_count}")
        if latest is not None and latest.max_overlap_ratio > MAX_OVERLAP_RATIO:
            raise BlowUp(f"overlap of {latest.max_overlap_ratio:.2f} radii at step {self.step_count} "
                         f"(bound {MAX_OVERLAP_RATIO}); reduce run.dt or check the stiffnesses")

    def sample(self, recorder: Recorder) -> None:
        latest = self.field.latest
        recorder.sample(self.step_count, self.t, walls.phase(self.scene, self.t), self.integrator.pos,
                        walls.positions(self.scene, self.t), latest.wall_force, latest.n_contacts,
                        self.kinetic_energy())


def run(scene: dict, radius, pos, vel, out_dir, law="lee1993", integrator="gear5", seed=None,
        packing_info=None, progress=None) -> dict:
    """Run ``scene['run']['steps']`` driven steps and write the run directory; returns its meta.

    ``progress(done, total)`` is called after every chunk of steps when given.
    """
    run_cfg = scene["run"]
    sim = Simulation(scene, radius, pos, vel, law, integrator)
    meta = {"engine": ENGINE, "engine_version": engine_version(), "law": law, "options": scene["options"],
            "integrator": sim.integrator.metadata(), "scene": scene, "seed": seed, "steps": run_cfg["steps"],
            "dt": run_cfg["dt"], "packing": packing_info or {}}
    recorder = Recorder(out_dir, meta, radius)
    recorder.start()
    try:
        sim.field.evaluate(sim.integrator.pos, sim.integrator.vel, walls.positions(scene, 0.0),
                           walls.velocities(scene, 0.0))
        record(sim, recorder)
        total, every = run_cfg["steps"], run_cfg["sample_every"]
        while sim.step_count < total:
            sim.advance(min(every, total - sim.step_count))
            sim.check()
            record(sim, recorder)
            if progress:
                progress(sim.step_count, total)
    except BaseException as err:
        recorder.fail(f"{type(err).__name__}: {err}")
        raise
    return recorder.finish(sim.step_count, {"neighbour_builds": sim.field.neighbours.builds})


def record(sim: Simulation, recorder: Recorder) -> None:
    """Sample the series, and snapshot at the snapshot interval."""
    sim.sample(recorder)
    if sim.step_count % sim.scene["run"]["snapshot_every"] == 0:
        recorder.snapshot(sim.step_count, sim.integrator.pos, sim.integrator.vel)
