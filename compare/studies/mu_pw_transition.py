"""The order of the μ_pw transition (the paper's open question): the width of the rise of ⟨θ⟩, bistable states
within and across runs, hysteresis under a slow ramp of μ_pw, finite size, and the build-up time near the
threshold; one answer by :mod:`compare.studies.shared.order` (first order, continuous, smooth crossover, or
undetermined at this resolution), whose operating characteristic tests/test_transition_order.py measures.

Runs (reference, Eq. (1) + Gear, Fig. 1b's scene: μ_pp = 0.2, v_s = 0.2, bottom μ = 0):
* ``sweep-mu-pw-fine``: μ_pw = 0.5 … 2.0 in steps of 0.1, 8 seeds, 6 cm of travel, window 3–6 cm;
* ``hysteresis-mu-pw``: one run per seed holds μ_pw = 0.5 for 3 cm, ramps it to 2.0 and back (a scene
  ``schedule``) at 0.125 and 0.25 per cm of travel, 4 seeds;
* ``sweep-mu-pw-wide``: W = 6, n = 300 (same layer depth) at μ_pw = 0.7, 1.0, 1.5, 4 seeds.

On these runs the answer stays "undetermined at this resolution": two ramp rates of 4 seeds cannot extrapolate
the loop (:func:`compare.observables.transition.loop_trend` needs 3 rates a factor 4 apart, 8 seeds each), three
wide points cannot be fitted by a rise, and a 3 cm window holds at most ~6 blocks of 10 τ_θ (τ_θ = 0.05–0.2 cm
in the fine sweep), few to see states within a run. The full answer needs the design below, at which the tests
measure P(continuous | continuous) = 0.95, P(first order | bistable) = 0.98–1.00 and either wrong answer ≤ 3.3 %
(150 trials each); those rates rest on noise levels the tests state (block means scattered by 1.5° within a run,
loop areas by 4 deg per seed, ln w known to 0.2 per box), which the new runs will show:

* long runs near the onset: μ_pw = 0.7 … 1.1, 8 seeds, 27 cm of travel (window 3–27 cm: 12 blocks of 2 cm
  where τ_θ ≤ 0.2 cm) at W = 3;
* ramps at 1/32, 1/8 and 1/2 per cm (99, 27 and 9 cm of travel with the 3 cm hold), 12 seeds each (8 leave
  P(continuous | continuous) at 0.84, too near 0.8);
* the sweep at W = 6 (n = 300) and W = 12 (n = 600), 16 points spanning each box's rise (its step no wider than
  a fifth of the rise at W = 3 shrunk by 3/W), 8 seeds, the travel scaled with W (12 and 24 cm: the build-up
  lasts ~1 cm at W = 3 and the W = 6 runs of 6 cm may not have finished it).

Cost at the batched reference's measured 5.2 M particle-steps/s per core (compare/BENCHMARKS.md, ref-batch at
N = 150, and 0.565 × LAMMPS's 9.2 M at N = 800) and 10⁵ steps per cm of travel: long runs 5 × 8 × 27 cm × 150
discs = 52 core-minutes; ramps 12 × 135 cm × 150 = 78; W = 6: 128 × 12 cm × 300 = 148; W = 12: 128 × 24 cm ×
600 = 590; about 870 core-minutes (14.5 core-hours) in all, W = 12 most of it. (At that rate the fine sweep
above is 37 core-minutes, of the beyond report's 126 for all of its 233 runs.)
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
from compare.plotting import seed_errorbar  # noqa: E402
from reference.scenes.drive import steps_per_cm  # noqa: E402

from .shared import order  # noqa: E402
from .shared.common import Context, effect, fmt, grouped, job, over_seeds, table  # noqa: E402
from .shared.plan import Plan, Runs  # noqa: E402
from .shared.plots import finish  # noqa: E402
from .shared.sweeps import points  # noqa: E402

TITLE = "Order of the μ_pw transition: width of the rise, bistability, hysteresis, finite size, build-up time"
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
    within two diameters of each wall (in units of v_s, over the window), the build-up time (cm of travel),
    θ's integrated autocorrelation time over the window (cm of travel), θ's block means over the window (deg,
    blocks of 10 τ_θ; empty when fewer than 4 fit) and the box width (cm)."""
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
    out["blocks"], out["box_width"] = transition.block_means(theta[inside]), float(scene["box"]["width"])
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


