"""The order of the μ_pw transition (the paper's open question): the width of the rise of ⟨θ⟩, bimodal seeds,
hysteresis under a slow ramp of μ_pw, and the build-up time near the threshold; finite size from a box twice as
wide.

Runs (reference, Eq. (1) + Gear, Fig. 1b's scene: μ_pp = 0.2, v_s = 0.2, bottom μ = 0):
* ``sweep-mu-pw-fine``: μ_pw = 0.5 … 2.0 in steps of 0.1, 8 seeds, 6 cm of travel, window 3–6 cm;
* ``hysteresis-mu-pw``: one run per seed holds μ_pw = 0.5 for 3 cm, ramps it to 2.0 and back (a scene
  ``schedule``) at 0.125 and 0.25 per cm of travel, 4 seeds;
* ``sweep-mu-pw-wide``: W = 6, n = 300 (same layer depth) at μ_pw = 0.7, 1.0, 1.5, 4 seeds.
"""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from compare.crossval import decision as dc  # noqa: E402
from compare.crossval.figures import COLOURS  # noqa: E402
from compare.observables import diagnostics, flow, heap, stats, summary, transition  # noqa: E402
from compare.observables.windows import analysis_window  # noqa: E402
from reference.scenes.drive import steps_per_cm  # noqa: E402

from .shared.common import Context, effect, fmt, grouped, job, over_seeds, table  # noqa: E402
from .shared.plan import Plan, Runs  # noqa: E402
from .shared.plots import finish  # noqa: E402
from .shared.sweeps import points  # noqa: E402

TITLE = "Order of the μ_pw transition: width of the rise, bimodality, hysteresis, build-up time"
FINE, RAMPS, WIDE = "sweep-mu-pw-fine", "hysteresis-mu-pw", "sweep-mu-pw-wide"
QUICK_POINTS = ("mu_pw=0.5", "mu_pw=2.0")
QUICK_RAMP = {"run.travel": 0.6, "schedule.travel": [0.0, 0.1, 0.35, 0.6], "observables.transient_travel": 0.1}
LOOP_EDGES = np.round(np.arange(0.5, 2.001, 0.1), 2)  # μ_pw bins of the hysteresis loop
BIMODAL_DRAWS = 999      # bootstrap draws of the per-point bimodality tests (p in steps of 0.001)
SMOOTH_CM = 0.25         # θ(t) averaged over this much travel before the build-up time is read


def ramp_points(quick: bool) -> list[dict]:
    runs = points(RAMPS, "reference", False, ())
    if quick:
        runs = [dict(r, overrides={**r["overrides"], **QUICK_RAMP}) for r in runs if r["seed"] == 1][:1]
    return runs


def plan(quick: bool) -> Plan:
    """Keys (FINE, μ_pw) and (WIDE, μ_pw) for the seeds of a sweep point (no wide box when quick), (RAMPS, label)
    for the seeds of a ramp rate."""
    wide = [] if quick else points(WIDE, "reference", False, ())
    keyed = ([((FINE, mu_pw(r)), r) for r in points(FINE, "reference", quick, QUICK_POINTS)]
             + [((RAMPS, r["label"]), r) for r in ramp_points(quick)] + [((WIDE, mu_pw(r)), r) for r in wide])
    return Plan.of((key, job("reference", r["scene"], r["seed"], r["overrides"], r["label"])) for key, r in keyed)


def mu_pw(run: dict) -> float:
    """The sidewall friction of a sweep point's run (a dict of :func:`compare.studies.shared.sweeps.points`)."""
    return run["overrides"]["contact.side.mu"]


def run_observables(series: dict, scene: dict) -> dict:
    """Per run: ⟨θ⟩ (deg), the carried fraction of each wall column, the mean vertical velocity of the discs
    within two diameters of each wall (in units of v_s, over the window), the build-up time (cm of travel)
    and θ's integrated autocorrelation time over the window (cm of travel)."""
    first, last = analysis_window(scene, int(series["step"][-1]))
    per_cm = steps_per_cm(scene)
    v_s = 1.0 / (per_cm * scene["run"]["dt"])
    est = summary.heap_estimate(series, scene)
    columns = diagnostics.wall_columns(series, scene, first, last)
    out = {"theta": est, "carried_left": columns["left"].carried_fraction,
           "carried_right": columns["right"].carried_fraction}
    for index, name in enumerate(("left", "right")):
        steps, v = flow.wall_band_velocity(series, index)
        inside = (steps >= first) & (steps <= last) & np.isfinite(v)
        out[f"v_{name}"] = float(np.mean(v[inside])) / v_s
    steps, theta = heap.theta_series(series, scene)
    smooth = max(int(round(SMOOTH_CM * per_cm / scene["run"]["snapshot_every"])), 1)
    out["build_up_cm"] = transition.build_up_time(steps / per_cm, theta, est.mean, smooth)
    inside = (steps >= first) & (steps <= last)
    tau = stats.integrated_autocorr_time(theta[inside]) * scene["run"]["snapshot_every"] / per_cm
    out["tau_cm"], out["tau_reliable"] = tau, inside.sum() * scene["run"]["snapshot_every"] / per_cm >= 50 * tau
    return out


