"""Shared analysis of the vibrated scenes (Fig. 2 and the vibrated box): heap, flow, c(φ) and f_s(φ)."""
from __future__ import annotations

import numpy as np

from compare.observables import phase
from compare.observables.flow import snapshot_flow
from compare.observables.stats import Estimate

from .common import Context, fmt, label_of, over_seeds, runs_by_engine, sign_verdict, single_scene_jobs, table
from .plots import configurations, phase_panels

CONFIG_CYCLES, FLOW_CYCLES, PHASE_CYCLES = 16, 15, 20


def settings(quick: bool) -> tuple[tuple[int, ...], dict, dict]:
    """Seeds, overrides for every engine, overrides for the slow exact-Eq. (1) YADE hook (first seed)."""
    if quick:
        return (1,), {"run.steps": 6000}, {"run.steps": 2000}
    return (1, 2, 3), {}, {}


def vibration_jobs(scene: str, engines: tuple[str, ...], quick: bool) -> list:
    return single_scene_jobs(scene, engines, *settings(quick))


def per_run(meta: dict, series: dict) -> dict:
    """Observables of one vibrated run: θ at the end, flow over up to 15 cycles, phase summaries."""
    scene, dt = meta["scene"], meta["dt"]
    f = scene["walls"]["bottom"]["frequency"] or scene["walls"]["left"]["frequency"]
    cycles = int(series["step"][-1] * dt * f + 1e-9)
    n_last = min(PHASE_CYCLES, cycles)
    summary = phase.vibration_summary(series, f, n_last=n_last)
    abs_fs = phase.phase_profile(series["t"], series["phase"], np.abs(phase.shear_force(series)), f, n_last=n_last)
    k, per_cycle = min(FLOW_CYCLES, cycles - 1), round(1 / (f * dt))
    end = int(np.searchsorted(series["snap_step"], min(CONFIG_CYCLES, cycles) * per_cycle))
    flow = snapshot_flow(series, dt, f, k_cycles=k, end=min(end, len(series["snap_step"]) - 1)) if k >= 1 else None
    return {"theta": float(series["heap_angle"][-1]), "summary": summary, "abs_fs": phase.half_contrast(abs_fs),
            "flow": flow, "cycles": cycles, "steps_per_cycle": per_cycle,
            "profiles": {"c": phase.coordination_profile(series, f, n_last), "fs": phase.shear_force_profile(series, f, n_last)}}


def flow_estimate(flows) -> Estimate | None:
    """Mean over seeds of (wall-band minus centre-band) vertical velocity (cm/s); < 0 is down at the walls."""
    return over_seeds([0.5 * (f.v_left + f.v_right) - f.v_centre for f in flows if f])


def analyse_vibration(ctx: Context, scene: str, engines: tuple[str, ...], expect_heap: bool, name: str) -> str:
    runs = runs_by_engine(ctx, scene, engines, *settings(ctx.quick))
    results, panels, arrows, curves = {}, [], [], {}
    for e in engines:
        loaded = runs[e]
        results[e] = [per_run(m, s) for m, s in loaded]
        if loaded:
            meta, series = loaded[0]
            panels.append((label_of(e), truncated_to_config(series, results[e][0])))
            arrows.append(displacement_arrows(series, results[e][0]))
            curves[label_of(e)] = results[e][0]["profiles"]
    claims = [("heap: θ at the end", "theta", ">0" if expect_heap else "=0"),
              ("c(φ) lower while the plate moves down: c_down − c_up", "c_down_minus_up", "<0"),
              ("f_s opposite to the plate velocity: cos-coefficient of f_s (dyn)", "fs_cos", "<0"),
              ("|f_s| larger in the upward phase: |f_s|_down − |f_s|_up (dyn)", "abs_fs", "<0"),
              ("net downward shear: cycle mean of f_s (dyn)", "fs_net", "<0"),
              ("convection down at the walls: v_wall − v_centre (cm/s)", "flow", "<0")]
    rows = []
    for text, key, expected in claims:
        row = [text, expected.replace("=0", "≈ 0")]
        for e in engines:
            est = claim_estimate(results[e], key)
            row.append(f"{fmt(est, 2)}; {sign_verdict(est, expected)}")
        rows.append(row)
    fig1, fig2 = ctx.figure(f"{name}_configurations.png"), ctx.figure(f"{name}_phase.png")
    if panels:
        configurations(panels, fig1, arrows)
        phase_panels(curves, fig2)
    n_cycles = max((r["cycles"] for rs in results.values() for r in rs), default=0)
    return "\n\n".join([
        f"Runs of {n_cycles} cycles; phase averages over the last {min(PHASE_CYCLES, n_cycles)} complete cycles "
        f"(errors from cycle-to-cycle and then seed-to-seed spread); configuration after "
        f"{min(CONFIG_CYCLES, n_cycles)} cycles with displacements over the {min(FLOW_CYCLES, n_cycles - 1)} "
        "cycles before (red arrows).",
        table(["claim", "paper"] + [label_of(e) for e in engines], rows),
        f"![configurations]({ctx.link(fig1)})", f"![c and f_s]({ctx.link(fig2)})"])


def claim_estimate(runs: list[dict], key: str) -> Estimate | None:
    if key == "theta":
        return over_seeds([r["theta"] for r in runs])
    if key == "flow":
        return flow_estimate([r["flow"] for r in runs])
    if key == "abs_fs":
        return over_seeds([r["abs_fs"].difference for r in runs])
    return over_seeds([r["summary"][key] for r in runs])


def truncated_to_config(series: dict, result: dict) -> dict:
    """The series as if the run had stopped after CONFIG_CYCLES cycles (for the Fig. 2 configuration)."""
    last = min(CONFIG_CYCLES, result["cycles"]) * result["steps_per_cycle"]
    keep, keep_snap = series["step"] <= last, series["snap_step"] <= last
    out = dict(series)
    for k in ("step", "wall_pos", "heap_angle"):
        out[k] = series[k][keep]
    out["snap_step"], out["snap_pos"] = series["snap_step"][keep_snap], series["snap_pos"][keep_snap]
    return out


def displacement_arrows(series: dict, result: dict):
    """Start positions (N, 2) and displacements (N, 2) over the flow window ending at the configuration."""
    if result["flow"] is None:
        return None
    end_step = min(CONFIG_CYCLES, result["cycles"]) * result["steps_per_cycle"]
    start_step = end_step - min(FLOW_CYCLES, result["cycles"] - 1) * result["steps_per_cycle"]
    i, j = (int(np.searchsorted(series["snap_step"], k)) for k in (start_step, end_step))
    return series["snap_pos"][i], series["snap_pos"][j] - series["snap_pos"][i]
