"""Sweep results: collection of the complete runs of every point, the results table (CSV, NPZ, text) and a plot.

Collection (:func:`collect`): per point, over its seeds: ⟨θ⟩ of each seed (over the scene's analysis window,
:func:`compare.observables.summary.heap_estimate`), the mean over seeds and its standard error from the seed
spread (:func:`~compare.observables.stats.seed_mean` without its options; NaN with one seed, then
``theta_block_se``, the within-run blocked errors combined, :func:`~compare.observables.stats.own_se`, is the
only error there is); for vibrated scenes c_down − c_up and the net right-wall shear f_s
(:func:`compare.observables.summary.vibration_cycles`, over the complete cycles of the analysis window), each a
seed mean. :func:`write_results` writes one row per point as ``STEM.csv`` and
``STEM.npz``; :func:`plot_results` plots ⟨θ⟩ against the first parameter of the point labels, one line per
value of the others, one panel per sweep. Parameters are read from labels ``name=value,...``.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.execution.jobs import Report
from compare.execution.sweep_jobs import Sweep, say
from reference.scenes.drive import drive_frequency


def label_params(label: str) -> dict:
    """``'Gamma=2,f=20'`` → {'Gamma': 2.0, 'f': 20.0}; parts that are not ``name=number`` are skipped."""
    params = {}
    for part in label.split(","):
        name, _, value = part.partition("=")
        try:
            params[name.strip()] = float(value)
        except ValueError:
            continue
    return params


def seed_values(meta: dict, series: dict) -> dict:
    """One run's numbers: theta (Estimate of ⟨θ⟩ over the scene's window) and, vibrated, c_dmu and fs_net."""
    from compare.observables import summary
    scene = meta["scene"]
    out = {"theta": summary.heap_estimate(series, scene)}
    if drive_frequency(scene) is not None and np.all(np.isfinite(series["phase"])):
        try:
            vib = summary.vibration_cycles(series, scene)
            out["c_dmu"], out["fs_net"] = vib["c_down_minus_up"], vib["fs_net"]
        except (ValueError, IndexError) as err:
            say(f"vibration summary unavailable: {err}")
    return out


@dataclass
class PointResult:
    """One point of a sweep over its seeds: ⟨θ⟩ in degrees (Estimates), c_down − c_up, f_s in dyn; the run
    directories of its seeds, complete or not."""

    sweep: str
    point: int
    label: str
    params: dict
    engine: str
    law: str
    n_seeds: int
    n_done: int
    theta: object            # stats.Estimate over seeds
    theta_seeds: list        # each complete seed's own ⟨θ⟩, deg
    theta_block_se: float    # within-run blocked errors combined, sqrt(sum se_i^2) / n (stats.own_se)
    window: tuple | None     # (first, last) step of the θ average (the seeds' common window, else None)
    c_dmu: object | None
    fs_net: object | None
    status: str
    run_dirs: list


def collect(sweep: Sweep, root, report: Report | None = None) -> list[PointResult]:
    """One :class:`PointResult` per point, from the complete run directories under ``root``."""
    from compare.observables import stats
    from reference.outputs import RunIncomplete, load_run
    root = Path(root)
    failed = {o.job for o in (report.failed if report else [])}
    results = []
    for name, index, label in sweep.points():
        point_jobs = sweep.jobs_of(name, index)
        values, dirs = [], []
        for job in point_jobs:
            d = job.run_dir(root)
            dirs.append(str(d))
            try:
                values.append(seed_values(*load_run(d)))
            except RunIncomplete:
                continue
        n = len(values)
        theta = stats.seed_mean([v["theta"] for v in values])

        def mean_of(key):
            items = [v[key] for v in values if key in v]
            return stats.seed_mean(items) if items else None

        if n == len(point_jobs):
            status = "complete"
        elif any(j in failed for j in point_jobs):
            status = f"failed ({len(point_jobs) - n} of {len(point_jobs)} runs)"
        else:
            status = f"incomplete ({n}/{len(point_jobs)})"
        results.append(PointResult(Path(name).stem, index, label, label_params(label), sweep.engine,
                                   point_jobs[0].law, len(point_jobs), n, theta,
                                   [v["theta"].mean for v in values], stats.own_se([v["theta"] for v in values]),
                                   theta.window, mean_of("c_dmu"), mean_of("fs_net"), status, dirs))
    return results


def result_columns(results: list[PointResult]) -> dict:
    """Column name → list of values (one per point): the results table."""
    names = list(dict.fromkeys(k for r in results for k in r.params))
    est = lambda e, attr: (getattr(e, attr) if e is not None else math.nan)  # noqa: E731
    cols = {"sweep": [r.sweep for r in results], "point": [r.point for r in results],
            "label": [r.label for r in results]}
    for name in names:
        cols[f"param_{name}"] = [r.params.get(name, math.nan) for r in results]
    cols.update({
        "engine": [r.engine for r in results], "law": [r.law for r in results],
        "n_seeds": [r.n_seeds for r in results], "n_done": [r.n_done for r in results],
        "theta_mean_deg": [r.theta.mean for r in results], "theta_se_deg": [r.theta.se for r in results],
        "theta_block_se_deg": [r.theta_block_se for r in results],
        "theta_seeds_deg": [";".join(f"{t:.4g}" for t in r.theta_seeds) for r in results],
        "window_first_step": [r.window[0] if r.window else math.nan for r in results],
        "window_last_step": [r.window[1] if r.window else math.nan for r in results],
        "c_down_minus_up": [est(r.c_dmu, "mean") for r in results],
        "c_down_minus_up_se": [est(r.c_dmu, "se") for r in results],
        "fs_net_dyn": [est(r.fs_net, "mean") for r in results],
        "fs_net_se_dyn": [est(r.fs_net, "se") for r in results],
        "status": [r.status for r in results], "run_dirs": [";".join(r.run_dirs) for r in results]})
    return cols


def write_results(results: list[PointResult], stem) -> tuple[Path, Path]:
    """Write ``stem.csv`` and ``stem.npz`` (the same columns; NPZ strings as unicode arrays)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    cols = result_columns(results)
    csv_path, npz_path = stem.with_suffix(".csv"), stem.with_suffix(".npz")
    tmp = csv_path.with_name(csv_path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for k in range(len(results)):
            writer.writerow([format_cell(cols[c][k]) for c in cols])
    tmp.replace(csv_path)
    arrays = {c: np.array(v) for c, v in cols.items()}
    tmp = npz_path.with_name(npz_path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(npz_path)
    return csv_path, npz_path


def format_cell(value) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return str(value)


LABEL_UNITS = {"Gamma": "dimensionless", "f": "Hz", "mu_pw": "dimensionless", "mu_pp": "dimensionless",
               "v_s": "cm/s", "dt": "s"}  # the units of the label parameters of the project's sweep files


def axis_label(name: str | None) -> str:
    """A label parameter with its unit (:data:`LABEL_UNITS`; else the unit of the sweep file's values)."""
    if name is None:
        return "point (index in the sweep file)"
    return f"{name} ({LABEL_UNITS.get(name, 'in the unit of the sweep file')})"


def plot_results(results: list[PointResult], path, x: str | None = None, title: str = "") -> Path | None:
    """⟨θ⟩ (± 1 s.e. over the seeds, else the one seed's within-run blocked s.e.) vs the parameter ``x``
    (default: the first label parameter that varies), one line per value of the other varying parameters, one
    panel per sweep; each line's legend says what its bars are and on how many seeds they rest."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from compare.plotting import ONE_RUN_BLOCKS, seed_errorbar
    sweeps = list(dict.fromkeys(r.sweep for r in results))
    fig, axes = plt.subplots(1, len(sweeps), figsize=(5.2 * len(sweeps), 4.0), sharey=True, squeeze=False)
    for ax, name in zip(axes[0], sweeps):
        rows = [r for r in results if r.sweep == name]
        varying = [k for k in dict.fromkeys(k for r in rows for k in r.params)
                   if len({r.params.get(k) for r in rows}) > 1]
        xname = x if x in varying else (varying[0] if varying else None)
        others = [k for k in varying if k != xname]
        groups: dict = {}
        for k, r in enumerate(rows):
            key = tuple((o, r.params.get(o)) for o in others)
            groups.setdefault(key, []).append((r.params.get(xname, k) if xname else k, r))
        for colour, (key, members) in enumerate(groups.items()):
            members = sorted((m for m in members if m[1].n_done), key=lambda m: m[0])  # a point with no seed: no mark
            if not members:
                continue
            xs = np.array([m[0] for m in members], float)
            ys = np.array([m[1].theta.mean for m in members], float)
            se = np.array([m[1].theta.se if np.isfinite(m[1].theta.se) else m[1].theta_block_se for m in members])
            text = ", ".join(f"{o} = {v:g}" for o, v in key) or name
            c = f"C{colour % 10}"
            seed_errorbar(ax, xs, ys, se, [m[1].n_done for m in members], text, one=ONE_RUN_BLOCKS, color=c)
            partial = np.array([m[1].n_done < m[1].n_seeds for m in members])
            if partial.any():  # seeds missing: hollow squares around the points
                ax.plot(xs[partial], ys[partial], "s", ms=9, mfc="none", mec=c, zorder=3)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(axis_label(xname))
        ax.set_title(name, fontsize=10)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("⟨θ⟩ (deg)")
    if title:
        fig.suptitle(title + "   (hollow square: seeds missing)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def format_results(results: list[PointResult]) -> str:
    """The results as a fixed-width text table (stdout)."""
    lines = [f"{'sweep':24s} {'label':18s} {'seeds':>5s} {'<theta> deg':>16s} {'c_down-c_up':>16s} "
             f"{'f_s net dyn':>18s}  status"]
    for r in results:
        def pm(e, fmt):
            if e is None or not np.isfinite(e.mean):
                return "-"
            return f"{e.mean:{fmt}} ± {e.se:{fmt}}" if np.isfinite(e.se) else f"{e.mean:{fmt}}"
        theta = pm(r.theta, ".2f") if r.n_done > 1 or not r.n_done else \
            f"{r.theta.mean:.2f} (±{r.theta_block_se:.2f}b)"
        lines.append(f"{r.sweep:24s} {r.label:18s} {r.n_done:>2d}/{r.n_seeds:<2d} {theta:>16s} "
                     f"{pm(r.c_dmu, '.3f'):>16s} {pm(r.fs_net, '.1f'):>18s}  {r.status}")
    return "\n".join(lines)

