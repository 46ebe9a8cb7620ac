"""The reference engine: a scene, a starting configuration, a law and an integrator → a run directory.

Data flow: scene (resolved) + packing → :class:`ForceField` + integrator → samples and snapshots in a
:class:`reference.outputs.Recorder` → ``meta.json`` + ``series.npz``.

State of a :class:`Simulation`, all explicit: the integrator's (positions, velocities, derivatives), the
contact histories of the last accepted step (``histories``), and the evaluation of that step (``evaluation``,
read by the blow-up check and the samples). Each step passes ``histories`` to the integrator, which returns its
evaluation; the Simulation keeps both.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import energy, walls
from .forces import BatchMismatch, BlowUp, ForceField
from .integrators import INTEGRATORS
from .outputs import Recorder, write_npz_atomic

ENGINE = "reference"
RUN_SHARED = ("steps", "sample_every", "snapshot_every", "checkpoint_every")  # run.* a batch's members share
# An overlap beyond 0.9 of the smaller radius means the run has blown up (a disc is about to pass through a
# wall or another disc). Deep but stable overlaps occur: up to 0.6 radii with the native Hertz–Mindlin mapping
# at v_s >= 2, μ_pw = 5, where the sidewalls drag discs into the bottom corners (YADE shows the same).
MAX_OVERLAP_RATIO = 0.9


def engine_version() -> str:
    from .outputs import PROJECT_VERSION
    return f"reference {PROJECT_VERSION} (numpy {np.__version__})"


class Simulation:
    """B ≥ 1 independent systems advancing together under one law and one integrator.

    ``scenes`` is one resolved scene or a list of B; ``system`` (N,) gives each disc's system (all 0 by
    default). t = 0 is the start of the driven phase. ``ledger``: keep the energy ledger
    (:mod:`reference.energy`; lee1993 only), ``self.ledger`` (None without one). ``wall_motion``: a
    :class:`reference.walls.WallMotion` (or one with its methods) to move the walls instead of the scenes' own
    (a diagnostic's drive that the scene schema cannot express); None: the scenes'.
    """

    def __init__(self, scenes, radius, pos, vel, law="lee1993", integrator="gear5", system=None, ledger=False,
                 wall_motion=None):
        if integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator '{integrator}' (choose from {', '.join(INTEGRATORS)})")
        self.field = ForceField(scenes, radius, law, system, ledger)
        if wall_motion is not None:
            self.field.wall_motion = wall_motion
        self.scene, self.scenes = self.field.scene, self.field.scenes
        pos, vel = np.asarray(pos, float), np.asarray(vel, float)
        self.histories = self.field.no_histories()
        self.evaluation = self.evaluate_at(pos, vel, 0.0)
        self.integrator = INTEGRATORS[integrator](self.field, pos, vel, self.scene["gravity"], self.evaluation.force)
        self.ledger = energy.Ledger(self.field.n_systems, self.field.dt) if ledger else None
        if ledger:
            self.ledger.start(self.evaluation.sums, self.evaluation.wall_vel)
        self.step_count = 0
        self.max_overlap_ratio = np.zeros(self.field.n_systems)  # per system: largest overlap / smaller radius
        # seen at the samples

    @property
    def t(self) -> float:
        return self.step_count * self.field.dt

    def evaluate_at(self, pos: np.ndarray, vel: np.ndarray, t: float):
        """The forces of a state (pos, vel (N, 2)) at time t with the accepted histories, which it leaves as
        they are (not a step)."""
        return self.field.evaluate(pos, vel, self.field.wall_positions(t), self.field.wall_velocities(t),
                                   self.histories)

    def advance(self, steps: int) -> None:
        snapshot_every = self.scene["run"]["snapshot_every"]
        for _ in range(steps):
            self.field.set_step(self.step_count)
            # the evaluation of a step that ends at a snapshot keeps its contacts (Recorder.snapshot's)
            self.field.keep_once = (self.step_count + 1) % snapshot_every == 0
            self.evaluation = self.integrator.step(self.t, self.histories)
            self.histories = self.evaluation.histories
            if self.ledger is not None:
                self.ledger.add(self.evaluation.sums, self.evaluation.wall_vel)
            self.step_count += 1

    def restore_ledger(self, state: dict | None) -> None:
        """Continue the energy ledger of a checkpoint (:meth:`reference.energy.Ledger.state`); None: the
        checkpoint kept none, and the run goes on without one (its series so far have no ledger)."""
        self.field.ledger = state is not None
        self.ledger = None if state is None else energy.Ledger(self.field.n_systems, self.field.dt)
        if state is not None:
            self.ledger.restore(state)

    def kinetic_energy(self) -> np.ndarray:
        """Kinetic energy of each system, (B,), erg."""
        v = self.integrator.vel
        e = 0.5 * self.field.mass * (v[:, 0] ** 2 + v[:, 1] ** 2)
        return np.bincount(self.field.system, e, self.field.n_systems)

    def energy_terms(self) -> list[dict]:
        """The ledger's terms of each system now (see :mod:`reference.energy`), one dict of the
        :data:`reference.outputs.LEDGER_KEYS` per system, erg: state terms (floats) and cumulative ones
        (``wall_work`` (3,), ``tangential_work`` (2,): below the cap, at the cap)."""
        f, total = self.field, self.ledger.total
        potential = energy.potential_energy(f.mass, self.integrator.pos[:, 1], self.scene["gravity"], f.system,
                                            f.n_systems)
        stored = self.evaluation.stored_energy
        return [{"potential_energy": float(potential[b]), "normal_elastic_energy": float(stored[b, 0]),
                 "tangential_elastic_energy": float(stored[b, 1]), "damping_dissipation": float(total[b, 0]),
                 "tangential_work": total[b, 1:3].copy(), "wall_work": total[b, 3:6].copy()}
                for b in range(f.n_systems)]

    def check(self) -> None:
        """Raise :class:`BlowUp`, naming the systems, on non-finite positions or an overlap beyond the bound."""
        wild = ~(np.isfinite(self.integrator.pos).all(axis=1) & np.isfinite(self.integrator.vel).all(axis=1))
        if wild.any():
            raise BlowUp(f"non-finite positions or velocities at step {self.step_count}",
                         np.unique(self.field.system[wild]))
        ratio = self.evaluation.max_overlap_ratio
        if ratio.max() > MAX_OVERLAP_RATIO:
            raise BlowUp(f"overlap of {ratio.max():.2f} radii at step {self.step_count} "
                         f"(bound {MAX_OVERLAP_RATIO}); reduce run.dt or check the stiffnesses",
                         np.flatnonzero(ratio > MAX_OVERLAP_RATIO))

    def sample(self, recorders: list[Recorder], slices: list[slice]) -> None:
        """One sample of every system into its recorder; ``slices`` select each system's discs."""
        ev, t = self.evaluation, self.t
        wall_pos, kinetic = self.field.wall_positions(t), self.kinetic_energy()
        ledger = self.energy_terms() if self.ledger is not None else [None] * len(recorders)
        for b, (recorder, part) in enumerate(zip(recorders, slices)):
            recorder.sample(self.step_count, t, walls.phase(self.scenes[b], t), wall_pos[b], ev.wall_force[b],
                            int(ev.n_contacts[b]), float(kinetic[b]),
                            self.field.schedules.value(b, max(self.step_count - 1, 0)),  # that of the forces
                            ledger[b])

    def snapshot(self, recorders: list[Recorder], slices: list[slice]) -> None:
        """Positions and velocities now, and the contacts of the evaluation that gave this step's sample (its
        forces and geometry: at the predicted state for gear5, at x_n before the update for leapfrog), which
        it kept (:attr:`ForceField.keep_once`, set by :meth:`advance` and :func:`drive`)."""
        for recorder, part in zip(recorders, slices):
            recorder.snapshot(self.step_count, self.integrator.pos[part], self.integrator.vel[part],
                              self.evaluation.snapshot_contacts(part))


CHECKPOINT = "checkpoint.npz"


@dataclass
class Member:
    """One system of a (batched) run: its scene, starting state (radius (n,), pos and vel (n, 2)), output."""

    scene: dict
    radius: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    out_dir: Path
    seed: int | None = None
    packing_info: dict | None = None


def run(scene: dict, radius, pos, vel, out_dir, law="lee1993", integrator="gear5", seed=None,
        packing_info=None, progress=None, resume: bool = False, ledger: bool = False) -> dict:
    """Run ``scene['run']['steps']`` driven steps of one system and write its run directory; returns its meta.

    Every ``run.checkpoint_every`` steps the whole state (integrator, contact histories, series so far) is
    written atomically to ``checkpoint.npz`` in the run directory; with ``resume`` the run continues from it
    and the series are bit-identical to an uninterrupted run. ``progress(done, total)`` is called per sample;
    ``ledger`` as for :func:`run_batch`.
    """
    member = Member(scene, radius, pos, vel, Path(out_dir), seed, packing_info)
    return run_batch([member], law, integrator, progress, Path(out_dir) / CHECKPOINT, resume, ledger)[0]


class MembersFailed(BlowUp):
    """Some members of a batch blew up; the others finished. ``metas``: every member's final meta, in order."""

    def __init__(self, message: str, metas: list[dict]):
        super().__init__(message)
        self.metas = metas


def run_batch(members: list[Member], law="lee1993", integrator="gear5", progress=None, checkpoint=None,
              resume=False, ledger: bool = False) -> list[dict]:
    """Advance B systems together in one vectorised step and write one complete run directory each.

    Each system's series equal those of running it alone, bit for bit (the arithmetic per contact is the
    same, and each disc's forces are summed in the same order). All members share dt, the law options,
    gravity and the number of steps. ``checkpoint``: path of the joint checkpoint file (None: checkpoints are
    kept in memory only). A member that blows up fails alone: it is marked failed with the reason, its part
    of the last checkpoint is written to its own run directory (``checkpoint.npz``, for ``--resume``), and the
    others continue from that checkpoint (or from their start) without it. Returns the metas; raises
    :class:`MembersFailed` at the end when any member failed. ``ledger``: record the energy ledger
    (:mod:`reference.energy`, lee1993 only) in the series; off unless asked, since it costs about a quarter of
    a step (measured on asym-shear, 150 discs alone or 8 x 150 batched, and vibrated-bottom, 800 discs). A
    resumed run keeps the ledger of its checkpoint.
    """
    for key in RUN_SHARED:
        if len({m.scene["run"][key] for m in members}) > 1:
            raise BatchMismatch(f"members of one batch must share run.{key}")
    counts = np.array([len(m.radius) for m in members])
    last, resumed = {"state": None}, False  # the last checkpoint state, updated by drive()
    if resume and checkpoint is not None and Path(checkpoint).exists() and checkpoint_fits(checkpoint, counts):
        last["state"], resumed = load_checkpoint(checkpoint), True
    active, metas, failures = list(range(len(members))), [None] * len(members), []
    while active:
        sim, recorders, slices = assemble([members[k] for k in active], law, integrator, len(members), ledger)
        if last["state"] is not None:
            restore_checkpoint(sim, recorders, last["state"])
            for r in recorders:
                r.meta["energy_ledger"] = sim.ledger is not None
        for r in recorders:
            if failures:
                r.meta["continued_without_failed_members_from_step"] = sim.step_count
            r.start(resumed_from=sim.step_count if resumed else None)
        try:
            drive(sim, recorders, slices, progress, checkpoint, last)
        except BlowUp as err:
            lost = range(len(active)) if err.systems is None else err.systems
            for b in lost:
                failures.append(fail_member(members[active[b]], recorders[b], err, last["state"], b))
                metas[active[b]] = recorders[b].meta
            keep = [b for b in range(len(active)) if b not in lost]
            last["state"] = None if last["state"] is None else select_members(last["state"], keep)
            active = [active[b] for b in keep]
            continue
        except BaseException as err:
            reason = ("interrupted (Ctrl-C); resumable from its last checkpoint" if isinstance(err, KeyboardInterrupt)
                      else f"{type(err).__name__}: {err}")
            for r in recorders:
                r.fail(reason)
            raise
        for k, r, b in zip(active, recorders, range(len(active))):
            extra = {"neighbour_builds": sim.field.neighbours.builds,
                     "max_overlap_ratio": float(sim.max_overlap_ratio[b])}
            metas[k] = r.finish(sim.step_count, extra)
        break
    kept = {str(Path(m.out_dir) / CHECKPOINT) for m, meta in zip(members, metas) if meta["status"] == "failed"}
    if checkpoint is not None and str(checkpoint) not in kept:
        Path(checkpoint).unlink(missing_ok=True)
    if failures:
        raise MembersFailed(f"{len(failures)} of {len(members)} members failed: " + "; ".join(failures), metas)
    return metas


def assemble(members: list[Member], law: str, integrator: str, batch_size: int, ledger: bool = False):
    """The Simulation of these members (their starting states), a Recorder each and the slice of each's discs."""
    counts = np.array([len(m.radius) for m in members])
    starts = np.concatenate(([0], np.cumsum(counts)))
    slices = [slice(a, b) for a, b in zip(starts[:-1], starts[1:])]
    sim = Simulation([m.scene for m in members], np.concatenate([m.radius for m in members]),
                     np.concatenate([m.pos for m in members]), np.concatenate([m.vel for m in members]),
                     law, integrator, np.repeat(np.arange(len(members)), counts), ledger)
    recorders = [Recorder(m.out_dir, member_meta(m, sim, law, batch_size), m.radius) for m in members]
    return sim, recorders, slices


def fail_member(member: Member, recorder: Recorder, err: BlowUp, state: dict | None, b: int) -> str:
    """Mark one member failed and keep its part of the last checkpoint in its run directory; one line why."""
    reason = f"{type(err).__name__}: {err}"
    if state is not None:
        write_checkpoint(select_members(state, [b]), Path(member.out_dir) / CHECKPOINT)
        recorder.meta["checkpoint_step"] = int(state["step_count"])
    recorder.fail(reason)
    return f"{member.out_dir}: {err}"


def member_meta(member: Member, sim: Simulation, law: str, batch_size: int) -> dict:
    scene = member.scene
    return {"engine": ENGINE, "engine_version": engine_version(), "law": law, "options": scene["options"],
            "integrator": sim.integrator.metadata(), "scene": scene, "seed": member.seed,
            "steps": scene["run"]["steps"], "dt": scene["run"]["dt"], "packing": member.packing_info or {},
            "batch_size": batch_size, "energy_ledger": sim.ledger is not None}


def drive(sim, recorders, slices, progress, checkpoint, last: dict) -> None:
    """The sampling loop: advance, check for blow-up, sample, snapshot and checkpoint.

    Checkpoints are taken every ``run.checkpoint_every`` steps (at the next sample) into ``last['state']``
    (so that it survives a blow-up raised here) and written when ``checkpoint`` is a path.
    """
    cfg = sim.scene["run"]
    total, every = cfg["steps"], cfg["sample_every"]
    if sim.step_count == 0:  # sample 0: the forces of the integrator's own starting state
        sim.field.keep_once = True  # snapshot 0's contacts
        sim.evaluation = sim.evaluate_at(sim.integrator.pos, sim.integrator.vel, 0.0)
        record(sim, recorders, slices)
    last_checkpoint = sim.step_count
    while sim.step_count < total:
        sim.advance(min(every, total - sim.step_count))
        sim.check()
        sim.max_overlap_ratio = np.maximum(sim.max_overlap_ratio, sim.evaluation.max_overlap_ratio)
        record(sim, recorders, slices)
        if sim.step_count - last_checkpoint >= cfg["checkpoint_every"] and sim.step_count < total:
            last["state"] = checkpoint_state(sim, recorders)
            if checkpoint is not None:
                write_checkpoint(last["state"], Path(checkpoint))
            last_checkpoint = sim.step_count
        if progress:
            progress(sim.step_count, total)


def checkpoint_state(sim: Simulation, recorders: list[Recorder]) -> dict:
    """The full state as a flat dict of arrays: integrator (int_*), contacts (ff_*), energy ledger (led_*, (B, 9)
    each), series of member b (m{b}_*)."""
    ledger = {} if sim.ledger is None else sim.ledger.state()
    return {**{f"int_{k}": v.copy() for k, v in sim.integrator.state().items()},
            **{f"led_{k}": v for k, v in ledger.items()},
            **{f"ff_{k}": np.array(v, copy=True) for k, v in sim.field.state(sim.histories).items()},
            **{f"m{b}_{k}": v for b, r in enumerate(recorders) for k, v in r.state().items()},
            "step_count": np.array(sim.step_count), "max_overlap_ratio": sim.max_overlap_ratio.copy(),
            "member_counts": np.bincount(sim.field.system, minlength=sim.field.n_systems)}


def select_members(state: dict, keep: list[int]) -> dict:
    """A checkpoint state restricted to members ``keep`` (indices in the batch), renumbered 0, 1, ..."""
    counts = state["member_counts"]
    member = np.repeat(np.arange(len(counts)), counts)
    discs = np.isin(member, keep)
    out = {f"int_{k[4:]}": v[..., discs, :] for k, v in state.items() if k.startswith("int_")}  # discs: axis -2
    ff = ForceField.select_state({k[3:]: v for k, v in state.items() if k.startswith("ff_")}, discs)
    out.update({f"ff_{k}": v for k, v in ff.items()})
    out.update({k: v[keep] for k, v in state.items() if k.startswith("led_")})
    for new, b in enumerate(keep):
        prefix = f"m{b}_"
        out.update({f"m{new}_{k[len(prefix):]}": v for k, v in state.items() if k.startswith(prefix)})
    out.update(step_count=state["step_count"], max_overlap_ratio=state["max_overlap_ratio"][keep],
               member_counts=counts[keep])
    return out


def write_checkpoint(state: dict, path: Path) -> None:
    """Write a checkpoint state atomically (a kill during the write leaves the previous checkpoint)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_npz_atomic(path, state)


def checkpoint_fits(path: Path, counts: np.ndarray) -> bool:
    """True when a checkpoint holds exactly these members (their disc counts, in order)."""
    with np.load(path) as data:
        return "member_counts" in data.files and np.array_equal(data["member_counts"], counts)


def load_checkpoint(path: Path) -> dict:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def restore_checkpoint(sim: Simulation, recorders: list[Recorder], state: dict) -> None:
    sim.integrator.restore({k[4:]: v for k, v in state.items() if k.startswith("int_")})
    sim.histories = sim.field.restore({k[3:]: v for k, v in state.items() if k.startswith("ff_")})
    sim.restore_ledger({k[4:]: v for k, v in state.items() if k.startswith("led_")} or None)
    for b, r in enumerate(recorders):
        prefix = f"m{b}_"
        r.restore({k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)})
    sim.step_count = int(state["step_count"])
    if "max_overlap_ratio" in state:
        sim.max_overlap_ratio = state["max_overlap_ratio"].copy()


def record(sim: Simulation, recorders: list[Recorder], slices: list[slice]) -> None:
    """Sample the series, and snapshot at the snapshot interval."""
    sim.sample(recorders, slices)
    if sim.step_count % sim.scene["run"]["snapshot_every"] == 0:
        sim.snapshot(recorders, slices)
