"""What every figure of ``compare`` says the same way: what its error bars are and how many seeds each point
rests on, so that a figure read away from its report still says it.

Wording: "mean ± 1 s.e. over n = 8 seeds" (the seed mean of :func:`compare.observables.stats.seed_mean`, its
standard error from the seeds' spread); "n = 2–8 seeds" with "n=k" beside each point when points rest on
different numbers; a point without an error (one seed, no spread) is drawn with an open marker and no bar, and
its legend says so. Curves drawn one per seed carry :func:`per_seed_text` instead. The caller makes the axes
and chooses the backend (Agg); nothing here draws a figure of its own.
"""
from __future__ import annotations

import numpy as np

ONE_RUN_BLOCKS = "± 1 s.e. of its time average (blocks)"  # what the bar of a one-seed ⟨θ⟩ point is instead
LEGEND_LINE = 60  # characters: a longer legend entry puts its error text on a second line


def count_text(counts, noun: str = "seed") -> str:
    """'n = 8 seeds' when every point rests on as many, 'n = 2–8 seeds' when they differ ('n = 1 seed');
    counts: one number per point (seeds, cycles, pairs: ``noun``)."""
    values = sorted({int(c) for c in counts})
    span = f"{values[0]}" if len(values) == 1 else f"{values[0]}–{values[-1]}"
    return f"n = {span} {noun}{'' if values[-1] == 1 else 's'}"


def error_text(counts, noun: str = "seed", one: str | None = None) -> str:
    """What the bars of points resting on ``counts`` are: 'mean ± 1 s.e. over n = 8 seeds'; where some point
    rests on a single one, what its bar is instead (``one``, e.g. :data:`ONE_RUN_BLOCKS`) or, without ``one``,
    that it has none ('1 seed: no error bar (open marker)')."""
    counts = [int(c) for c in counts]
    many = [c for c in counts if c > 1]
    parts = [f"mean ± 1 s.e. over {count_text(many, noun)}"] if many else []
    if len(many) < len(counts):
        parts.append(f"1 {noun}: {one or 'no error bar (open marker)'}")
    return "; ".join(parts)


def per_seed_text(n: int | None = None, what: str = "line") -> str:
    """'one line per seed (n = 4 seeds), no error bars': for curves drawn run by run (n None: where each
    curve's label gives its group's seeds)."""
    return f"one {what} per seed{'' if n is None else f' ({count_text([n])})'}, no error bars"


def label_points(ax, x, y, texts, fontsize: float = 5.5) -> None:
    """Small text beside each point (x, y) in data units: its count ('n=3'), offset up and right."""
    for xi, yi, text in zip(x, y, texts):
        if np.isfinite(xi) and np.isfinite(yi):
            ax.annotate(text, (xi, yi), xytext=(3, 3), textcoords="offset points", fontsize=fontsize, alpha=0.8)


def seed_errorbar(ax, x, mean, se, counts, label: str, noun: str = "seed", one: str | None = None,
                  detail: str = "", annotate: bool | None = None, **style):
    """Points ``mean`` ± ``se`` (P,) at ``x`` (P,) with error bars, labelled '{label}: mean ± 1 s.e. over
    n = … seeds{detail}' (:func:`error_text`; on two lines beyond :data:`LEGEND_LINE` characters); counts (P,):
    the seeds (``noun``) behind each point.

    A point whose se is not finite has no bar and an open marker (and the label says so). ``annotate`` (default: when the counts
    differ) writes 'n=k' beside each point. style: passed to ``ax.errorbar`` (capsize 3 and, without a
    ``fmt``, marker "o" unless given). Returns the ErrorbarContainer: one data point per entry of x, an empty
    bar where there is none (no bars when no point has one)."""
    x, mean, se, counts = (np.asarray(v, float) for v in (x, mean, se, counts))
    style = {"capsize": 3, **({} if "fmt" in style else {"marker": "o"}), **style}
    bare = ~np.isfinite(se)
    text = error_text(counts, noun, one) + detail
    if bare.any() and (one is not None or (counts[bare] > 1).any()):  # a bar error_text promised is missing
        text += "; open marker: no error bar"
    sep = ":\n" if len(label) + len(text) > LEGEND_LINE else ": "
    yerr = None if bare.all() else np.where(bare, np.nan, se)  # no bar at all: none (all-NaN bars warn)
    container = ax.errorbar(x, mean, yerr=yerr, label=label + sep + text, **style)
    if bare.any():
        line = container.lines[0]
        ax.plot(x[bare], mean[bare], linestyle="none", marker=line.get_marker(), mfc="white",
                mec=line.get_color(), ms=line.get_markersize(), zorder=3)
    if len(set(counts.tolist())) > 1 if annotate is None else annotate:
        label_points(ax, x, mean, [f"n={int(c)}" for c in counts])
    return container
