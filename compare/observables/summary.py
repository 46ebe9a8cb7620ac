"""One run's observables over its analysis window, with the window in every unit and the diagnostics.

The analysis window of a run is [observables.transient_steps, + observables.window_steps] (to the end of the
run when window_steps = 0); the schema derives both from their cm-of-travel or cycle forms. Every time average
of this module is over that window and reports it in steps, seconds and cm of wall travel or cycles
(:func:`reference.scenes.drive.describe_steps`).

:func:`heap_estimate` is *the* ⟨θ⟩ of a run (the one used by comparisons, sweeps and studies): for a scene with
``observables.stroboscopic`` the mean over the cycles of the window of θ at the strobe phase, otherwise the
time average of θ over the snapshots of the window, both with the scene's surface estimator and a blocked
standard error. :func:`vibration_cycles` is *the* cycle summary of a vibrated run (likewise): c(φ), f_s(φ) and
the numbers behind the paper's vibration claims over the complete cycles of the window. :func:`summarize` adds
the other estimator, the drift of θ, the wall columns' carried and jam fractions, the stroboscopic surface, the
mean coordination, kinetic energy and wall forces, for vibrated scenes the cycle summaries of c(φ) and
f_s(φ), and for a run with an energy ledger each term's change over the window (:mod:`.energy`). Everything
:func:`summarize` returns is JSON-ready (floats, lists, dicts).
"""
from __future__ import annotations

import numpy as np

from reference.scenes.drive import describe_steps, drive_frequency, window_text

from . import diagnostics, energy, heap, phase, stats
from .windows import analysis_window, first_cycle, series_until

WALL_COMPONENTS = (("F_left_x", 0, 0), ("F_left_y", 0, 1), ("F_right_x", 1, 0), ("F_right_y", 1, 1),
                   ("F_bottom_y", 2, 1))


def estimate_dict(e: stats.Estimate, scene: dict) -> dict:
    """An Estimate as JSON: mean, se, n, reliable and its window (in steps, seconds and travel/cycles)."""
    out = {"mean": e.mean, "se": e.se, "n": e.n, "reliable": e.reliable}
    if e.window is not None:
        w = describe_steps(scene, *e.window)
        out.update(window_steps=w["steps"], window_s=w["seconds"])
        if "travel_cm" in w:
            out["window_travel_cm"] = w["travel_cm"]
        if "cycles" in w:
            out["window_cycles"] = w["cycles"]
    return out


def heap_estimate(series: dict, scene: dict, estimator: str | None = None,
                  stroboscopic: bool | None = None) -> stats.Estimate:
    """⟨θ⟩ in degrees of one run over its analysis window (see the module docstring); window in steps.

    estimator, stroboscopic: the scene's ``observables.surface`` and ``observables.stroboscopic`` unless given.
    """
    first, last = analysis_window(scene, int(series["step"][-1]))
    if scene["observables"]["stroboscopic"] if stroboscopic is None else stroboscopic:
        s = heap.stroboscopic(series, scene, first, last, estimator or scene["observables"]["surface"])
        idx = heap.strobe_snapshots(series, scene, first, last)
        se, n_blocks, reliable = stats.blocked_se(s.theta, min_blocks=4)
        steps = series["snap_step"][idx]
        return stats.Estimate(float(np.mean(s.theta)), se, n_blocks, (int(steps[0]), int(steps[-1])), reliable)
    steps, theta = heap.theta_series(series, scene, estimator)
    return stats.time_average(steps, theta, first, last)


def heap_summary(series: dict, scene: dict, estimator: str, stroboscopic: bool) -> dict:
    """⟨θ⟩ with one estimator, its window and the drift of θ over the window (degrees per second)."""
    first, last = analysis_window(scene, int(series["step"][-1]))
    est = heap_estimate(series, scene, estimator, stroboscopic)
    if stroboscopic:
        idx = heap.strobe_snapshots(series, scene, first, last)
        s = heap.stroboscopic(series, scene, first, last, estimator)
        t, theta = series["snap_step"][idx] * scene["run"]["dt"], s.theta
    else:
        steps, theta = heap.theta_series(series, scene, estimator)
        inside = (steps >= first) & (steps <= last)
        t, theta = steps[inside] * scene["run"]["dt"], theta[inside]
    d = diagnostics.drift(t, theta)
    out = {"estimator": estimator, "stroboscopic": stroboscopic, **estimate_dict(est, scene),
           "drift_deg_per_s": d.slope, "drift_se": d.se, "drift_significant": d.significant,
           "state": "drifting" if d.significant else "no significant drift" if d.n_blocks else
           "window too short to tell (8 blocks of 10 τ needed)"}
    return out


