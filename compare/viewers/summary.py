"""``python3 -m compare summary RUN [RUN ...] [--json]``: one run's observables, windows and diagnostics.

For each complete run directory: the analysis window (steps, seconds, cm of wall travel or cycles), ⟨θ⟩ with
the scene's surface estimator and with the other one, the drift of θ and whether it is significant, the wall
columns' carried and jam fractions (sheared scenes), the stroboscopic material surface (vibrated scenes), and
the window means of coordination, kinetic energy and wall forces, and what each term of the energy ledger gained
over the window, for a run that has one (:mod:`compare.observables.summary`).
``--json`` prints one JSON object keyed by run directory. Exit 0; 2 when a run is missing or not complete.
"""
from __future__ import annotations

import json
import math

from compare.commands import summary as add_arguments
from compare.observables.runs import load_runs, total_weight
from reference.commandline import BadInput
from compare.observables.summary import summarize


def number(x, unit: str = "", digits: int = 3) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}{unit}"


def unit_of(name: str) -> str:
    """The unit printed after a summary quantity (CGS): contacts per particle, erg, dyn."""
    if name.startswith(("coordination", "c_")):
        return " contacts/particle"
    if name.startswith("kinetic_energy"):
        return " erg"
    return " dyn" if name.startswith(("F_", "fs_")) else ""


def heap_line(label: str, h: dict) -> str:
    mode = "stroboscopic, " if h.get("stroboscopic") else ""
    return (f"  {label:<22} {number(h['mean'], '°')} ± {number(h['se'], '°', 2)} ({mode}{h['estimator']} surface, "
            f"n = {h['n']}{'' if h['reliable'] else ', error unreliable'}); drift {number(h['drift_deg_per_s'])} "
            f"± {number(h['drift_se'], '', 2)} °/s: {h['state']}")


def text(path: str, s: dict) -> str:
    """The summary as a few lines of text."""
    cap = s["run"].get("step_cap")
    capped = f", capped by {cap['variable']}: not the {cap['uncapped_steps']} of a full run" if cap else ""
    lines = [f"{path}: {s['scene']} ({s['run']['engine']}/{s['run']['law']}, seed {s['run']['seed']}, "
             f"{s['run']['steps_done']} steps{capped})", f"  window: {s['window']['text']}"]
    for key in [k for k in s if k.startswith("heap_angle")]:
        lines.append(heap_line(key, s[key]))
    if "stroboscopic" in s:
        st = s["stroboscopic"]
        lines.append(f"  stroboscopic surface at phase {st['phase']:g}, {st['n_cycles']} cycles: θ "
                     f"{number(st['mean'], '°')} ± {number(st['se'], '°', 2)} (of the mean profile "
                     f"{number(st['theta_of_mean_profile'], '°')}); centre − wall "
                     f"{number(st['centre_minus_wall_cm'], ' cm')} ± {number(st['centre_minus_wall_se'], ' cm', 2)}")
    for name, w in s.get("walls", {}).items():
        lines.append(f"  {name} wall column: carried fraction {number(w['carried_fraction'])}, jammed in "
                     f"{number(100 * w['jam_fraction'], ' %', 2)} of {w['n_intervals']} intervals")
    if "vibration" in s:
        v = s["vibration"]
        lines.append("  cycles: " + ", ".join(f"{k} {number(e['mean'])} ± {number(e['se'], unit_of(k), 2)}"
                                             for k, e in v.items()))
    m = s["means"]
    lines.append("  means: " + ", ".join(f"{k} {number(m[k]['mean'])} ± {number(m[k]['se'], unit_of(k), 2)}"
                                        for k in ("coordination", "kinetic_energy_per_disc", "F_left_y",
                                                  "F_right_y", "F_bottom_y")))
    if "energy" in s:
        e = s["energy"]
        lines.append("  energy over the window: " + ", ".join(f"{k} {number(e[k], ' erg')}" for k in e))
    return "\n".join(lines)


def main(args) -> int:
    runs = load_runs(args.runs)  # RunIncomplete for a missing or incomplete run: exit 2 from the CLI
    out = {}
    for run in runs:
        try:
            out[str(run.path)] = summarize(run.meta, run.series, total_weight(run))
        except ValueError as err:
            raise BadInput(f"{run.path}: {err}") from None
    if args.json:
        print(json.dumps(out, indent=1, default=float))
    else:
        print("\n\n".join(text(p, s) for p, s in out.items()))
    return 0
