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

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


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


def configurations(runs: list, labels: list[str], path: Path) -> Path:
    """Final snapshots of several runs side by side, each drawn to scale."""
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.2), squeeze=False)
    for ax, run, label in zip(axes[0], runs, labels):
        s = run.series
        last_step = int(s["snap_step"][-1])
        k = int(np.searchsorted(s["step"], last_step))
        draw_configuration(ax, s["snap_pos"][-1], s["radius"], s["wall_pos"][min(k, len(s["step"]) - 1)],
                           f"{label}\nstep {last_step}, θ = {s['heap_angle'][min(k, len(s['step']) - 1)]:.1f}°")
    axes[0][0].set_ylabel("y (cm)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def heap_angle_series(sets: dict, path: Path, transient: int | None = None) -> Path:
    """θ(t) of every run of every set (one colour per set; seeds as thin lines), with the transient marked.

    sets: label -> list of series dicts (``step``, ``heap_angle``) or of objects with a ``series`` attribute.
    """
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for colour, (label, runs) in zip(COLOURS, sets.items()):
        for k, run in enumerate(runs):
            s = getattr(run, "series", run)
            ax.plot(s["step"], s["heap_angle"], color=colour, lw=0.8, alpha=0.8, label=label if k == 0 else None)
    if transient:
        ax.axvline(transient, color="k", ls=":", lw=1, label="end of transient")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("step")
    ax.set_ylabel("heap angle θ (deg)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def phase_profiles(values: dict, path: Path) -> Path:
    """c(φ) and f_s(φ) with error bars, one series per set; values: label -> observables of the set."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for j, (key, ylabel) in enumerate((("c(phi)", "c(φ) contacts/particle"), ("f_s(phi)", "f_s(φ) (dyn)"))):
        ax = axes[j]
        for i, (colour, (label, obs)) in enumerate(zip(COLOURS, values.items())):
            if key not in obs:
                continue
            centres, mean, se = obs[key].profile
            shift = (i - 0.5 * (len(values) - 1)) * 0.006
            ax.errorbar(centres + shift, mean, yerr=np.where(np.isfinite(se), se, 0.0), fmt="o-", ms=3, lw=1,
                        capsize=2, color=colour, label=label)
        ax.set_xlabel("phase φ (plate y_b = A sin 2πφ)")
        ax.set_ylabel(ylabel)
        ax.axvspan(0.25, 0.75, color="0.9", zorder=0)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def finite(x) -> bool:
    return x is not None and math.isfinite(x)