def strobe_summary(series: dict, scene: dict) -> dict:
    """The stroboscopic material surface over the window: θ per cycle, their mean ± se, θ of the mean profile,
    and the centre-minus-wall height (cm)."""
    first, last = analysis_window(scene, int(series["step"][-1]))
    s = heap.stroboscopic(series, scene, first, last, "material")
    theta_se, n, ok = stats.blocked_se(s.theta, min_blocks=4)
    height_se, _, _ = stats.blocked_se(s.height, min_blocks=4)
    return {"phase": scene["observables"]["strobe_phase"], "n_cycles": len(s.cycles),
            "cycles": [int(c) for c in s.cycles], "theta_per_cycle": [float(v) for v in s.theta],
            "mean": float(np.mean(s.theta)), "se": theta_se, "n_blocks": n, "reliable": ok,
            "theta_of_mean_profile": s.theta_of_mean,
            "centre_minus_wall_cm": float(np.mean(s.height)), "centre_minus_wall_se": height_se,
            "height_per_cycle_cm": [float(v) for v in s.height]}


def time_means(series: dict, scene: dict) -> dict[str, stats.Estimate]:
    """Time averages over the scene's analysis window: ``coordination`` (contacts/particle),
    ``kinetic_energy_per_disc`` (erg) and each wall force component of :data:`WALL_COMPONENTS` (dyn)."""
    first, last = analysis_window(scene, int(series["step"][-1]))
    steps, n = series["step"], len(series["radius"])
    out = {"coordination": stats.time_average(steps, series["coordination"], first, last),
           "kinetic_energy_per_disc": stats.time_average(steps, series["kinetic_energy"] / n, first, last)}
    for name, w, c in WALL_COMPONENTS:
        out[name] = stats.time_average(steps, series["wall_force"][:, w, c], first, last)
    return out


def series_means(series: dict, scene: dict, weight: float) -> dict:
    """:func:`time_means` as plain dicts with their windows in every unit, and the total weight (dyn)."""
    result = {k: estimate_dict(e, scene) for k, e in time_means(series, scene).items()}
    result["weight_dyn"] = weight
    return result


def analysis_cycles(series: dict, scene: dict) -> tuple[float, int, dict]:
    """(drive frequency f in Hz, index floor(f t) of the first complete cycle of the analysis window, the series
    cut at the window's end): every phase average of a vibrated run is over the complete cycles from that one on
    to the end of the window (:func:`compare.observables.windows.series_until`)."""
    first, last = analysis_window(scene, int(series["step"][-1]))
    return drive_frequency(scene), first_cycle(scene, first), series_until(series, last)


def vibration_cycles(series: dict, scene: dict) -> dict:
    """*The* cycle summaries of one vibrated run: :func:`compare.observables.phase.vibration_summary` over the
    cycles of :func:`analysis_cycles` (c_down − c_up, fs_net, fs_cos, ... as Estimates over cycles, and the
    profiles c_profile, fs_profile they rest on). Raises ValueError when no complete cycle is left."""
    f, first, window = analysis_cycles(series, scene)
    return phase.vibration_summary(window, f, n_last=None, first=first)


def vibration_cycle_summary(series: dict, scene: dict) -> dict:
    """c_down − c_up, the net f_s and its cosine coefficient over the complete cycles of the window, as JSON."""
    summary = vibration_cycles(series, scene)
    return {k: {"mean": summary[k].mean, "se": summary[k].se, "n": summary[k].n}
            for k in ("c_down_minus_up", "fs_net", "fs_cos")}


def summarize(meta: dict, series: dict, weight: float) -> dict:
    """Everything a user reads of one run (see the module docstring); weight: Σ m g of the discs in dyn."""
    scene = meta["scene"]
    first, last = analysis_window(scene, int(series["step"][-1]))
    obs = scene["observables"]
    other = "material" if obs["surface"] == "highest" else "highest"
    out = {"run": {**{k: meta.get(k) for k in ("engine", "law", "seed", "steps_done", "dt")},
                   **({"step_cap": meta["step_cap"]} if "step_cap" in meta else {})},  # a capped run says so
           "scene": scene["name"], "window": {**describe_steps(scene, first, last),
                                              "text": window_text(scene, first, last)},
           "heap_angle": heap_summary(series, scene, obs["surface"], obs["stroboscopic"]),
           # the second estimator, on every snapshot (all drive phases): what a single-snapshot reading gives
           f"heap_angle_{other}": heap_summary(series, scene, other, False)}
    if drive_frequency(scene) is not None:
        out["stroboscopic"] = strobe_summary(series, scene)
        out["vibration"] = vibration_cycle_summary(series, scene)
    columns = diagnostics.wall_columns(series, scene, first, last)
    if columns:
        out["walls"] = {name: {"carried_fraction": c.carried_fraction, "jam_fraction": c.jam_fraction,
                               "n_intervals": c.n_intervals} for name, c in columns.items()}
    out["means"] = series_means(series, scene, weight)
    if energy.has_ledger(series):
        out["energy"] = energy.window_totals(series, first, last)
    return out
