"""A heaping map of the vibrated box over the dimensionless acceleration Γ = A(2πf)²/g and the frequency f:
the stroboscopic heap, the convection velocity at the sidewalls and the net wall shear per cycle.

Runs (``heaping-map-vibrated-bottom``: fixed sidewalls, the Fig. 2 configuration; reference Eq. (1) + Gear):
Γ = 1 … 5 × f = 10, 15, 20, 30, 40 Hz, 3 seeds, 40 cycles, averages over cycles 10–40.
"""
from __future__ import annotations

import math
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import patheffects  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from compare.crossval import decision as dc  # noqa: E402
from compare.observables import flow, summary  # noqa: E402
from compare.plotting import error_text  # noqa: E402
from reference.scenes import load_sweep  # noqa: E402

from .shared.common import Context, fmt, job, over_seeds, table  # noqa: E402
from .shared.plan import Plan, Runs  # noqa: E402
from .shared.sweeps import points  # noqa: E402

TITLE = "Heaping map of the vibrated bottom over Γ and f"
SWEEP = "heaping-map-vibrated-bottom"
QUICK_LABELS = ("Gamma=3,f=20",)
QUICK = {"run.cycles": 4, "observables.transient_cycles": 1}
CONVECTION_CYCLES = 15   # displacements over the last 15 cycles (as Fig. 2)
PAPER = (20.0, 0.190 * (2 * math.pi * 20.0) ** 2 / 980.0)  # (f, Γ) of Fig. 2: A = 0.19 cm at 20 Hz, Γ = 3.06


def run_points(quick: bool) -> list[dict]:
    runs = points(SWEEP, "reference", False, ())
    if quick:
        runs = [dict(r, overrides={**r["overrides"], **QUICK}) for r in runs
                if r["label"] in QUICK_LABELS and r["seed"] == 1]
    return runs


def plan(quick: bool) -> Plan:
    """The runs keyed by (Γ, f), the seeds of a point in order."""
    return Plan.of((parse(r["label"]), job("reference", r["scene"], r["seed"], r["overrides"], r["label"]))
                   for r in run_points(quick))


