"""The slow drift of the sheared heap: long runs at v_s = 0.2 (Fig. 1a's scene), θ(t) against the jamming of
the wall columns, the jammed and moving episodes, and the shear-history and mass options.

Runs (reference Eq. (1) + Gear, batched): ``drift-shear``, 40 cm of travel (4 000 000 steps, 200 s), 4 seeds,
shear_history = total and truncated; ``drift-shear-sphere``, mass = sphere at dt = 2e-5 (at dt = 5e-5 it blows
up), 10 cm, 2 seeds.
"""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from compare.crossval import decision as dc  # noqa: E402
from compare.crossval.figures import COLOURS  # noqa: E402
from compare.observables import diagnostics, heap, transition  # noqa: E402
from compare.observables.stats import Estimate  # noqa: E402
from compare.plotting import count_text, per_seed_text  # noqa: E402
from reference.scenes.drive import steps_per_cm  # noqa: E402

from .shared.common import Context, effect, fmt, grouped, job, over_seeds, table  # noqa: E402
from .shared.plan import Plan, Runs  # noqa: E402
from .shared.plots import finish  # noqa: E402
from .shared.sweeps import points  # noqa: E402

TITLE = "The slow drift of the sheared heap: long runs, jamming of the wall columns, options"
SWEEPS = ("drift-shear", "drift-shear-sphere")
QUICK = {"run.travel": 0.6, "observables.transient_travel": 0.2}
BLOCK_CM = 1.0            # θ and the jam fraction are compared over blocks of this much travel
# windows in cm of travel: after the build-up (3 cm) to the end of the sphere-mass runs, then the rest of the
# long runs, and their second half (a stationary state shows no drift there)
WINDOWS = {"early": (3.0, 10.0), "middle": (10.0, 20.0), "late": (20.0, 40.0)}
EARLY_CM, LATE_CM = WINDOWS["early"], WINDOWS["late"]
WALLS = ("left", "right")


def run_points(quick: bool) -> list[dict]:
    runs = [r for sweep in SWEEPS for r in points(sweep, "reference", False, ())]
    if quick:
        runs = [dict(r, overrides={**r["overrides"], **QUICK}) for r in runs if r["seed"] == 1]
    return runs


def plan(quick: bool) -> Plan:
    """The runs keyed by their options label, the seeds of a label in order."""
    return Plan.of((r["label"], job("reference", r["scene"], r["seed"], r["overrides"], r["label"]))
                   for r in run_points(quick))