def per_point(runs: Runs, sweep: str) -> dict:
    """{μ_pw: [run observables per seed]} of a sweep's finished runs, by μ_pw."""
    keys = [k for k in runs.keys() if k[0] == sweep]
    return dict(sorted((mu, found) for (_, mu), found in grouped(runs, run_observables, keys).items()))


def loop_of(series: dict, scene: dict) -> transition.Loop:
    """The θ(μ_pw) loop of one ramped run over the snapshots after the hold."""
    sch = scene["schedule"]
    steps, theta = heap.theta_series(series, scene)
    mu = np.interp(steps, sch["steps"], sch["values"])
    keep = steps >= sch["steps"][1]
    turn = int(np.argmin(np.abs(steps[keep] - sch["steps"][2])))
    return transition.hysteresis_loop(mu[keep], theta[keep], turn, LOOP_EDGES)


def ramp_loops(runs: Runs) -> dict:
    """{ramp label: [Loop per seed]}."""
    keys = [k for k in runs.keys() if k[0] == RAMPS]
    return {label: loops for (_, label), loops in grouped(runs, loop_of, keys).items()}


def sweep_table(fine: dict) -> tuple[str, dict]:
    """The per-point table (⟨θ⟩, bimodality, carried fractions, wall velocities, build-up and τ) and the
    per-point θ estimates."""
    rows, theta = [], {}
    for mu, runs in fine.items():
        values = [r["theta"].mean for r in runs]
        theta[mu] = over_seeds(values)
        bi = transition.bimodality(values, seed=0, draws=BIMODAL_DRAWS) if len(values) >= 4 else None
        rows.append([f"{mu:.1f}", str(len(runs)), fmt(theta[mu], unit="°"),
                     " ".join(f"{v:.0f}" for v in sorted(values)),
                     "—" if bi is None else f"p = {bi.p_value:.3f}, sep {bi.separation:.1f}σ, share "
                                            f"{min(bi.weight, 1 - bi.weight):.2f}{' **bimodal**' if bi.bimodal else ''}",
                     *(fmt(over_seeds([r[key] for r in runs]), 2)
                       for key in ("carried_left", "carried_right", "v_left", "v_right", "build_up_cm", "tau_cm"))])
    header = ["μ_pw", "seeds", "⟨θ⟩", "per-seed ⟨θ⟩ (°)", "bimodality (mixture LRT)", "carried, left (down)",
              "carried, right (up)", "v_y/v_s at left wall", "v_y/v_s at right wall", "build-up (cm)", "τ_θ (cm)"]
    return table(header, rows), theta


def figure_sweep(ctx: Context, fine: dict, wide: dict, path) -> None:
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    for mu, runs in fine.items():
        ax.plot([mu] * len(runs), [r["theta"].mean for r in runs], ".", color="0.6", ms=4)
    for label, data, colour in (("W = 3, n = 150", fine, COLOURS[0]), ("W = 6, n = 300", wide, COLOURS[1])):
        est = {mu: over_seeds([r["theta"].mean for r in runs]) for mu, runs in data.items()}
        est = {mu: e for mu, e in est.items() if e is not None}
        if est:
            ax.errorbar(list(est), [e.mean for e in est.values()],
                        yerr=[e.se if math.isfinite(e.se) else 0 for e in est.values()], marker="o", ms=4,
                        capsize=3, color=colour, label=f"{label}: mean ± se")
    ax.set_xlabel("sidewall friction μ_pw")
    ax.set_ylabel("⟨θ⟩ (deg), grey: single seeds")
    ax.axhline(0, color="k", lw=0.5)
    ax.legend(fontsize=7)
    for key, label, colour in (("carried_left", "carried fraction, left (down) wall", COLOURS[2]),
                               ("carried_right", "carried fraction, right (up) wall", COLOURS[3]),
                               ("v_left", "v_y / v_s at the left wall", COLOURS[4]),
                               ("v_right", "v_y / v_s at the right wall", "tab:brown")):
        est = {mu: over_seeds(r[key] for r in runs) for mu, runs in fine.items()}
        est = {mu: e for mu, e in est.items() if e is not None}
        bx.errorbar(list(est), [e.mean for e in est.values()],
                    yerr=[e.se if math.isfinite(e.se) else 0 for e in est.values()], marker="o", ms=3, capsize=2,
                    color=colour, label=label)
    bx.axhline(0, color="k", lw=0.5)
    bx.set_xlabel("sidewall friction μ_pw")
    bx.set_ylabel("wall-column order parameters")
    finish(fig, path, (bx,))


