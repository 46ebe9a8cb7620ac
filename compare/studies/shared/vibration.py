"""Shared analysis of the vibrated scenes (Fig. 2 and the vibrated box): heap, flow, c(φ) and f_s(φ)."""
from __future__ import annotations

import numpy as np

from compare.observables import heap, phase, summary
from compare.observables.flow import snapshot_flow
from compare.observables.stats import Estimate, blocked_se
from compare.observables.windows import analysis_window
from reference.scenes.drive import window_text

from .common import ZERO_FLOOR_DEG, Context, fmt, label_of, over_seeds, single_scene_plan, table, truncated, verdict
from .plan import Plan, Runs
from .plots import configurations, movie, per_cycle_panels, phase_panels

CONFIG_CYCLES, FLOW_CYCLES = 16, 15  # the paper's configuration after 16 cycles, displacements over 15
HEIGHT_FLOOR = 0.1  # cm: one mean radius, the resolution of a surface made of discs


def settings(quick: bool) -> tuple[tuple[int, ...], dict, dict]:
    """Seeds, overrides for every engine, overrides for the slow exact-Eq. (1) YADE hook (first seed).

    Full: the preset's 40 cycles (window: cycles 10–40); the exact hook (~100 steps/s at 800 discs) runs the
    paper's 20 cycles, averaged over cycles 10–20.
    """
    if quick:
        return (1,), {"run.cycles": 6, "observables.transient_cycles": 2}, {"run.cycles": 2,
                                                                            "observables.transient_cycles": 1}
    return (1, 2, 3, 4), {}, {"run.cycles": 20, "observables.transient_cycles": 10}


def vibration_plan(scene: str, engines: tuple[str, ...], quick: bool) -> Plan:
    return single_scene_plan(scene, engines, *settings(quick))


def per_run(meta: dict, series: dict) -> dict:
    """Observables of one vibrated run over its analysis window (complete cycles after the transient): the
    stroboscopic material heap, the highest-disc heap on every snapshot, flow up to the configuration,
    phase summaries and profiles."""
    scene, dt = meta["scene"], meta["dt"]
    first, last = analysis_window(scene, int(series["step"][-1]))
    f, cycle0, window = summary.analysis_cycles(series, scene)
    cycles = int(series["step"][-1] * dt * f + 1e-9)
    summary_ = summary.vibration_cycles(series, scene)
    abs_fs = phase.phase_profile(window["t"], window["phase"], np.abs(phase.shear_force(window)), f, None, cycle0)
    k, per_cycle = min(FLOW_CYCLES, cycles - 1), round(1 / (f * dt))
    end = int(np.searchsorted(series["snap_step"], min(CONFIG_CYCLES, cycles) * per_cycle))
    flow = snapshot_flow(series, dt, f, k_cycles=k, end=min(end, len(series["snap_step"]) - 1)) if k >= 1 else None
    strobe = heap.stroboscopic(series, scene, first, last)
    return {"theta": summary.heap_estimate(series, scene),
            "theta_highest": summary.heap_estimate(series, scene, "highest", False),
            "height": strobe_height(strobe), "strobe": strobe, "summary": summary_,
            "abs_fs": phase.half_contrast(abs_fs), "flow": flow, "cycles": cycles, "steps_per_cycle": per_cycle,
            "window": window_text(scene, first, last),
            "profiles": {"c": summary_["c_profile"], "fs": summary_["fs_profile"]}}


def strobe_height(strobe) -> Estimate:
    """Mean centre-minus-wall height (cm) of the stroboscopic surface over the window, blocked error."""
    se, n, ok = blocked_se(strobe.height, min_blocks=4)
    return Estimate(float(np.mean(strobe.height)), se, n, None, ok)


def flow_estimate(flows) -> Estimate | None:
    """Mean over seeds of (wall-band minus centre-band) vertical velocity (cm/s); < 0 is down at the walls."""
    return over_seeds([0.5 * (f.v_left + f.v_right) - f.v_centre for f in flows if f])


