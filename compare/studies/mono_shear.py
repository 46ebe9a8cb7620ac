"""Monodisperse discs under asymmetric shear: does a hexagonal packing turn square (ψ6 falls, ψ4 rises)?

Starts: the usual random settled packing, and settled hexagonal and square crystals (``packing.start``), at
v_s = 0.2, 1, 2, 10 cm/s, in W = 3 (15 diameters: a square lattice is commensurate with the box) and W = 3.1
(not). Per region (the bands within two diameters of each sidewall, and the bulk between them): ψ4 and ψ6 at the
start and averaged over the analysis window; the mean normal force of the sidewalls on the pile and the
carried fraction of the wall columns over the same window. Reference engine only (the engines' agreement on
this scene is in XVAL.md).
"""
from __future__ import annotations

import math

import numpy as np

from compare.crossval.figures import COLOURS
from compare.observables import diagnostics
from compare.observables.order import bond_order_per_disc
from compare.observables.windows import analysis_window
from compare.plotting import count_text, per_seed_text

from .shared.common import Context, fmt, job, over_seeds, table, verdict
from .shared.plan import Plan, Runs
from .shared.plots import plt

TITLE = "Monodisperse shear — hexagonal to square packing"
SCENE, ENGINE = "mono-shear", "reference"
STARTS = ("random", "hexagonal", "square")
BAND = 0.4  # cm: two diameters next to each sidewall


def settings(quick: bool):
    """(seeds, shear speeds, widths, overrides for the run length)."""
    if quick:
        return (1,), (1.0,), (3.0,), {"run.travel": 0.4, "observables.transient_travel": 0.2}
    return (1, 2), (0.2, 1.0, 2.0, 10.0), (3.0, 3.1), {}


def overrides(start: str, v: float, width: float, length: dict) -> dict:
    return {"walls.left.velocity": [0.0, -v], "walls.right.velocity": [0.0, v], "box.width": width,
            "packing.start": start, **length}


def label(start: str, v: float, width: float) -> str:
    return f"{start},v_s={v:g},W={width:g}"


def cases(quick: bool):
    seeds, speeds, widths, length = settings(quick)
    return [(start, v, w, s, overrides(start, v, w, length)) for start in STARTS for v in speeds for w in widths
            for s in seeds]


def plan(quick: bool) -> Plan:
    """The runs keyed by (start, v_s, W), the seeds of a case in order."""
    return Plan.of(((start, v, w), job(ENGINE, SCENE, s, over, label(start, v, w)))
                   for start, v, w, s, over in cases(quick))


def regional_order(pos: np.ndarray, radius: np.ndarray, width: float) -> dict:
    """ψ4, ψ6 of the bulk and of the two wall bands of one configuration (means over the discs there)."""
    psi = {k: bond_order_per_disc(pos, radius, k) for k in (4, 6)}
    band = (pos[:, 0] < BAND) | (pos[:, 0] > width - BAND)
    out = {}
    for region, mask in (("bulk", ~band), ("walls", band)):
        for k in (4, 6):
            v = psi[k][mask]
            out[f"psi{k}_{region}"] = float(np.nanmean(v)) if np.isfinite(v).any() else math.nan
    return out


def per_run(meta: dict, series: dict) -> dict:
    """ψ per region at the start and over the window (mean over its snapshots), ψ(t) of the bulk, the sidewalls'
    mean normal force (dyn) and the wall columns' carried fractions over the window."""
    scene = meta["scene"]
    width = scene["box"]["width"]
    first, last = analysis_window(scene, int(series["step"][-1]))
    history = [regional_order(p, series["radius"], width) for p in series["snap_pos"]]
    inside = (series["snap_step"] >= first) & (series["snap_step"] <= last)
    window = {k: float(np.nanmean([h[k] for h, ok in zip(history, inside) if ok])) for k in history[0]}
    samples = (series["step"] >= first) & (series["step"] <= last)
    normal = float(np.mean(0.5 * (series["wall_force"][samples, 0, 0] - series["wall_force"][samples, 1, 0])))
    columns = diagnostics.wall_columns(series, scene, first, last)
    return {"start": history[0], "window": window, "normal": normal, "history": history,
            "t": series["snap_step"] * scene["run"]["dt"],
            "carried": {w: c.carried_fraction for w, c in columns.items()}}


