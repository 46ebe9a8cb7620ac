"""The reference engine: a scene, a starting configuration, a law and an integrator → a run directory.

Data flow: scene (resolved) + packing → :class:`ForceField` + integrator → samples and snapshots in a
:class:`reference.outputs.Recorder` → ``meta.json`` + ``series.npz``.
"""
from __future__ import annotations

import os
from pathlib import Path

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


CHECKPOINT = "checkpoint.npz"


def run(scene: dict, radius, pos, vel, out_dir, law="lee1993", integrator="gear5", seed=None,
        packing_info=None, progress=None, resume: bool = False) -> dict:
    """Run ``scene['run']['steps']`` driven steps and write the run directory; returns its meta.

    Every ``run.checkpoint_every`` steps the whole state (integrator, contact histories, series so far) is
    written atomically to ``checkpoint.npz``; with ``resume`` the run continues from it and the series are
    bit-identical to an uninterrupted run. ``progress(done, total)`` is called after every sample.
    """
    run_cfg = scene["run"]
    sim = Simulation(scene, radius, pos, vel, law, integrator)
    meta = {"engine": ENGINE, "engine_version": engine_version(), "law": law, "options": scene["options"],
            "integrator": sim.integrator.metadata(), "scene": scene, "seed": seed, "steps": run_cfg["steps"],
            "dt": run_cfg["dt"], "packing": packing_info or {}}
    recorder = Recorder(out_dir, meta, radius)
    checkpoint = Path(out_dir) / CHECKPOINT
    if resume and checkpoint.exists():
        restore_checkpoint(sim, recorder, checkpoint)
        recorder.start(resumed_from=sim.step_count)
    else:
        recorder.start()
    try:
        if sim.step_count == 0:
            sim.field.evaluate(sim.integrator.pos, sim.integrator.vel, walls.positions(scene, 0.0),
                               walls.velocities(scene, 0.0))
            record(sim, recorder)
        total, every = run_cfg["steps"], run_cfg["sample_every"]
        while sim.step_count < total:
            sim.advance(min(every, total - sim.step_count))
            sim.check()
            record(sim, recorder)
            if sim.step_count % run_cfg["checkpoint_every"] == 0 and sim.step_count < total:
                save_checkpoint(sim, recorder, checkpoint)
            if progress:
                progress(sim.step_count, total)
    except BaseException as err:
        recorder.fail(f"{type(err).__name__}: {err}")
        raise
    meta = recorder.finish(sim.step_count, {"neighbour_builds": sim.field.neighbours.builds})
    checkpoint.unlink(missing_ok=True)
    return meta


def save_checkpoint(sim: Simulation, recorder: Recorder, path: Path) -> None:
    """Write the full state atomically (a kill during the write leaves the previous checkpoint)."""
    state = {**{f"int_{k}": v for k, v in sim.integrator.state().items()},
             **{f"ff_{k}": v for k, v in sim.field.state().items()}, **recorder.state(),
             "step_count": np.array(sim.step_count)}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **state)
    os.replace(tmp, path)


def restore_checkpoint(sim: Simulation, recorder: Recorder, path: Path) -> None:
    with np.load(path) as data:
        state = {k: data[k] for k in data.files}
    sim.integrator.restore({k[4:]: v for k, v in state.items() if k.startswith("int_")})
    sim.field.restore({k[3:]: v for k, v in state.items() if k.startswith("ff_")})
    recorder.restore(state)
    sim.step_count = int(state["step_count"])


def record(sim: Simulation, recorder: Recorder) -> None:
    """Sample the series, and snapshot at the snapshot interval."""
    sim.sample(recorder)
    if sim.step_count % sim.scene["run"]["snapshot_every"] == 0:
        recorder.snapshot(sim.step_count, sim.integrator.pos, sim.integrator.vel)