def run_blocks(runs: list) -> list:
    """The bistability test's input at one point: each run's block means, or its ⟨θ⟩ alone where its window holds
    fewer than 4 blocks (deg)."""
    return [r["blocks"] if len(r["blocks"]) else np.array([r["theta"].mean]) for r in runs]


def with_blocks(runs: list) -> int:
    """How many runs at a point hold enough block means for the within-run term."""
    return sum(len(r["blocks"]) >= 2 * transition.MIN_GROUP for r in runs)


def bistability_of(fine: dict) -> dict:
    """{μ_pw: :class:`compare.observables.transition.Bistability`} of the points with enough runs or blocks."""
    out = {}
    for mu, runs in fine.items():
        try:
            out[mu] = transition.bistability(run_blocks(runs))
        except ValueError:  # fewer than 4 runs and no run of 4 blocks: nothing to test at this point
            continue
    return out


def sweep_table(fine: dict, bistable: dict) -> tuple[str, dict]:
    """The per-point table (⟨θ⟩, bimodality, bistability, carried fractions, wall velocities, build-up and τ)
    and the per-point θ estimates; ``bistable``: :func:`bistability_of` the same points."""
    rows, theta = [], {}
    flagged = order.bistable_points({mu: b.p_value for mu, b in bistable.items()})
    for mu, runs in fine.items():
        values = [r["theta"].mean for r in runs]
        theta[mu] = over_seeds(values)
        bi = transition.bimodality(values, seed=0, draws=BIMODAL_DRAWS) if len(values) >= 4 else None
        two = bistable.get(mu)
        rows.append([f"{mu:.1f}", str(len(runs)), fmt(theta[mu], unit="°"),
                     " ".join(f"{v:.0f}" for v in sorted(values)),
                     "—" if bi is None else f"p = {bi.p_value:.3f}, sep {bi.separation:.1f}σ, share "
                                            f"{min(bi.weight, 1 - bi.weight):.2f}{' **bimodal**' if bi.bimodal else ''}",
                     "—" if two is None else f"p = {two.p_value:.4f}, {with_blocks(runs)} runs with blocks"
                                             f"{' **bistable**' if mu in flagged else ''}",
                     *(fmt(over_seeds([r[key] for r in runs]), 2)
                       for key in ("carried_left", "carried_right", "v_left", "v_right", "build_up_cm", "tau_cm"))])
    header = ["μ_pw", "seeds", "⟨θ⟩", "per-seed ⟨θ⟩ (°)", "bimodality (mixture LRT)", "bistability (Holm)",
              "carried, left (down)", "carried, right (up)", "v_y/v_s at left wall", "v_y/v_s at right wall",
              "build-up (cm)", "τ_θ (cm)"]
    return table(header, rows), theta


def seed_points(ax, per_mu: dict, label: str, **style) -> None:
    """Means ± 1 s.e. over the seeds of each μ_pw (per_mu: μ_pw -> per-seed values) with their seed counts."""
    est = {mu: e for mu, values in per_mu.items() if (e := over_seeds(values)) is not None}
    if est:
        seed_errorbar(ax, list(est), [e.mean for e in est.values()], [e.se for e in est.values()],
                      [e.n for e in est.values()], label, **style)