def analyse_vibration(ctx: Context, plan_runs: Runs, expect_heap: bool, name: str) -> str:
    """The claims of a vibrated scene per engine (the keys of :func:`vibration_plan`), figures and a movie."""
    engines = plan_runs.keys()
    runs = {e: plan_runs.of(e) for e in engines}
    results, panels, arrows, curves = {}, [], [], {}
    for e in engines:
        loaded = runs[e]
        results[e] = [per_run(m, s) for m, s in loaded]
        if loaded:
            meta, series = loaded[0]
            last = min(CONFIG_CYCLES, results[e][0]["cycles"]) * results[e][0]["steps_per_cycle"]
            panels.append((f"{label_of(e)} (seed {meta['seed']})", meta["scene"], truncated(series, last)))
            arrows.append(displacement_arrows(series, results[e][0]))
            curves[f"{label_of(e)} (seed {meta['seed']})"] = results[e][0]["profiles"]
    heap_claim = ">0" if expect_heap else "=0"
    claims = [("heap: stroboscopic material surface, ⟨θ⟩ over the window (°)", "theta", heap_claim),
              ("heap, second estimator: highest disc on every snapshot (°)", "theta_highest", heap_claim),
              ("heap: centre − wall height of the stroboscopic surface (cm; a claimed zero: within a mean "
               f"radius, {HEIGHT_FLOOR:g} cm)", "height", heap_claim),
              ("c(φ) lower while the plate moves down: c_down − c_up", "c_down_minus_up", "<0"),
              ("f_s opposite to the plate velocity: cos-coefficient of f_s (dyn)", "fs_cos", "<0"),
              ("|f_s| larger in the upward phase: |f_s|_down − |f_s|_up (dyn)", "abs_fs", "<0"),
              ("net downward shear: cycle mean of f_s (dyn)", "fs_net", "<0"),
              ("convection down at the walls: v_wall − v_centre (cm/s)", "flow", "<0")]
    if not expect_heap:  # the whole box moves: f_s's phase against the plate is not a claim of the paper there
        claims = [c for c in claims if c[1] not in ("fs_cos", "abs_fs")]
    rows = []
    for text, key, expected in claims:
        row = [text, expected.replace("=0", "≈ 0")]
        for e in engines:
            est = claim_estimate(results[e], key)
            row.append(f"{fmt(est, 2)}; {verdict(est, expected, floor=HEIGHT_FLOOR if key == 'height' else ZERO_FLOOR_DEG)}")
        rows.append(row)
    fig1, fig2, fig3 = (ctx.figure(f"{name}_{kind}.png") for kind in ("configurations", "phase", "theta_cycles"))
    if panels:
        configurations(panels, fig1, arrows)
        phase_panels(curves, fig2)
        per_cycle_panels({label_of(e): [(m["seed"], r["strobe"]) for (m, _), r in zip(runs[e], results[e])]
                          for e in engines if results[e]}, fig3)
    movie_line = []
    if name == "fig2" and runs[engines[0]]:
        meta, series = runs[engines[0]][0]
        gif = ctx.figure(f"{name}_convection.gif")
        last = min(CONFIG_CYCLES, results[engines[0]][0]["cycles"]) * results[engines[0]][0]["steps_per_cycle"]
        movie(gif, f"{label_of(engines[0])}, seed {meta['seed']}", meta, truncated(series, last), trails=4)
        movie_line = [f"The first {CONFIG_CYCLES} cycles (first seed, {label_of(engines[0])}; trails: the last "
                      "4 snapshots, a cycle):", f"![convection]({ctx.link(gif)})"]
    windows = "; ".join(f"{label_of(e)}: {results[e][0]['window']}, {len(results[e])} seed(s)"
                        for e in engines if results[e])
    return "\n\n".join([
        f"Windows (every average, phase profiles included, is over the complete cycles of the window): {windows}. "
        f"Errors: cycle-to-cycle, then seed-to-seed spread. Configuration after {CONFIG_CYCLES} cycles (the "
        f"paper's) with displacements over the {FLOW_CYCLES} cycles before (red arrows).",
        table(["claim", "paper"] + [label_of(e) for e in engines], rows),
        f"![configurations]({ctx.link(fig1)})", f"![c and f_s]({ctx.link(fig2)})",
        "Stroboscopic heap angle and centre-minus-wall height against the cycle number (one colour per seed):",
        f"![theta per cycle]({ctx.link(fig3)})", *movie_line])


def claim_estimate(runs: list[dict], key: str) -> Estimate | None:
    if key in ("theta", "theta_highest", "height"):
        return over_seeds([r[key] for r in runs])
    if key == "flow":
        return flow_estimate([r["flow"] for r in runs])
    if key == "abs_fs":
        return over_seeds([r["abs_fs"].difference for r in runs])
    return over_seeds([r["summary"][key] for r in runs])


def displacement_arrows(series: dict, result: dict):
    """Start positions (N, 2) and displacements (N, 2) over the flow window ending at the configuration."""
    if result["flow"] is None:
        return None
    end_step = min(CONFIG_CYCLES, result["cycles"]) * result["steps_per_cycle"]
    start_step = end_step - min(FLOW_CYCLES, result["cycles"] - 1) * result["steps_per_cycle"]
    i, j = (int(np.searchsorted(series["snap_step"], k)) for k in (start_step, end_step))
    return series["snap_pos"][i], series["snap_pos"][j] - series["snap_pos"][i]
