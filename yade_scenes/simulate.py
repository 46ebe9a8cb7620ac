"""One YADE run in this process: scene + packing + law -> run directory (via reference.outputs.Recorder).

Used by the worker process of the CLI (:mod:`.worker`) and by the yade-batch job script; YADE must already be
importable in module mode (:func:`yade_scenes.yadeimport.import_yade`) or under the yade launcher.
"""
from __future__ import annotations

import time

from reference.outputs import Recorder
from reference.packing import packing_info

from .build import build, first_step, initial_evaluation
from .sampler import Sampler, attach_sampler
from .yadeimport import yade_version

ENGINE = "yade"
INTEGRATOR = {"name": "leapfrog (NewtonIntegrator)", "damping": 0.0}


def run_meta(yade, built, seed, packing: dict, extra: dict | None = None) -> dict:
    """Engine-side fields of meta.json."""
    scene = built.scene
    meta = {"engine": ENGINE, "engine_version": yade_version(yade), "law": built.law, "options": scene["options"],
            "integrator": dict(INTEGRATOR), "scene": scene, "seed": seed, "steps": scene["run"]["steps"],
            "dt": scene["run"]["dt"], "packing": packing_info(packing), "threads": int(built.O.numThreads),
            "sampling": {"step0_wall_force": "0-step evaluation at the initial state",
                         "positions": "after the step", "wall_force": "computed during the step"}}
    if built.mapped is not None:
        meta["materials"] = built.mapped
    if built.law == "lee1993":
        meta["lee_hook"] = {"method": "per-step overrides of Law2_ScGeom_MindlinPhys_Mindlin (kno=kn, "
                                      "kso=ks/sqrt(d), betan for cn=gn*m_e, shearElastic from scalar ds) and "
                                      "post-law corrections (new contacts, literal attraction, gamma_s)"}
    if extra:
        meta.update(extra)
    return meta


def run_simulation(yade, scene: dict, packing: dict, law: str, out_dir, seed=None, progress=None,
                   extra_meta: dict | None = None) -> dict:
    """Build the scene, run ``scene['run']['steps']`` steps and write the run directory; returns the final meta.

    ``progress(done, total)`` is called from the sampler. Any exception marks the run failed and propagates.
    """
    built = build(yade, scene, packing, law)
    recorder = Recorder(out_dir, run_meta(yade, built, seed, packing, extra_meta), packing["radius"])
    recorder.start()
    try:
        total = scene["run"]["steps"]
        sampler = Sampler(built, recorder, total, progress)
        initial_evaluation(built)
        sampler.record(0)
        attach_sampler(yade, built, sampler)
        t0 = time.perf_counter()
        first_step(built)
        built.O.run(total - 1, True)
        stepping = time.perf_counter() - t0
        if built.O.iter != total:
            raise RuntimeError(f"YADE stopped at step {built.O.iter} of {total}")
        extra = {"stepping_s": stepping, "steps_per_s": total / max(stepping, 1e-12), "samples": sampler.samples,
                 "sampling_s": sampler.seconds}
        if built.hook is not None:
            extra["lee_corrections"] = built.hook.corrections
    except BaseException as err:
        recorder.fail(f"{type(err).__name__}: {err}")
        raise
    return recorder.finish(total, extra)
