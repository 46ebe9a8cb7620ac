"""Shared machinery of the sweep studies (Fig. 1b, μ_pp, v_s): jobs from a sweep file and ⟨θ⟩ per point."""
from __future__ import annotations

from reference.scenes import load_sweep, sweep_runs

from .common import Context, job, load, over_seeds, theta_windows

QUICK = {"run.steps": 40000, "observables.transient_steps": 20000}


def points(sweep_name: str, quick: bool, quick_labels: tuple[str, ...]) -> list[dict]:
    """The sweep's runs (label, seed, overrides); quick: the named points, first seed, shorter runs."""
    sweep = load_sweep(sweep_name)
    runs = sweep_runs(sweep)
    if quick:
        first = sweep["seeds"][0]
        runs = [dict(r, overrides={**r["overrides"], **QUICK}) for r in runs
                if r["label"] in quick_labels and r["seed"] == first]
    return [dict(r, scene=sweep["base"]) for r in runs]


def sweep_jobs(sweep_name: str, engines: tuple[str, ...], quick: bool, quick_labels: tuple[str, ...]) -> list:
    return [job(e, r["scene"], r["seed"], r["overrides"], r["label"])
            for e in engines for r in points(sweep_name, quick, quick_labels)]


def estimates(ctx: Context, sweep_name: str, engines: tuple[str, ...], quick_labels: tuple[str, ...]) -> dict:
    """{engine: {label: {"paper", "long": ⟨θ⟩ over seeds; "start": θ of the settled packing; "built": ⟨θ⟩ − θ_start; "overrides"}}}."""
    out = {}
    for e in engines:
        per_label: dict = {}
        for r in points(sweep_name, ctx.quick, quick_labels):
            entry = per_label.setdefault(r["label"], {"paper": [], "long": [], "start": [],
                                                      "overrides": r["overrides"]})
            loaded = load(ctx, job(e, r["scene"], r["seed"], r["overrides"], r["label"]))
            if loaded:
                windows = theta_windows(loaded[1], loaded[0]["scene"])
                entry["paper"].append(windows["paper"])
                entry["long"].append(windows["long"])
                entry["start"].append(float(loaded[1]["heap_angle"][0]))
        out[e] = {label: {"paper": over_seeds(v["paper"]), "long": over_seeds(v["long"]),
                          "start": over_seeds(v["start"]),
                          "built": over_seeds([w.mean - s0 for w, s0 in zip(v["long"], v["start"])]),
                          "overrides": v["overrides"]}
                  for label, v in per_label.items()}
    return out
