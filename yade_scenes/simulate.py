"""One YADE run in this process: scene + packing + law -> run directory (via reference.outputs.Recorder).

Used by the worker process of the CLI (:mod:`.worker`) and by the yade-batch job script; YADE must already be
importable in module mode (:func:`yade_scenes.yadeimport.import_yade`) or under the yade launcher.
"""
from __future__ import annotations

import time
from pathlib import Path

from reference.forces import BlowUp  # the one blow-up error of both engines
from reference.outputs import Recorder
from reference.packing import packing_info

from . import checkpoint
from .build import VERLET_FRACTION, build, first_step, initial_evaluation, register_callable
from .sampler import Sampler, attach_sampler
from .yadeimport import yade_version

ENGINE = "yade"
INTEGRATOR = {"name": "leapfrog (NewtonIntegrator)", "damping": 0.0}


def scene_meta(scene: dict, law: str, seed, packing: dict, mapped: dict | None) -> dict:
    """The fields of meta.json that the scene, law, seed, packing and material mapping fix (no YADE needed)."""
    meta = {"engine": ENGINE, "law": law, "options": scene["options"], "integrator": dict(INTEGRATOR),
            "scene": scene, "seed": seed, "steps": scene["run"]["steps"], "dt": scene["run"]["dt"],
            "packing": packing_info(packing),
            "sampling": {"step0_wall_force": "0-step evaluation at the initial state",
                         "positions": "after the step", "wall_force": "computed during the step"}}
    meta["collider"] = {"verlet_fraction_of_min_radius": VERLET_FRACTION,
                        "verlet_dist_cm": VERLET_FRACTION * float(min(packing["radius"]))}
    if mapped is not None:
        meta["materials"] = mapped
    if law == "lee1993":
        meta["lee_hook"] = {"method": "Eq. (1) of every contact in NumPy after InteractionLoop, added per body "
                                      "with O.forces.addF; Law2_ScGeom_MindlinPhys_Mindlin's own force is zero "
                                      "(kno = kso = 0 from the placeholder E, beta = 0)"}
    return meta


def run_meta(yade, built, seed, packing: dict, extra: dict | None = None) -> dict:
    """Engine-side fields of meta.json."""
    meta = {**scene_meta(built.scene, built.law, seed, packing, built.mapped), "engine_version": yade_version(yade),
            "threads": int(built.O.numThreads)}
    if extra:
        meta.update(extra)
    return meta


def run_simulation(yade, scene: dict, packing: dict, law: str, out_dir, seed=None, progress=None,
                   extra_meta: dict | None = None, resume: bool = False) -> dict:
    """Build the scene, run ``scene['run']['steps']`` steps and write the run directory; returns the final meta.

    Every ``run.checkpoint_every`` steps the run is checkpointed to ``out_dir/checkpoint.npz``
    (:mod:`.checkpoint`); with ``resume`` it continues from that file when there is one (else from the start),
    bit-identically. ``progress(done, total)`` is called from the sampler. A failed check at a sample (see
    :class:`.sampler.Sampler`) marks the run failed, keeps the last checkpoint and raises :class:`BlowUp`; any
    other exception marks the run failed and propagates.
    """
    out_dir = Path(out_dir)
    path = out_dir / checkpoint.CHECKPOINT
    built = build(yade, scene, packing, law)
    recorder = Recorder(out_dir, run_meta(yade, built, seed, packing, extra_meta), packing["radius"])
    total = scene["run"]["steps"]
    sampler = Sampler(built, recorder, total, progress)
    state = None
    if resume and path.exists():
        checkpoint.remove_stale(out_dir)
        state = checkpoint.read(path)
        register_callable("sampler", sampler)       # the reloaded engine list holds the sampler's PyRunner
        checkpoint.restore(built, sampler, state, path)
    recorder.start(resumed_from=int(state["step"]) if state is not None else None)
    try:
        stepping = drive(yade, built, sampler, state, path)
        if sampler.failure is not None:
            raise BlowUp(sampler.failure)
        if built.O.iter != total:
            raise RuntimeError(f"YADE stopped at step {built.O.iter} of {total}")
        extra = {"stepping_s": stepping, "steps_per_s": total / max(stepping, 1e-12), "samples": sampler.samples,
                 "sampling_s": sampler.seconds, "max_overlap_bound": sampler.max_overlap_bound}
    except BaseException as err:
        if path.exists():
            recorder.meta["checkpoint_step"] = int(checkpoint.read(path)["step"])
        recorder.fail(f"{type(err).__name__}: {err}")
        raise
    meta = recorder.finish(total, extra)
    path.unlink(missing_ok=True)
    return meta


def drive(yade, built, sampler, state: dict | None, path: Path) -> float:
    """Step to ``run.steps`` in chunks that end at the multiples of ``run.checkpoint_every``, checkpointing
    between chunks; a fresh run (``state`` None) starts with the step-0 evaluation. Returns the stepping time (s),
    summed over the run's lives."""
    O, cfg = built.O, built.scene["run"]
    total, every = cfg["steps"], cfg["checkpoint_every"]
    stepping = 0.0 if state is None else float(state["stepping_s"])
    t0 = time.perf_counter()
    if state is None:
        initial_evaluation(built)
        sampler.record(0)
        attach_sampler(yade, built, sampler)
        first_step(built)
    resumed_at = None if state is None else O.iter      # its checkpoint exists: do not reload twice
    while O.iter < total and sampler.failure is None:
        if O.iter % every == 0 and O.iter != resumed_at:
            stepping += time.perf_counter() - t0
            checkpoint.take(built, sampler, stepping, path)
            t0 = time.perf_counter()
        O.run(min(total, (O.iter // every + 1) * every) - O.iter, True)
    return stepping + time.perf_counter() - t0