def figure_loops(loops: dict, path) -> None:
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for colour, (label, items) in zip(COLOURS, loops.items()):
        up = np.nanmean([lp.up for lp in items], axis=0)
        down = np.nanmean([lp.down for lp in items], axis=0)
        ax.plot(items[0].centres, up, "-o", ms=3, color=colour, label=f"{label}: μ_pw rising")
        ax.plot(items[0].centres, down, "--s", ms=3, color=colour, label=f"{label}: μ_pw falling")
    ax.set_xlabel("sidewall friction μ_pw")
    ax.set_ylabel("θ (deg), mean over seeds")
    ax.axhline(0, color="k", lw=0.5)
    finish(fig, path, (ax,))


STATIC_ONSET = 0.75  # μ_pw below which the fine sweep's runs build no heap (⟨θ⟩ within 2° of 0 up to 0.7)


def frozen_heap_text(loops: dict) -> str:
    """θ on each branch below the static onset, per ramp rate: whether a built heap decays when μ_pw falls."""
    parts = []
    for label, items in loops.items():
        low = items[0].centres < STATIC_ONSET
        up = float(np.nanmean([lp.up[low] for lp in items]))
        down = float(np.nanmean([lp.down[low] for lp in items]))
        parts.append(f"{label}: {up:.1f}° rising, {down:.1f}° falling")
    return ("Below the static onset (μ_pw < 0.75, where the fine sweep builds no heap), mean over seeds and bins: "
            + "; ".join(parts) + ". A heap built at high μ_pw does not decay on the way down: with the walls "
            "sliding past the pile there (carried fractions ≈ 0 at μ_pw ≤ 1.0 in the fine sweep) nothing flows that "
            "could relax it, so the loop is that of a frozen heap, not by itself the signature of a first-order "
            "transition of the flow.")


def loop_call(areas: dict) -> str:
    """What the two ramp rates say (one-sided t-tests at ALPHA_SIGN, Welch between the two ramps): 'persists'
    (the slow ramp's loop is shown above half the fast one's and above zero: not a lag proportional to the rate),
    'shrinks' (shown below the fast one's: a lag), or 'cannot tell'."""
    slow, fast = (areas.get(k) for k in ("ramp=0.125/cm", "ramp=0.25/cm"))
    if slow is None or fast is None or not (math.isfinite(slow.se) and math.isfinite(fast.se)):
        return "cannot tell"
    above_half = dc.unpaired(slow.mean, slow.se, slow.degrees, 0.5 * fast.mean, 0.5 * fast.se, fast.degrees)
    if dc.sign_p_value(above_half, 1.0) <= dc.ALPHA_SIGN and dc.sign_p_value(effect(slow), 1.0) <= dc.ALPHA_SIGN:
        return "persists"
    below = dc.unpaired(slow.mean, slow.se, slow.degrees, fast.mean, fast.se, fast.degrees)
    if dc.sign_p_value(below, -1.0) <= dc.ALPHA_SIGN:
        return "shrinks"
    return "cannot tell"


def former_answer(rise: transition.Rise | None, bimodal_points: list, loop: str) -> str:
    """First order, continuous or undecided, from the three tests (see :func:`analyse`)."""
    if rise is None:
        return "**undecided** (runs missing)"
    if not rise.jump_excluded and (bimodal_points or loop == "persists"):
        return "**first order** (a rise no wider than the grid, with " + (
            "bimodal seeds" if bimodal_points else "a loop that does not shrink with the ramp rate") + ")"
    if rise.jump_excluded and not bimodal_points and loop != "persists":
        return ("**continuous** (second order or a smooth crossover): the rise has a resolved width and no point "
                "is bimodal; the hysteresis loop " + {"shrinks": "shrinks with the ramp rate (a lag)",
                                                      "cannot tell": "cannot tell a lag from a lasting loop"}[loop])
    return "**undecided**: the tests disagree (see above)"


