"""Sensitivity of Fig. 1b's plateau and of Fig. 2's f_s(φ) to the recorded options."""
from __future__ import annotations

from compare.observables import summary

from .shared.common import Context, fmt, job, over_seeds, table, theta_windows
from .shared.plan import Plan, Runs
from .shared.plots import phase_panels

TITLE = "Sensitivity to the open points of the paper (mass, normal, shear_history)"
VARIANTS = {"defaults (disc, literal, total)": {}, "mass = sphere": {"options.mass": "sphere"},
            "normal = clamped": {"options.normal": "clamped"},
            "shear_history = truncated": {"options.shear_history": "truncated"}}
PLATEAU = {"contact.side.mu": 5.0, "contact.bottom.mu": 0.0}  # the preset's 6 cm of travel, window from 3 cm
QUICK_PLATEAU = {**PLATEAU, "run.travel": 0.4, "observables.transient_travel": 0.2}


def settings(quick: bool):
    """Seeds of the plateau runs, their overrides, and the overrides of the vibrated runs (first seed)."""
    if quick:
        return (1,), QUICK_PLATEAU, {"run.cycles": 3, "observables.transient_cycles": 1}
    return (1, 2), PLATEAU, {}


def plan(quick: bool) -> Plan:
    """Keys ("plateau", variant) for the seeds of the plateau and ("fs", variant) for the vibrated run; a variant
    the time-step check refuses is declared refused, with the reason."""
    seeds, plateau, vib = settings(quick)
    return Plan.of([(("plateau", name), job("reference", "asym-shear", s, {**plateau, **v}, f"plateau {name}"))
                    for name, v in VARIANTS.items() for s in seeds]
                   + [(("fs", name), job("reference", "vibrated-bottom", seeds[0], {**vib, **v}, f"fs {name}"))
                      for name, v in VARIANTS.items()], check=True)


def analyse(ctx: Context, runs: Runs) -> str:
    rows, curves, notes = [], {}, []
    for name in VARIANTS:
        theta = over_seeds([theta_windows(s, m["scene"])["long"] for m, s in runs.of(("plateau", name))])
        why = runs.refused(("fs", name))
        if why:
            notes.append(f"*{name}* on the vibrated bottom is refused by the time-step check: {why}.")
        vib_runs = runs.of(("fs", name))
        fs_net = fs_cos = None
        if vib_runs:
            meta, series = vib_runs[0]
            cycles = summary.vibration_cycles(series, meta["scene"])
            fs_net, fs_cos = cycles["fs_net"], cycles["fs_cos"]
            curves[f"{name} (seed {meta['seed']})"] = {"c": cycles["c_profile"], "fs": cycles["fs_profile"]}
        rows.append([name, fmt(theta, unit="°"), fmt(fs_net, 1), fmt(fs_cos, 1)])
    path = ctx.figure("options_phase.png")
    if curves:
        phase_panels(curves, path)
    return "\n\n".join([
        "Reference engine (Eq. 1, Gear), one option changed at a time. Fig. 1b plateau: μ_pw = 5, bottom μ = 0, "
        "6 cm of wall travel, ⟨θ⟩ over the window from 3 cm of travel (2 seeds); Fig. 2: the net shear (cycle "
        "mean of f_s) and its cos-coefficient (< 0: opposite to the plate velocity) over cycles 10–40, one seed.",
        table(["variant", "⟨θ⟩ plateau", "f_s net (dyn)", "f_s cos-coefficient (dyn)"], rows), *notes,
        f"![options]({ctx.link(path)})"])
