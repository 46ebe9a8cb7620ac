"""Sensitivity of Fig. 1b's plateau and of Fig. 2's f_s(φ) to the recorded options."""
from __future__ import annotations

from compare.observables import phase
from reference.scenes import SceneError

from .common import Context, fmt, job, load, over_seeds, table, theta_windows
from .plots import phase_panels

TITLE = "Sensitivity to the open points of the paper (mass, normal, shear_history)"
VARIANTS = {"defaults (disc, literal, total)": {}, "mass = sphere": {"options.mass": "sphere"},
            "normal = clamped": {"options.normal": "clamped"},
            "shear_history = truncated": {"options.shear_history": "truncated"}}
PLATEAU = {"contact.side.mu": 5.0, "contact.bottom.mu": 0.0, "run.steps": 200000,
           "observables.transient_steps": 100000}
QUICK_PLATEAU = {**PLATEAU, "run.steps": 40000, "observables.transient_steps": 20000}


def settings(quick: bool):
    return ((1,), QUICK_PLATEAU, {"run.steps": 3000}) if quick else ((1, 2, 3), PLATEAU, {})


def all_jobs(quick: bool) -> list:
    seeds, plateau, vib = settings(quick)
    out = [job("reference", "asym-shear", s, {**plateau, **v}, f"plateau {name}")
           for name, v in VARIANTS.items() for s in seeds]
    return out + [job("reference", "vibrated-bottom", seeds[0], {**vib, **v}, f"fs {name}") for name, v in VARIANTS.items()]


def refused(j) -> str | None:
    """Why a variant cannot run (e.g. a time step beyond the stability bound), or None."""
    try:
        j.resolved()
    except SceneError as err:
        return str(err)
    return None


def jobs(quick: bool) -> list:
    return [j for j in all_jobs(quick) if refused(j) is None]


def analyse(ctx: Context) -> str:
    seeds, plateau, vib = settings(ctx.quick)
    rows, curves, notes = [], {}, []
    for name, v in VARIANTS.items():
        runs = [r for r in (load(ctx, job("reference", "asym-shear", s, {**plateau, **v}, f"plateau {name}"))
                            for s in seeds) if r]
        theta = over_seeds([theta_windows(s, m["scene"])["long"] for m, s in runs])
        vib_job = job("reference", "vibrated-bottom", seeds[0], {**vib, **v}, f"fs {name}")
        why = refused(vib_job)
        if why:
            notes.append(f"*{name}* on the vibrated bottom is refused by the time-step check: {why}.")
        vib_run = None if why else load(ctx, vib_job)
        fs_net = fs_cos = None
        if vib_run:
            meta, series = vib_run
            f = meta["scene"]["walls"]["bottom"]["frequency"]
            cycles = int(series["step"][-1] * meta["dt"] * f + 1e-9)
            summary = phase.vibration_summary(series, f, n_last=min(20, cycles))
            fs_net, fs_cos = summary["fs_net"], summary["fs_cos"]
            curves[name] = {"c": phase.coordination_profile(series, f, min(20, cycles)),
                            "fs": phase.shear_force_profile(series, f, min(20, cycles))}
        rows.append([name, fmt(theta, unit="°"), fmt(fs_net, 1), fmt(fs_cos, 1)])
    path = ctx.figure("options_phase.png")
    if curves:
        phase_panels(curves, path)
    return "\n\n".join([
        "Reference engine (Eq. 1, Gear), one option changed at a time. Fig. 1b plateau: μ_pw = 5, bottom μ = 0, "
        "⟨θ⟩ over the long window; Fig. 2: the net shear (cycle mean of f_s) and its cos-coefficient "
        "(< 0: opposite to the plate velocity), one seed.",
        table(["variant", "⟨θ⟩ plateau", "f_s net (dyn)", "f_s cos-coefficient (dyn)"], rows), *notes,
        f"![options]({ctx.link(path)})"])