def analyse(ctx: Context, runs: Runs) -> str:
    fine, wide, loops = per_point(runs, FINE), per_point(runs, WIDE), ramp_loops(runs)
    if not fine:
        return "No runs of the fine sweep are complete."
    text, theta = sweep_table(fine)
    mus = [mu for mu, e in theta.items() if e is not None and math.isfinite(e.se) and e.se > 0]
    rise = transition.rise_fit(mus, [theta[m].mean for m in mus], [theta[m].se for m in mus]) if len(mus) >= 5 else None
    bimodal_points = [mu for mu, runs in fine.items() if len(runs) >= 4 and
                      transition.bimodality([r["theta"].mean for r in runs], 0, BIMODAL_DRAWS).bimodal]
    areas = {label: over_seeds([lp.area for lp in items]) for label, items in loops.items()}
    path_sweep, path_loops = ctx.figure("mu_pw_transition.png"), ctx.figure("mu_pw_hysteresis.png")
    figure_sweep(ctx, fine, wide, path_sweep)
    if loops:
        figure_loops(loops, path_loops)
    scene_window = "window 3–6 cm of travel (steps 300 000–600 000, 15–30 s)" if not ctx.quick else "quick runs"
    parts = [
        f"Fine sweep: μ_pw = 0.5 … 2.0 in steps of 0.1, {max(len(r) for r in fine.values())} seeds per point, "
        f"6 cm of travel (600 000 steps, 30 s at v_s = 0.2), {scene_window}; ⟨θ⟩ per seed from the scene's "
        "surface estimator; the seed spread gives the errors. Order parameters besides ⟨θ⟩: the carried fraction "
        "of each moving wall's column (median vertical displacement of the touching discs over the wall's, "
        "between snapshots 500 steps apart) and the mean vertical velocity of the discs within two diameters of "
        "each wall, in units of v_s. *Build-up*: travel until θ (averaged over 0.25 cm) first reaches "
        "(1 − 1/e) of its window mean; τ_θ: θ's integrated autocorrelation time over the window. Bimodality: "
        "likelihood ratio of two equal-variance Gaussians against one over the 8 per-seed values, p from "
        f"{BIMODAL_DRAWS} parametric-bootstrap draws; *bimodal* needs p < 0.05, a separation above 2σ and at "
        "least 2 of 8 seeds in the smaller mode (with 16 points, p < 0.003 would survive a Bonferroni "
        "correction).",
        text,
        f"![order parameters against mu_pw]({ctx.link(path_sweep)})",
    ]
    if rise is not None:
        parts.append(
            "**Width of the rise** (means ± se against μ_pw, fitted by a flat level, a linear rise of height R over "
            "a width w from μ₀, then a linear slope; μ₀ and w scanned, the rest least squares): best rise "
            f"{rise.height:.1f}° from μ_pw = {rise.x0:.2f} over w = {rise.width:.2f} (χ² = {rise.chi2:.1f} for "
            f"{len(mus)} points, 5 parameters); widths within Δχ² = 4 of the best (95 %): {rise.width_low:.2f}–"
            f"{rise.width_high:.2f}. On a grid of {rise.spacing:.1f} a jump is a rise narrower than one step: the "
            f"best such fit is worse by Δχ² = {rise.jump_delta_chi2:.1f} "
            f"({'a jump is excluded at 3σ' if rise.jump_excluded else 'a jump is not excluded'}).")
    if loops:
        rows = [[label, str(len(items)), fmt(areas[label], 2, " °")] for label, items in loops.items()]
        parts += [
            "**Hysteresis**: μ_pw held at 0.5 for 3 cm, ramped linearly to 2.0 and back to 0.5 within one run "
            "(scene `schedule`, recorded per sample as `schedule_value`), θ binned in μ_pw (bins of 0.1) on each "
            "branch; loop area = Σ (θ_falling − θ_rising) Δμ_pw per seed (positive: the heap survives on the way "
            "down), mean ± se over seeds. A first-order transition keeps a loop as the ramp slows; a lag of a "
            "continuous transition shrinks with the ramp rate.",
            table(["ramp (per cm of travel)", "seeds", "loop area"], rows),
            frozen_heap_text(loops),
            f"Halving the ramp rate, the loop area: {loop_call(areas)} ('persists': the slow loop is shown above half "
            "the fast one, one-sided t at 2.5 %; 'shrinks': shown below the fast one).",
            f"![hysteresis loops]({ctx.link(path_loops)})"]
    if wide:
        rows = [[f"{mu:.1f}", str(len(runs)), fmt(over_seeds([r["theta"].mean for r in runs]), unit="°"),
                 fmt(theta.get(mu), unit="°")] for mu, runs in wide.items()]
        parts += ["**Finite size**: the same sweep in a box twice as wide (W = 6, n = 300: the same layer depth), "
                  "6 cm of travel, window 3–6 cm.",
                  table(["μ_pw", "seeds (W = 6)", "⟨θ⟩ W = 6", "⟨θ⟩ W = 3"], rows)]
    loop = loop_call(areas)
    parts.append(f"**Answer**: {former_answer(rise, bimodal_points, loop)}. Bimodal points: "
                 f"{', '.join(f'{m:.1f}' for m in bimodal_points) or 'none'}.")
    return "\n\n".join(parts)
