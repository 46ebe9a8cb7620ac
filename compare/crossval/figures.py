"""Figures of a cross-validation (matplotlib, Agg backend): configurations to scale, θ(t), c(φ) and f_s(φ).

Every function takes already-loaded runs or observables and writes one PNG, returning its path.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from compare.observables import heap  # noqa: E402
from compare.observables.windows import analysis_window  # noqa: E402
from compare.plotting import per_seed_text, seed_errorbar  # noqa: E402
from reference.scenes.drive import drive_frequency, wall_speed  # noqa: E402

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
PHASE_AXIS = "phase φ (cycles; plate y_b = A sin 2πφ)\nshaded: plate moving down"  # x label of c(φ), f_s(φ)


def draw_configuration(ax, pos: np.ndarray, radius: np.ndarray, wall_pos: np.ndarray, title: str) -> None:
    """Discs as circles to scale (pos (N, 2), radius (N,) cm) and the three walls at wall_pos (3, 2)."""
    circles = [Circle((x, y), a) for (x, y), a in zip(pos, radius)]
    ax.add_collection(PatchCollection(circles, facecolor="0.75", edgecolor="k", linewidth=0.3))
    x_left, x_right, y_bottom = wall_pos[0][0], wall_pos[1][0], wall_pos[2][1]
    top = float(np.max(pos[:, 1] + radius)) + 0.3
    ax.plot([x_left, x_left], [y_bottom - 0.05, top], "k-", lw=2)
    ax.plot([x_right, x_right], [y_bottom - 0.05, top], "k-", lw=2)
    ax.plot([x_left, x_right], [y_bottom, y_bottom], "k-", lw=2)
    ax.set_xlim(x_left - 0.1, x_right + 0.1)
    ax.set_ylim(min(y_bottom, 0.0) - 0.1, top)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel("x (cm)")


def as_meta_series(run) -> tuple[dict, dict]:
    """(meta, series) of a :class:`compare.observables.runs.Run` or of a (meta, series) pair."""
    return (run.meta, run.series) if hasattr(run, "series") else run


def configurations(runs: list, labels: list[str], path: Path) -> Path:
    """Final snapshots of several runs side by side, each drawn to scale, with θ of that snapshot."""
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.2), squeeze=False)
    for ax, run, label in zip(axes[0], runs, labels):
        meta, s = as_meta_series(run)
        walls = heap.snapshot_walls(s)[-1]
        theta = heap.heap_angle(s["snap_pos"][-1], s["radius"], walls, meta["scene"])
        draw_configuration(ax, s["snap_pos"][-1], s["radius"], walls,
                           f"{label}\nstep {int(s['snap_step'][-1])}, θ = {theta:.1f}°")
    axes[0][0].set_ylabel("y (cm)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def drive_axis(ax, scene: dict) -> None:
    """A secondary x axis in cm of wall travel (shear) or cycles (vibration) over an axis in seconds."""
    v, f = wall_speed(scene), drive_frequency(scene)
    if v:
        ax.secondary_xaxis("top", functions=(lambda t: t * v, lambda d: d / v)).set_xlabel(
            "wall travel (cm)", fontsize=7)
    elif f:
        ax.secondary_xaxis("top", functions=(lambda t: t * f, lambda c: c / f)).set_xlabel("cycles", fontsize=7)


def heap_angle_series(sets: dict, path: Path) -> Path:
    """θ(t) of every run: one panel per set (engine) with shared axes, one colour per seed, time in seconds
    (wall travel or cycles on the top axis), the transient and the averaging window shaded and named.

    sets: label -> list of runs (:class:`compare.observables.runs.Run` or (meta, series) pairs).
    """
    fig, axes = plt.subplots(1, len(sets), figsize=(3.6 * len(sets) + 0.6, 3.4), sharex=True, sharey=True,
                             squeeze=False)
    for ax, (label, runs) in zip(axes[0], sets.items()):
        scene = None
        for k, run in enumerate(runs):
            meta, s = as_meta_series(run)
            scene = meta["scene"]
            steps, theta = heap.theta_series(s, scene)
            ax.plot(steps * scene["run"]["dt"], theta, color=COLOURS[k % len(COLOURS)], lw=0.8,
                    label=f"seed {meta.get('seed')}")
        if scene is not None:
            _, s = as_meta_series(runs[0])
            dt = scene["run"]["dt"]
            first, last = analysis_window(scene, int(s["step"][-1]))
            ax.axvspan(0, first * dt, color="0.92", zorder=0, label="transient")
            ax.axvspan(first * dt, last * dt, color="#fdf1d8", zorder=0, label="averaging window")
            drive_axis(ax, scene)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(label, fontsize=8)
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=6, title=per_seed_text(len(runs)), title_fontsize=6)
    axes[0][0].set_ylabel("heap angle θ (deg)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def phase_profiles(values: dict, path: Path) -> Path:
    """c(φ) and f_s(φ) with error bars, one series per set; values: label -> observables of the set
    (:class:`compare.crossval.comparison.Value`: a set of K >= 2 seeds has the seed mean ± its s.e., never less
    than the runs' own cycle errors combined; one run its mean ± 1 s.e. over its cycles)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for j, (key, ylabel) in enumerate((("c(phi)", "c(φ) (contacts/particle)"), ("f_s(phi)", "f_s(φ) (dyn)"))):
        ax = axes[j]
        for i, (colour, (label, obs)) in enumerate(zip(COLOURS, values.items())):
            if key not in obs:
                continue
            centres, mean, se = obs[key].profile
            shift = (i - 0.5 * (len(values) - 1)) * 0.006
            seeds = max(len(obs[key].per_run), 1)
            name, count, noun, detail = ((label, seeds, "seed", " (≥ their cycle errors combined)") if seeds > 1
                                         else (f"{label} (1 seed)", obs[key].n, "cycle", ""))
            seed_errorbar(ax, centres + shift, mean, se, np.full(len(centres), count), name, noun,
                          detail=detail, fmt="o-", ms=3, lw=1, capsize=2, color=colour)
        ax.set_xlabel(PHASE_AXIS)
        ax.set_ylabel(ylabel)
        ax.axvspan(0.25, 0.75, color="0.9", zorder=0)
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def finite(x) -> bool:
    return x is not None and math.isfinite(x)
