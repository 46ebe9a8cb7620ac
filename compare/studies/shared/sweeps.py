"""Shared machinery of the sweep studies (Fig. 1b, μ_pp, v_s): the plan of a sweep file and ⟨θ⟩ per point.

Every point runs the sweep's wall travel (6 cm) with its transient (3 cm) whatever v_s; the reference runs
all the sweep's seeds (batched), YADE's native law the first :data:`YADE_SEEDS` (cost).
"""
from __future__ import annotations

from reference.scenes import load_sweep, sweep_runs

from .common import fmt, job, over_seeds, theta_at, theta_windows
from .plan import Plan, Runs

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


def sweep_plan(sweep_name: str, engines: tuple[str, ...], quick: bool, quick_labels: tuple[str, ...]) -> Plan:
    """The sweep's runs keyed by (engine, point label), every engine's points in the sweep's order."""
    return Plan.of(((e, r["label"]), job(e, r["scene"], r["seed"], r["overrides"], r["label"]))
                   for e in engines for r in points(sweep_name, e, quick, quick_labels))


def estimates(runs: Runs) -> dict:
    """{engine: {label: {"paper", "long", "second": ⟨θ⟩ over seeds (see common.theta_windows); "start": θ of the
    settled packing; "built": ⟨θ⟩ − θ_start; "drifting": seeds with a significant drift; "seeds": seeds done;
    "overrides" of the point}}} over the keys of a :func:`sweep_plan`."""
    out: dict = {}
    for key in runs.keys():
        e, label = key
        v = {"paper": [], "long": [], "second": [], "start": [], "drifting": 0}
        for meta, series in runs.of(key):
            windows = theta_windows(series, meta["scene"])
            for name in ("paper", "long", "second"):
                v[name].append(windows[name])
            v["drifting"] += windows["drift"].significant
            v["start"].append(theta_at(series, meta["scene"], 0))
        out.setdefault(e, {})[label] = {
            "paper": over_seeds(v["paper"]), "long": over_seeds(v["long"]), "second": over_seeds(v["second"]),
            "start": over_seeds(v["start"]), "built": over_seeds([w.mean - s0 for w, s0 in zip(v["long"], v["start"])]),
            "drifting": v["drifting"], "seeds": len(v["long"]), "overrides": runs.jobs(key)[0].override_dict}
    return out


def theta_cells(v: dict) -> list[str]:
    """The table cells every sweep study shows for a point of :func:`estimates`: ⟨θ⟩ in the paper's window, in
    the long window, with the second estimator, and the seeds that drift."""
    return [fmt(v["paper"], unit="°"), fmt(v["long"], unit="°"), fmt(v["second"], unit="°"),
            f"{v['drifting']} of {v['seeds']}"]