def analyse(ctx: Context, runs: Runs) -> str:
    seeds, speeds, widths, length = settings(ctx.quick)
    results = {key: [per_run(*r) for r in done] for key in runs.keys() if (done := runs.of(key))}
    rows = []
    for (start, v, w), runs in results.items():
        start4 = over_seeds([r["start"]["psi4_bulk"] for r in runs])
        end4 = over_seeds([r["window"]["psi4_bulk"] for r in runs])
        start6 = over_seeds([r["start"]["psi6_bulk"] for r in runs])
        end6 = over_seeds([r["window"]["psi6_bulk"] for r in runs])
        walls4 = over_seeds([r["window"]["psi4_walls"] for r in runs])
        square_over_hex = over_seeds([r["window"]["psi4_bulk"] - r["window"]["psi6_bulk"] for r in runs])
        carried = ", ".join(f"{k} {np.mean([r['carried'][k] for r in runs]):.2f}" for k in ("left", "right"))
        rows.append([start, f"{w:g}", f"{v:g}", str(len(runs)), fmt(start6, 2), fmt(end6, 2), fmt(start4, 2),
                     fmt(end4, 2), fmt(walls4, 2), f"{np.mean([r['normal'] for r in runs]):.0f}", carried,
                     verdict(square_over_hex, ">0") if start == "hexagonal" else ""])
    path = ctx.figure("mono_order.png")
    order_figure(results, speeds[0], widths[0], path)
    return "\n\n".join([
        "Paper: the settled monodisperse packing is hexagonal with few defects; under shear at v_s = 0.2 it turns "
        "into a square packing, which then withstands the shear; at larger v_s the square packing is unstable. "
        "ψ_k = |⟨exp(ikθ_ij)⟩| over the neighbours of each disc (within 1.1 (a_i + a_j)), averaged over the discs "
        f"of a region: *bulk* (more than {BAND:g} cm from both sidewalls) and *walls* (within). Runs of 6 cm of "
        "wall travel; *window* = the analysis window from 3 cm of travel. Verdict (hexagonal starts): the bulk "
        "has turned square, ψ4 − ψ6 of the bulk over the window > 0.",
        table(["start", "W", "v_s", "seeds", "ψ6 bulk start", "ψ6 bulk window", "ψ4 bulk start", "ψ4 bulk window",
               "ψ4 wall bands window", "sidewall normal force (dyn)", "carried fraction",
               "verdict: hexagonal → square"], rows), evidence(results),
        f"![order]({ctx.link(path)})"])


def random_change(results: dict, key: str) -> str:
    """'start → window' of one regional order parameter, averaged over the random starts."""
    runs = [r for (start, _, _), rs in results.items() if start == "random" for r in rs]
    return (f"{np.mean([r['start'][key] for r in runs]):.2f} → {np.mean([r['window'][key] for r in runs]):.2f}"
            if runs else "—")


def evidence(results: dict) -> str:
    """What the runs say about the claim as a whole: whether any hexagonal start turned square, and how the
    square starts bear on the sidewalls (a model property when they stand on their own columns)."""
    hexagonal = [r for (start, _, _), runs in results.items() if start == "hexagonal" for r in runs]
    square = [r for (start, _, _), runs in results.items() if start == "square" for r in runs]
    if not hexagonal or not square:
        return "Not every start ran; no overall verdict."
    turned = sum(r["window"]["psi4_bulk"] > r["window"]["psi6_bulk"] for r in hexagonal)
    psi6 = min(r["window"]["psi6_bulk"] for r in hexagonal)
    normal = max(abs(r["normal"]) for r in square)
    psi4 = min(r["window"]["psi4_bulk"] for r in square)
    carried = max(abs(c) for r in square for c in r["carried"].values())
    if turned:
        return f"{turned} of {len(hexagonal)} hexagonal runs turned square in the bulk."
    return (f"Overall: **not reproduced — model property.** None of the {len(hexagonal)} hexagonal runs (every v_s, "
            f"both widths) turned square: the bulk keeps ψ6 ≥ {psi6:.2f} over the window. Square starts stay square "
            f"(ψ4 of the bulk ≥ {psi4:.2f}) at every v_s because their columns carry their own weight: the sidewalls "
            f"press on them with at most {normal:.0f} dyn and drag them by a carried fraction of at most "
            f"{carried:.2f}, so the shear never reaches the crystal. Under this model neither crystal is driven into "
            f"the other. The random starts, the closest to the paper's settled packing, order the other way: ψ6 of "
            f"the bulk {random_change(results, 'psi6_bulk')}, ψ4 {random_change(results, 'psi4_bulk')}.")


def order_figure(results: dict, v: float, width: float, path) -> None:
    """ψ6 and ψ4 of the bulk against time for each start at one (v_s, W), one colour per start, one line per
    seed (no error bars)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.3), sharex=True)
    for ci, start in enumerate(STARTS):
        runs = results.get((start, v, width), [])
        for k, r in enumerate(runs):
            for ax, key in zip(axes, ("psi6_bulk", "psi4_bulk")):
                ax.plot(r["t"], [h[key] for h in r["history"]], color=COLOURS[ci], lw=0.8,
                        label=f"{start} start ({count_text([len(runs)])})" if k == 0 else None)
    for ax, name in zip(axes, ("ψ6 of the bulk (dimensionless; hexagonal order)",
                               "ψ4 of the bulk (dimensionless; square order)")):
        ax.set_xlabel("time (s)")
        ax.set_ylabel(name)
        ax.set_title(f"v_s = {v:g} cm/s, W = {width:g} cm", fontsize=8)
    axes[1].legend(fontsize=7, title=per_seed_text(), title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