def figure_sweep(fine: dict, wide: dict, rise: transition.Rise | None, path) -> None:
    """⟨θ⟩ against μ_pw (single seeds grey, means ± 1 s.e. over seeds, the fitted rise of :func:`analyse`) and
    the wall-column order parameters (means ± 1 s.e. over seeds)."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    for k, (mu, runs) in enumerate(fine.items()):
        ax.plot([mu] * len(runs), [r["theta"].mean for r in runs], ".", color="0.6", ms=4,
                label="single seeds (W = 3)" if k == 0 else None)
    for label, data, colour in (("W = 3, n = 150", fine, COLOURS[0]), ("W = 6, n = 300", wide, COLOURS[1])):
        seed_points(ax, {mu: [r["theta"].mean for r in runs] for mu, runs in data.items()}, label, ms=4,
                    color=colour)
    if rise is not None:
        mus = np.array(list(fine))
        x = np.union1d(np.linspace(mus.min(), mus.max(), 200), [rise.x0, rise.x0 + rise.width])
        x = x[(x >= mus.min()) & (x <= mus.max())]
        ax.plot(x, rise.curve(x), "k--", lw=1, label=f"fitted rise: {rise.height:.1f}° from μ_pw = {rise.x0:.2f} "
                f"over w = {rise.width:.2f} (χ² = {rise.chi2:.1f})")
    ax.set_xlabel("sidewall friction μ_pw (dimensionless)")
    ax.set_ylabel("⟨θ⟩ (deg)")
    ax.axhline(0, color="k", lw=0.5)
    ax.legend(fontsize=6, loc="upper left")  # the rise leaves the upper left empty
    for key, label, colour in (("carried_left", "carried fraction, left (down) wall", COLOURS[2]),
                               ("carried_right", "carried fraction, right (up) wall", COLOURS[3]),
                               ("v_left", "v_y / v_s at the left wall", COLOURS[4]),
                               ("v_right", "v_y / v_s at the right wall", "tab:brown")):
        seed_points(bx, {mu: [r[key] for r in runs] for mu, runs in fine.items()}, label, ms=3, capsize=2,
                    color=colour)
    bx.axhline(0, color="k", lw=0.5)
    bx.set_xlabel("sidewall friction μ_pw (dimensionless)")
    bx.set_ylabel("wall-column order parameters (dimensionless)")
    bx.legend(fontsize=6, loc="upper left")
    finish(fig, path)


def figure_loops(loops: dict, path) -> None:
    """θ binned in μ_pw on each branch of the ramp, means ± 1 s.e. over the seeds of each ramp rate."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for colour, (label, items) in zip(COLOURS, loops.items()):
        for branch, name, fmt_ in (("up", "μ_pw rising", "-o"), ("down", "μ_pw falling", "--s")):
            per_bin = {x: [getattr(lp, branch)[b] for lp in items] for b, x in enumerate(items[0].centres)}
            seed_points(ax, per_bin, f"{label}: {name}", fmt=fmt_, ms=3, color=colour)
    ax.set_xlabel("sidewall friction μ_pw (dimensionless)")
    ax.set_ylabel("θ (deg)")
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


def ramp_rate(label: str) -> float:
    """The ramp rate (μ_pw per cm of travel) of a hysteresis point's label, 'ramp=0.125/cm' → 0.125."""
    return float(label.split("=", 1)[1].split("/", 1)[0])


def loop_trend_of(loops: dict) -> tuple[transition.LoopTrend | None, str]:
    """The loop areas above the static onset (the frozen heap below it left out: :func:`frozen_heap_text`)
    against the ramp rate, and a line saying why there is none when the ramps cannot be extrapolated."""
    try:
        return transition.loop_trend({ramp_rate(label): [lp.area_from(STATIC_ONSET) for lp in items]
                                      for label, items in loops.items()}), ""
    except ValueError as exc:
        return None, str(exc)


def size_fits_of(rises: dict) -> tuple[dict | None, str]:
    """The finite-size fits of {W: Rise} and a line saying why there are none."""
    try:
        return transition.size_fits(rises), ""
    except ValueError as exc:
        return None, str(exc)


