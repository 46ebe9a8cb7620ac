"""Monodisperse discs under asymmetric shear: hexagonal → square packing (ψ6 falls, ψ4 rises), and v_s."""
from __future__ import annotations

import numpy as np

from compare.figures import COLOURS
from compare.observables.order import order_parameters

from .common import Context, fmt, job, label_of, load, over_seeds, table
from .plots import plt

TITLE = "Monodisperse shear — hexagonal to square packing"
SCENE, ENGINES = "mono-shear", ("reference", "yade-hm")


def settings(quick: bool):
    if quick:
        return (1,), (0.2,), 20000
    return (1, 2), (0.2, 1.0, 5.0), 200000


def overrides(v: float, steps: int) -> dict:
    return {"walls.left.velocity": [0.0, -v], "walls.right.velocity": [0.0, v], "run.steps": steps}


def jobs(quick: bool) -> list:
    seeds, speeds, steps = settings(quick)
    return [job(e, SCENE, s, overrides(v, steps), f"v_s={v}") for e in ENGINES for v in speeds for s in seeds]


def order_history(series: dict) -> dict:
    """ψ4, ψ6 and contact number of every snapshot, each (S,)."""
    values = [order_parameters(pos, series["radius"]) for pos in series["snap_pos"]]
    return {k: np.array([v[k] for v in values]) for k in ("psi4", "psi6", "contact_number")}


def analyse(ctx: Context) -> str:
    seeds, speeds, steps = settings(ctx.quick)
    rows = []
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.3), sharex=True)
    for ci, (e, v) in enumerate((e, v) for e in ENGINES for v in speeds):
        histories = []
        for s in seeds:
            loaded = load(ctx, job(e, SCENE, s, overrides(v, steps), f"v_s={v}"))
            if loaded:
                h = order_history(loaded[1])
                h["step"] = loaded[1]["snap_step"]
                histories.append(h)
        if not histories:
            continue
        start = {k: over_seeds([h[k][0] for h in histories]) for k in ("psi4", "psi6")}
        end = {k: over_seeds([h[k][-1] for h in histories]) for k in ("psi4", "psi6")}
        rows.append([label_of(e), f"{v:g}", fmt(start["psi6"], 2), fmt(end["psi6"], 2), fmt(start["psi4"], 2),
                     fmt(end["psi4"], 2)])
        for ax, key in zip(axes, ("psi6", "psi4")):
            for k, h in enumerate(histories):
                ax.plot(h["step"], h[key], color=COLOURS[ci % len(COLOURS)], lw=0.8,
                        ls="-" if e == "reference" else "--", label=f"{label_of(e)}, v_s={v:g}" if k == 0 else None)
    for ax, name in zip(axes, ("ψ6 (hexagonal order)", "ψ4 (square order)")):
        ax.set_xlabel("step")
        ax.set_ylabel(name)
    axes[1].legend(fontsize=6)
    fig.tight_layout()
    path = ctx.figure("mono_order.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return "\n\n".join([
        "Paper: the settled monodisperse packing is hexagonal with few defects; under shear at v_s = 0.2 it turns "
        "into a square packing, which then withstands the shear; at larger v_s the square packing is unstable. "
        "ψ_k = |⟨exp(ikθ_ij)⟩| over the neighbours of each disc (within 1.1 (a_i + a_j)), averaged over discs.",
        table(["engine", "v_s", "ψ6 start", "ψ6 end", "ψ4 start", "ψ4 end"], rows),
        f"![order]({ctx.link(path)})"])