def episodes(jammed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (in intervals) of the runs of consecutive jammed and of moving intervals: (jammed (J,),
    moving (M,)); jammed (n,) bool."""
    if len(jammed) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    change = np.flatnonzero(np.diff(jammed.astype(int))) + 1
    starts = np.concatenate(([0], change))
    lengths = np.diff(np.concatenate((starts, [len(jammed)])))
    state = jammed[starts]
    return lengths[state], lengths[~state]


def analyse_run(series: dict, scene: dict) -> dict:
    """θ(travel), per-1-cm blocks of θ and of each wall column's jam fraction, the episodes, and the window
    means of θ (degrees; travel in cm)."""
    per_cm = steps_per_cm(scene)
    steps, theta = heap.theta_series(series, scene)
    travel = steps / per_cm
    end = travel[-1]
    edges = np.arange(0.0, end + 1e-9, BLOCK_CM)
    out = {"travel": travel, "theta": theta, "block_centres": 0.5 * (edges[1:] + edges[:-1]),
           "theta_blocks": transition.binned_means(travel, theta, edges), "end_cm": end}
    interval_cm = scene["run"]["snapshot_every"] / per_cm
    for index, name in enumerate(WALLS):
        ratios = diagnostics.carried_ratios(series, index)
        mid = (series["snap_step"][:-1] + series["snap_step"][1:]) / 2 / per_cm
        finite = np.isfinite(ratios)
        jammed = ratios < diagnostics.JAM_RATIO
        out[f"jam_blocks_{name}"] = transition.binned_means(mid[finite], jammed[finite].astype(float), edges)
        after = finite & (mid >= EARLY_CM[0])
        j, m = episodes(jammed[after])
        out[f"episodes_{name}"] = (j * interval_cm, m * interval_cm)
        out[f"jam_{name}"] = float(np.mean(jammed[after])) if after.any() else math.nan
    _, theta_material = heap.theta_series(series, scene, "material")
    for key, (a, b) in WINDOWS.items():
        inside = (travel >= a) & (travel <= b)
        if inside.sum() >= 8 and travel[-1] >= b - 1e-6:
            out[key] = float(np.mean(theta[inside]))
            out[f"drift_{key}"] = diagnostics.drift(travel[inside], theta[inside])
            out[f"material_{key}"] = float(np.mean(theta_material[inside]))
            out[f"material_drift_{key}"] = diagnostics.drift(travel[inside], theta_material[inside])
    return out


def correlation(runs: list[dict], wall: str) -> tuple[float, int]:
    """Pearson r between the 1-cm blocks of θ and of a wall column's jam fraction after the build-up, pooled
    over runs (each run's blocks centred on its own means), and the number of blocks."""
    xs, ys = [], []
    for r in runs:
        keep = (r["block_centres"] >= EARLY_CM[0]) & np.isfinite(r["theta_blocks"]) & \
            np.isfinite(r[f"jam_blocks_{wall}"])
        if keep.sum() >= 3:
            xs.append(r["theta_blocks"][keep] - r["theta_blocks"][keep].mean())
            ys.append(r[f"jam_blocks_{wall}"][keep] - r[f"jam_blocks_{wall}"][keep].mean())
    if not xs:
        return math.nan, 0
    x, y = np.concatenate(xs), np.concatenate(ys)
    denom = math.sqrt(float(np.sum(x * x) * np.sum(y * y)))
    return (float(np.sum(x * y)) / denom if denom > 0 else math.nan), len(x)


def drift_estimate(runs: list[dict], key: str, prefix: str = "") -> Estimate | None:
    """Seed mean of the drift slopes (deg per cm of travel) in a window; prefix "material_" for the material
    surface."""
    return over_seeds([r[f"{prefix}drift_{key}"].slope for r in runs if f"{prefix}drift_{key}" in r])


def correlation_se(r: float, n: int) -> float:
    """Standard error of a Pearson r from n pairs (Fisher's z, taken back to r): (1 − r²)/√(n − 3)."""
    return (1 - r * r) / math.sqrt(n - 3) if n > 3 and math.isfinite(r) else math.nan


def figure(groups: dict, path) -> None:
    """1-cm block means of θ of every run (one colour per options group) and the left column's jam fraction of
    the first group's runs (one colour per seed), against travel; no error bars (runs drawn one by one)."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    first = next(iter(groups))
    for colour, (label, runs) in zip(COLOURS, groups.items()):
        for k, r in enumerate(runs):
            axes[0].plot(r["block_centres"], r["theta_blocks"], "-", color=colour, lw=1,
                         alpha=0.8, label=f"{label} ({count_text([len(runs)])})" if k == 0 else None)
            if label == first:
                axes[1].plot(r["block_centres"], r["jam_blocks_left"], "-", color=COLOURS[k % len(COLOURS)], lw=1,
                             label=f"left (down) wall, seed {k + 1}")
    axes[0].set_ylabel("θ, 1-cm block means (deg)")
    axes[0].legend(fontsize=7, title=per_seed_text(), title_fontsize=7)
    axes[1].set_ylabel("jam fraction, left column (dimensionless)")
    axes[1].set_xlabel("sidewall travel (cm)")
    axes[1].legend(fontsize=7, title=f"{first}: {per_seed_text(len(groups[first]))}", title_fontsize=7)
    for ax in axes:
        ax.axvspan(*LATE_CM, color="0.92", zorder=0)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def figure_episodes(runs: list[dict], path) -> None:
    """Histogram of the left column's jammed and moving episode lengths, pooled over the runs (counts, no error
    bars)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    bins = np.logspace(-3, 1.5, 28)
    for colour, (which, name) in zip(COLOURS, ((0, "jammed"), (1, "moving"))):
        lengths = np.concatenate([r["episodes_left"][which] for r in runs]) if runs else np.zeros(0)
        if len(lengths):
            ax.hist(lengths, bins=bins, histtype="step", color=colour, label=f"{name} episodes, left column")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("episode length (cm of wall travel)")
    ax.set_ylabel(f"count (episodes pooled over {count_text([len(runs)])}; no error bars)")
    finish(fig, path, (ax,))


def analyse(ctx: Context, runs: Runs) -> str:
    groups = grouped(runs, analyse_run)
    if not groups:
        return "No run of the drift study is complete."
    rows = []
    for label, runs in groups.items():
        r_left, n_left = correlation(runs, "left")
        r_right, _ = correlation(runs, "right")
        jam_left = over_seeds([r["jam_left"] for r in runs])
        jam_right = over_seeds([r["jam_right"] for r in runs])
        windows = [cell for key in WINDOWS for cell in (fmt(over_seeds([r[key] for r in runs if key in r]), unit="°"),
                                                        fmt(drift_estimate(runs, key), 2))]
        rows.append([label, str(len(runs)), f"{min(r['end_cm'] for r in runs):.0f}", *windows, fmt(jam_left, 2),
                     fmt(jam_right, 2), f"{r_left:+.2f} ± {correlation_se(r_left, n_left):.2f} / "
                                        f"{r_right:+.2f} ± {correlation_se(r_right, n_left):.2f} ({n_left} blocks)"])
    path, path_ep = ctx.figure("shear_drift.png"), ctx.figure("shear_drift_episodes.png")
    figure(groups, path)
    base = next(iter(groups.values()))
    figure_episodes(base, path_ep)
    ep = [np.concatenate([r["episodes_left"][k] for r in base]) for k in (0, 1)]
    ep_text = ", ".join(f"{name}: {len(e)} episodes, median {np.median(e):.3f} cm, longest {e.max():.2f} cm"
                        for name, e in zip(("jammed", "moving"), ep) if len(e))
    late, late_material = drift_estimate(base, "late"), drift_estimate(base, "late", "material_")
    level = over_seeds([r["late"] for r in base if "late" in r])
    level_material = over_seeds([r["material_late"] for r in base if "material_late" in r])
    stationary = all(d is not None and dc.zero_p_value(effect(d)) > 2 * dc.ALPHA_SIGN for d in (late, late_material))
    reach = dc.t_quantile(1 - dc.ALPHA_SIGN, late.degrees) * late.se if late is not None else math.nan
    span = LATE_CM[1] - LATE_CM[0]
    return "\n\n".join([
        "Windows in cm of sidewall travel "
        "(at v_s = 0.2 and dt = 5e-5: 100 000 steps and 5 s per cm; the sphere-mass runs at dt = 2e-5: 250 000 "
        "steps per cm, 10 cm only). Drift: slope of θ against travel (deg/cm, 8 block means per run, mean ± se over seeds). "
        "Jam fraction: share of the 500-step intervals in which the discs touching a wall move less than 10 % of "
        f"it, after 3 cm. Correlation: Pearson r of {BLOCK_CM:g}-cm block means of θ and of the left / right "
        "jam fraction (each run centred on its own means, pooled over seeds).",
        table(["options", "seeds", "travel (cm)",
               *[f"{word} {a:g}–{b:g} cm" for key, (a, b) in WINDOWS.items() for word in ("⟨θ⟩", "drift (°/cm)")],
               "jam fraction, left (down)", "jam fraction, right (up)", "r(θ, jam) left / right"], rows),
        f"![theta and jamming over 40 cm]({ctx.link(path)})",
        "Per seed, default options, ⟨θ⟩ over " + " / ".join(f"{a:g}–{b:g}" for a, b in WINDOWS.values()) + " cm: "
        + "; ".join(" / ".join(f"{r[k]:.1f}°" if k in r else "—" for k in WINDOWS) for r in base) + ".",
        f"Episodes of the left (downward) wall column, default options, after 3 cm: {ep_text}.",
        f"![episode lengths]({ctx.link(path_ep)})",
        "**Stationary state** (default options, late window, both surface estimators): drift "
        f"{fmt(late, 2)} °/cm (highest disc) and {fmt(late_material, 2)} °/cm (material surface); ⟨θ⟩ "
        f"{fmt(level, unit='°')} and {fmt(level_material, unit='°')}. " + (
            "Neither drifts (t-test over seeds, 5 % two-sided): the runs are consistent with a long-time "
            "stationary state at the ⟨θ⟩ above, with θ wandering in slow episodes around it; they could have shown "
            f"a drift of t se = {reach:.2f} °/cm ({reach * span:.1f}° over the {span:g} cm window), so a slower "
            "relaxation is not excluded." if stationary else
            "A drift (t-test over seeds, 5 % two-sided) remains in at least one estimator; no stationary value is "
            "claimed."),
    ])