def rise_of(data: dict) -> transition.Rise | None:
    """The rise fit of a sweep's ⟨θ⟩ means ± se over seeds ({μ_pw: [run observables]}), None with fewer than 5
    points that have an error."""
    est = {mu: over_seeds([r["theta"].mean for r in runs]) for mu, runs in data.items()}
    mus = [mu for mu, e in est.items() if e is not None and math.isfinite(e.se) and e.se > 0]
    if len(mus) < 5:
        return None
    return transition.rise_fit(mus, [est[m].mean for m in mus], [est[m].se for m in mus])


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
    bistable = bistability_of(fine)
    text, theta = sweep_table(fine, bistable)
    mus = [mu for mu, e in theta.items() if e is not None and math.isfinite(e.se) and e.se > 0]
    rise = rise_of(fine)
    bimodal_points = [mu for mu, runs in fine.items() if len(runs) >= 4 and
                      transition.bimodality([r["theta"].mean for r in runs], 0, BIMODAL_DRAWS).bimodal]
    areas = {label: over_seeds([lp.area for lp in items]) for label, items in loops.items()}
    path_sweep, path_loops = ctx.figure("mu_pw_transition.png"), ctx.figure("mu_pw_hysteresis.png")
    figure_sweep(fine, wide, rise, path_sweep)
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
        "*Bistability*: per run, θ over the window cut into blocks of 10 τ_θ (its own integrated autocorrelation "
        "time); at each point the statistic sums, over the run means and over each run's block means (runs with "
        "at least 4 blocks), 2 log of the likelihood ratio of two equal-variance Gaussian groups (the best split "
        "of the sorted values, each group of 2 or more) against one; p from "
        f"{transition.BISTABLE_DRAWS} draws of the one-state null; *bistable*: rejected by Holm's rule at 1 % "
        "over the points (P(any point flagged | one state everywhere) ≤ 1 %).",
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
            "continuous transition shrinks with the ramp rate. The extrapolation to rate 0 (area = a0 + b·rate, "
            f"least squares over the seeds) uses the area above μ_pw = {STATIC_ONSET} only, where the carried "
            "walls can relax a heap; below it the heap is frozen (next paragraph), which is no coexistence.",
            table(["ramp (per cm of travel)", "seeds", "loop area"], rows),
            frozen_heap_text(loops),
            f"Halving the ramp rate, the loop area: {loop_call(areas)} ('persists': the slow loop is shown above half "
            "the fast one, one-sided t at 2.5 %; 'shrinks': shown below the fast one).",
            f"![hysteresis loops]({ctx.link(path_loops)})"]
    rises = {w: r for w, r in ((box_width(fine), rise), (box_width(wide), rise_of(wide))) if r is not None}
    trend, no_trend = loop_trend_of(loops)
    fits, no_fits = size_fits_of(rises)
    if wide:
        rows = [[f"{mu:.1f}", str(len(runs)), fmt(over_seeds([r["theta"].mean for r in runs]), unit="°"),
                 fmt(theta.get(mu), unit="°")] for mu, runs in wide.items()]
        parts += ["**Finite size**: the same sweep in a box twice as wide (W = 6, n = 300: the same layer depth), "
                  "6 cm of travel, window 3–6 cm.",
                  table(["μ_pw", "seeds (W = 6)", "⟨θ⟩ W = 6", "⟨θ⟩ W = 3"], rows)]
    parts.append(size_text(fits, no_fits))
    got = order.order_answer(rise, {mu: b.p_value for mu, b in bistable.items()}, trend, fits)
    parts += [answer_text(got, len(bistable), trend, no_trend),
              f"Former rule (a bimodality test at 5 % per point without correction, two ramp rates; its simulated "
              f"rates, tests/test_transition_order.py: a continuous ramp called continuous 35 %, a bistable one first "
              f"order 58 %): {former_answer(rise, bimodal_points, loop_call(areas))}. Bimodal points: "
              f"{', '.join(f'{m:.1f}' for m in bimodal_points) or 'none'}."]
    return "\n\n".join(parts)


def box_width(data: dict) -> float | None:
    """The box width (cm) of a sweep's runs ({μ_pw: [run observables]}), None without runs."""
    widths = {r["box_width"] for runs in data.values() for r in runs}
    return widths.pop() if len(widths) == 1 else None


def size_text(fits: dict | None, why: str) -> str:
    """The finite-size fits in words: onset and plateau against 1/W (their wide-box limits), the width's
    exponent λ (w ∝ W^λ), or why there are none."""
    if fits is None:
        return f"**Finite-size fits**: none ({why}; a box's rise needs 5 points with errors)."
    on, lw, pl = fits["onset"], fits["log_width"], fits["plateau"]
    return ("**Finite-size fits** (per box the rise fit's onset, ln w and plateau with their errors, weighted "
            f"against W = {', '.join(f'{w:g}' for w in on.widths)}): onset → {on.intercept:.2f} ± "
            f"{on.intercept_se:.2f} as 1/W → 0; plateau → {pl.intercept:.1f} ± {pl.intercept_se:.1f}°; width "
            f"w ∝ W^λ with λ = {lw.slope:.2f} ± {lw.slope_se:.2f}: {order.size_reading(fits)}.")


def answer_text(got: order.OrderAnswer, tested: int, trend: transition.LoopTrend | None, why: str) -> str:
    """The answer of :func:`compare.studies.shared.order.order_answer` with what each reading said; ``tested``:
    the points the bistability test ran on."""
    loop = (f"a0 = {trend.a0:.1f} ± {trend.se:.1f} (ν = {trend.dof:.0f}) at rates "
            f"{', '.join(f'{r:g}' for r in trend.rates)}: {got.loop}" if trend is not None else f"none ({why})")
    return (f"**Answer**: **{got.word}**. Bistable points (Holm at 1 % over {tested} points): "
            f"{', '.join(f'{m:.1f}' for m in got.bistable) or 'none'}; loop area above μ_pw = {STATIC_ONSET} "
            f"extrapolated to rate 0: {loop}; finite size: {got.size}; a jump "
            f"{'excluded' if got.jump_excluded else 'not excluded' if got.jump_excluded is False else 'not fitted'}. "
            "Rule and operating characteristic: compare/studies/shared/order.py; the runs the full answer needs: "
            "this module's docstring.")
