"""Shared machinery of the sweep studies (Fig. 1b, μ_pp, v_s): jobs from a sweep file and ⟨θ⟩ per point.

Every point runs the sweep's wall travel (6 cm) with its transient (3 cm) whatever v_s; the reference runs
all the sweep's seeds (batched), YADE's native law the first :data:`YADE_SEEDS` (cost).
"""
from __future__ import annotations

from reference.scenes import load_sweep, sweep_runs

from .common import Context, job, load, over_seeds, theta_at, theta_windows

QUICK = {"run.travel": 0.4, "observables.transient_travel": 0.2}
YADE_SEEDS = 2


def points(sweep_name: str, engine: str, quick: bool, quick_labels: tuple[str, ...]) -> list[dict]:
    """The sweep's runs (label, seed, overrides) for one engine; quick: the named points, first seed, shorter."""
    sweep = load_sweep(sweep_name)
    runs = sweep_runs(sweep)
    if quick:
        first = sweep["seeds"][0]
        runs = [dict(r, overrides={**r["overrides"], **QUICK}) for r in runs
                if r["label"] in quick_labels and r["seed"] == first]
    elif engine != "reference":
        runs = [r for r in runs if r["seed"] in sweep["seeds"][:YADE_SEEDS]]
    return [dict(r, scene=sweep["base"]) for r in runs]


def sweep_jobs(sweep_name: str, engines: tuple[str, ...], quick: bool, quick_labels: tuple[str, ...]) -> list:
    return [job(e, r["scene"], r["seed"], r["overrides"], r["label"])
            for e in engines for r in points(sweep_name, e, quick, quick_labels)]


def estimates(ctx: Context, sweep_name: str, engines: tuple[str, ...], quick_labels: tuple[str, ...]) -> dict:
    """{engine: {label: {"paper", "long", "second": ⟨θ⟩ over seeds (see common.theta_windows); "start": θ of the
    settled packing; "built": ⟨θ⟩ − θ_start; "drifting": seeds with a significant drift; "overrides"}}}."""
    out = {}
    for e in engines:
        per_label: dict = {}
        for r in points(sweep_name, e, ctx.quick, quick_labels):
            entry = per_label.setdefault(r["label"], {"paper": [], "long": [], "second": [], "start": [],
                                                      "drifting": 0, "overrides": r["overrides"]})
            loaded = load(ctx, job(e, r["scene"], r["seed"], r["overrides"], r["label"]))
            if loaded:
                meta, series = loaded
                windows = theta_windows(series, meta["scene"])
                for key in ("paper", "long", "second"):
                    entry[key].append(windows[key])
                entry["drifting"] += windows["drift"].significant
                entry["start"].append(theta_at(series, meta["scene"], 0))
        out[e] = {label: {"paper": over_seeds(v["paper"]), "long": over_seeds(v["long"]),
                          "second": over_seeds(v["second"]), "start": over_seeds(v["start"]),
                          "built": over_seeds([w.mean - s0 for w, s0 in zip(v["long"], v["start"])]),
                          "drifting": v["drifting"], "seeds": len(v["long"]), "overrides": v["overrides"]}
                  for label, v in per_label.items()}
    return out
