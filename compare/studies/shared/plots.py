"""Figures shared by the studies (matplotlib, Agg): configurations side by side, θ(t), ⟨θ⟩ against a parameter."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from compare.crossval.figures import COLOURS, PHASE_AXIS, draw_configuration  # noqa: E402
from compare.plotting import ONE_RUN_BLOCKS, per_seed_text, seed_errorbar  # noqa: E402

from .common import final_snapshot  # noqa: E402


def finish(fig, path, legend_axes=()) -> None:
    """Legends on ``legend_axes`` (small type), tight layout, save at 120 dpi and close."""
    for ax in legend_axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def configurations(panels: list[tuple[str, dict, dict]], path, arrows: list | None = None) -> None:
    """Final configurations drawn to scale, one panel per (title, scene, series); optional displacement arrows
    per panel: (start (N, 2), displacement (N, 2)) or None."""
    width = max(float(s["wall_pos"][0, 1, 0] - s["wall_pos"][0, 0, 0]) for _, _, s in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(min(4.5, 1.3 * width + 1.2) * len(panels), 3.6),
                             squeeze=False)
    for k, (ax, (title, scene, s)) in enumerate(zip(axes[0], panels)):
        pos, wall_pos, theta = final_snapshot(s, scene)
        draw_configuration(ax, pos, s["radius"], wall_pos, f"{title}\nstep {int(s['snap_step'][-1])}, θ = {theta:.1f}°")
        if arrows and arrows[k] is not None:
            start, d = arrows[k]
            ax.quiver(start[:, 0], start[:, 1], d[:, 0], d[:, 1], angles="xy", scale_units="xy", scale=1,
                      color="tab:red", width=0.003, headwidth=3)
    axes[0][0].set_ylabel("y (cm)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def estimates_against(x_label: str, lines: dict[str, tuple[list, list, list]], path, paper: dict | None = None,
                      log_x: bool = False) -> None:
    """⟨θ⟩ ± SE against a parameter: lines maps a label to (x values, Estimates or None, seeds of each point);
    the Estimates are :func:`~.common.over_seeds` seed means (one seed: its own blocked time-average error)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for k, (colour, (label, (xs, ests, seeds))) in enumerate(zip(COLOURS, lines.items())):
        pts = [(x, e, n) for x, e, n in zip(xs, ests, seeds) if e is not None]
        if not pts:
            continue
        x = np.array([p[0] for p in pts]) * (1 + 0.012 * (k - 1))  # small offsets keep error bars apart
        seed_errorbar(ax, x, [p[1].mean for p in pts], [p[1].se for p in pts], [p[2] for p in pts], label,
                      one=ONE_RUN_BLOCKS, ms=4, color=colour)
    if paper:
        ax.plot(list(paper), list(paper.values()), "k*", ms=10, label="paper (quoted)")
    ax.axhline(0, color="k", lw=0.5)
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(x_label)
    ax.set_ylabel("⟨θ⟩ (deg)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def estimates_figure(ctx, name: str, alt: str, x_label: str, lines: dict[str, tuple[list, list, list]],
                     paper: dict | None = None, log_x: bool = False) -> str:
    """:func:`estimates_against` written to ``ctx.figure(name)``; returns its markdown image line (``alt`` text)."""
    path = ctx.figure(name)
    estimates_against(x_label, lines, path, paper, log_x)
    return f"![{alt}]({ctx.link(path)})"


def phase_panels(curves: dict[str, dict], path) -> None:
    """c(φ) and f_s(φ) of one run per label, mean ± 1 s.e. over its cycles; curves maps a label (naming the run's
    seed) to {"c": PhaseProfile, "fs": PhaseProfile}."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for i, (colour, (label, profiles)) in enumerate(zip(COLOURS, curves.items())):
        for ax, key in zip(axes, ("c", "fs")):
            p = profiles[key]
            shift = (i - 0.5 * (len(curves) - 1)) * 0.006
            seed_errorbar(ax, p.centres + shift, p.mean, p.se, np.full(len(p.centres), len(p.cycles)), label,
                          "cycle", fmt="o-", ms=3, lw=1, capsize=2, color=colour)
    for ax, ylabel in zip(axes, ("c(φ) (contacts per particle)", "f_s(φ): right wall, vertical (dyn)")):
        ax.axvspan(0.25, 0.75, color="0.92", zorder=0)
        ax.set_xlabel(PHASE_AXIS)
        ax.set_ylabel(ylabel)
    axes[1].axhline(0, color="k", lw=0.5)
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def per_cycle_panels(sets: dict, path) -> None:
    """Stroboscopic θ and centre-minus-wall height against the cycle number: one column per engine (shared
    axes), one colour per seed. sets: label -> list of (seed, :class:`compare.observables.heap.Stroboscopic`)."""
    fig, axes = plt.subplots(2, len(sets), figsize=(3.6 * len(sets) + 0.6, 5.0), sharex=True, sharey="row",
                             squeeze=False)
    for j, (label, runs) in enumerate(sets.items()):
        for k, (seed, strobe) in enumerate(runs):
            colour = COLOURS[k % len(COLOURS)]
            axes[0][j].plot(strobe.cycles, strobe.theta, "o-", ms=2, lw=0.8, color=colour, label=f"seed {seed}")
            axes[1][j].plot(strobe.cycles, strobe.height, "o-", ms=2, lw=0.8, color=colour)
        axes[0][j].set_title(label, fontsize=8)
        axes[0][j].axhline(0, color="k", lw=0.5)
        axes[1][j].axhline(0, color="k", lw=0.5)
        axes[1][j].set_xlabel("cycle (plate periods since the start)")
        axes[0][j].legend(fontsize=6, title=per_seed_text(len(runs)), title_fontsize=6)
    axes[0][0].set_ylabel("stroboscopic θ (deg)")
    axes[1][0].set_ylabel("centre − wall height (cm)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def movie(path, label: str, meta: dict, series: dict, every: int = 1, trails: int = 0) -> None:
    """A GIF of one run's snapshots (already truncated to the part to show) via :mod:`compare.viewers.movie`,
    at the resolution its rule picks for the smallest disc (:func:`compare.viewers.movie.movie_dpi`)."""
    from compare.viewers.export import snapshot_times, wall_top
    from compare.viewers.movie import Panel, write_movie
    from compare.observables.heap import snapshot_walls
    panel = Panel(label, meta["scene"], series["snap_step"], snapshot_times(series), series["snap_pos"],
                  series["radius"], snapshot_walls(series), wall_top(series), series["wall_pos"][0])
    write_movie([panel], path, every=every, trails=trails, fps=8.0)