def convection(series: dict, scene: dict) -> flow.BandFlow:
    """Band velocities over the last :data:`CONVECTION_CYCLES` cycles of the window, or fewer in a shorter
    window, in multiples of 3 cycles: a whole number of steps at every f of the map (3 cycles are 6000, 4000,
    3000, 2000 and 1500 steps at 10 … 40 Hz)."""
    f, dt = scene["walls"]["bottom"]["frequency"], scene["run"]["dt"]
    window_cycles = (int(series["step"][-1]) - scene["observables"]["transient_steps"]) * f * dt
    cycles = 3 * max(int(min(CONVECTION_CYCLES, window_cycles + 1e-9) // 3), 1)
    apart = int(round(cycles / (f * dt)))
    i, j = flow.snapshot_pair(series["snap_step"], apart)
    wall = series["wall_pos"][0]
    return flow.band_flow(series["snap_pos"][i], series["snap_pos"][j], apart * dt, wall[0, 0], wall[1, 0],
                          4.0 * float(np.mean(series["radius"])))


def weight(series: dict, scene: dict) -> float:
    """Σ m g of the discs (dyn): the scale of the wall forces."""
    from reference.particles import disc_masses
    return float(np.sum(disc_masses(series["radius"], scene["particles"]["density"], scene["options"]["mass"]))
                 * scene["gravity"])


def analyse_run(series: dict, scene: dict) -> dict:
    flows = convection(series, scene)
    cycles = summary.vibration_cycles(series, scene)
    return {"theta": summary.heap_estimate(series, scene).mean,
            "v_wall": 0.5 * (flows.v_left + flows.v_right), "v_centre": flows.v_centre,
            "fs_net_w": cycles["fs_net"].mean / weight(series, scene)}


def parse(label: str) -> tuple[float, float]:
    fields = dict(item.split("=") for item in label.split(","))
    return float(fields["Gamma"]), float(fields["f"])


def collect(runs: Runs) -> dict:
    """{(Γ, f): {"runs": [per-run dict], "failed": [reason], "amplitude": A (cm)}}."""
    return {key: {"runs": [analyse_run(series, meta["scene"]) for meta, series in runs.of(key)],
                  "failed": runs.failures(key),
                  "amplitude": runs.jobs(key)[0].override_dict["walls.bottom.amplitude"][1]} for key in runs.keys()}


UNDECIDED_HATCH, ONE_SEED_HATCH = "//", ".."  # cells whose heap call is undecided / rests on one seed
OUTLINE = [patheffects.withStroke(linewidth=1.5, foreground="k")]  # cell text legible over colour and hatching


def figure(grid: dict, path) -> None:
    """Stroboscopic ⟨θ⟩ over (f, Γ): colour the mean over seeds, each cell's text 'mean ± 1 s.e.' and its seeds;
    hatched where :func:`heap_call` is undecided, dotted where one seed leaves no error."""
    gammas = sorted({g for g, _ in grid})
    freqs = sorted({f for _, f in grid})
    est = {key: over_seeds([r["theta"] for r in e["runs"]]) for key, e in grid.items()}
    theta = np.full((len(gammas), len(freqs)), np.nan)
    for (g, f), e in est.items():
        if e is not None:
            theta[gammas.index(g), freqs.index(f)] = e.mean
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    mesh = ax.pcolormesh(np.arange(len(freqs) + 1) - 0.5, np.arange(len(gammas) + 1) - 0.5, theta, cmap="viridis",
                         shading="flat")
    fig.colorbar(mesh, ax=ax, label="stroboscopic ⟨θ⟩ (deg), mean over seeds")
    for (g, f), e in grid.items():
        x, y, value = freqs.index(f), gammas.index(g), est[(g, f)]
        lines = [] if value is None else [f"{value.mean:.0f}°" + (f" ± {value.se:.0f}°" if math.isfinite(value.se)
                                                                  else ""), f"n = {value.n}"]
        if e["failed"]:
            lines.append(f"{len(e['failed'])}× blew up")
        ax.text(x, y, "\n".join(lines), ha="center", va="center", fontsize=6, zorder=3,
                color="k" if value is None else "w", path_effects=[] if value is None else OUTLINE)
        hatch = {"undecided": UNDECIDED_HATCH, "1 seed": ONE_SEED_HATCH}.get(heap_call(value))
        if hatch:
            ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, fill=False, hatch=hatch, edgecolor=(1, 1, 1, 0.5),
                                   lw=0, zorder=2))
    fx = np.interp(PAPER[0], freqs, np.arange(len(freqs)))
    gy = np.interp(PAPER[1], gammas, np.arange(len(gammas)))
    ax.plot(fx, gy, "*", ms=22, mfc="none", mec="r", mew=1.2, zorder=2.5)  # open, under the text
    counts = [e.n for e in est.values() if e is not None]
    ax.set_title(f"cells: {error_text(counts, one='no s.e. (dotted)') if counts else 'no run finished'}\n"
                 f"hatched: a heap (⟨θ⟩ > {HEAP_FLOOR_DEG:g}°, one-sided t) neither shown nor excluded; "
                 f"white: every run blew up\n★ the paper's Fig. 2: A = 0.19 cm at 20 Hz (Γ = {PAPER[1]:.2f})",
                 fontsize=7)
    ax.set_xticks(range(len(freqs)), [f"{f:g}" for f in freqs])
    ax.set_yticks(range(len(gammas)), [f"{g:g}" for g in gammas])
    ax.set_xlabel("plate frequency f (Hz)")
    ax.set_ylabel("Γ = A (2πf)² / g (dimensionless)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


HEAP_FLOOR_DEG = 2.0  # a heap counts when ⟨θ⟩ is shown above the heap-angle floor of compare/crossval/tolerances.py


def heap_call(est) -> str:
    """'heap' / 'no heap' (⟨θ⟩ shown above / below the floor, one-sided t at ALPHA_SIGN on the seeds' dof),
    'undecided', or '1 seed' (its value only)."""
    if est is None:
        return "—"
    if not math.isfinite(est.se):
        return "1 seed"
    above = dc.Difference(est.mean - HEAP_FLOOR_DEG, est.se, est.degrees)
    if dc.sign_p_value(above, 1.0) <= dc.ALPHA_SIGN:
        return "heap"
    if dc.sign_p_value(above, -1.0) <= dc.ALPHA_SIGN:
        return "no heap"
    return "undecided"


def failure_summary(grid: dict, first_steps: int = 300) -> str:
    """How many runs blew up, how many of them within ``first_steps`` steps (the start at peak plate velocity),
    and the range of their overlaps."""
    errors = [e for entry in grid.values() for e in entry["failed"]]
    if not errors:
        return "none"
    steps = [int(m.group(1)) for e in errors if (m := re.search(r"at step (\d+)", e))]
    overlaps = [float(m.group(1)) for e in errors if (m := re.search(r"overlap of ([\d.]+) radii", e))]
    total = sum(len(entry["failed"]) + len(entry["runs"]) for entry in grid.values())
    early = sum(st < first_steps for st in steps)
    span = f", overlaps {min(overlaps):.2f}–{max(overlaps):.2f} radii (bound 0.9)" if overlaps else ""
    return (f"{len(errors)} of {total} runs blew up{span}: {early} within the first {first_steps} steps (the plate "
            "starts at its peak velocity Γg/(2πf)), the others later, like the Fig. 2 blow-ups that were traced to a "
            "disc wedged in a bottom corner against the stiff sidewall (k_s = 1e6 at dt = 5e-5; README, departures; "
            "not traced run by run here)")


def analyse(ctx: Context, runs: Runs) -> str:
    grid = collect(runs)
    rows = []
    for (g, f), e in sorted(grid.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        runs = e["runs"]
        rows.append([f"{g:g}", f"{f:g}", f"{e['amplitude']:.3f}", f"{len(runs)} / {len(runs) + len(e['failed'])}",
                     fmt(over_seeds([r["theta"] for r in runs]), unit="°"),
                     heap_call(over_seeds([r["theta"] for r in runs])),
                     fmt(over_seeds([r["v_wall"] for r in runs]), 2), fmt(over_seeds([r["v_centre"] for r in runs]), 2),
                     fmt(over_seeds([r["fs_net_w"] for r in runs]), 3)])
    path = ctx.figure("vibrated_map.png")
    figure(grid, path)
    sweep = load_sweep(SWEEP)
    return "\n\n".join([
        f"{sweep['description']}. Every run: 40 cycles of the plate (80 000 steps at 10 Hz … 20 000 at 40 Hz), "
        "averages over cycles 10–40; the stroboscopic heap is the material surface at plate phase 0, one "
        "snapshot per cycle, averaged over the cycles; the convection velocities are the mean vertical "
        f"displacement rates over the last {CONVECTION_CYCLES} cycles of the discs within two diameters of a "
        "sidewall (mean of both walls) and of the centre band (negative at the walls: down along the sidewalls, "
        "as in Fig. 2); f_s net: the cycle mean of the right wall's vertical force on the particles, in units of "
        "the weight of the discs (negative: net downward). Mean ± se over seeds.",
        table(["Γ", "f (Hz)", "A (cm)", "seeds done / run", "stroboscopic ⟨θ⟩", "heap (above 2°, one-sided t at 2.5 %)",
               "v_y at walls (cm/s)",
               "v_y centre (cm/s)", "f_s net / W"], rows),
        f"![heaping map]({ctx.link(path)})",
        "Failed runs: " + failure_summary(grid) + ". The map therefore stops at Γ = 1 at 10 Hz and thins out at "
        "15–20 Hz for Γ ≥ 3; a smaller time step would extend it (2.5× the cost at dt = 2e-5).",
    ])
