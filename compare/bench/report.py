"""The benchmark's report: ratios between cases, the speed targets, and ``bench.md``.

Reads the case entries written by :mod:`compare.bench.cases` (``case``, ``scene``, ``particle_steps_per_s``,
``wall_clock_s``, ...); SCENES and SWEEP name the scenes the cases run on.
"""
from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np

from reference.scenes import cap_report_line

SCENES = ("asym-shear", "vibrated-bottom")
SWEEP = "sweep-mu-pw"
TARGETS = (
    ("ref/yade-native (vibrated-bottom)", ">=", 1.0),
    ("ref-batch per core/lammps (N=150)", ">=", 1.0),
    ("ref-batch per core/lammps (N=800)", ">=", 1.0),
    ("yade-native/yade-bare (asym-shear)", ">=", 0.95),
    ("yade-native/yade-bare (vibrated-bottom)", ">=", 0.95),
    ("yade-lee/yade-native (asym-shear)", ">=", 0.1),
    ("sweep wall-clock ref/yade-batch", "<=", 0.5),
)
REF_SINGLE_TARGET = 2.0e6  # particle-steps/s of one reference run at N = 150 (asym-shear)


# -- ratios and report ----------------------------------------------------------------------------------------
def find(cases, name, scene=None):
    for c in cases:
        if c["case"] == name and (scene is None or c["scene"] == scene):
            return c
    return None


def ratios(cases: list[dict]) -> list[dict]:
    out = []

    def rate(name, scene):
        c = find(cases, name, scene)
        return None if c is None else c["particle_steps_per_s"]

    def add(label, num, den, what):
        if num is not None and den is not None and den > 0:
            out.append({"ratio": label, "value": num / den, "what": what})

    for scene in SCENES:
        add(f"ref/yade-native ({scene})", rate("ref-single", scene), rate("yade-native", scene),
            "particle-steps/s, one core each")
        add(f"ref/yade-lee ({scene})", rate("ref-single", scene), rate("yade-lee", scene),
            "particle-steps/s, same law")
        add(f"ref/lammps ({scene})", rate("ref-single", scene), rate("lammps", scene), "particle-steps/s")
        add(f"yade-native/yade-bare ({scene})", rate("yade-native", scene), rate("yade-bare", scene),
            "particle-steps/s, repeats interleaved")
        add(f"yade-lee/yade-native ({scene})", rate("yade-lee", scene), rate("yade-native", scene),
            "particle-steps/s, exact Eq. (1) hook against the native law")
    batch = rate("ref-batch", SWEEP)
    add("ref-batch per core/lammps (N=150)", batch, rate("lammps", "asym-shear"), "particle-steps/s per core")
    add("ref-batch per core/lammps (N=800)", batch, rate("lammps", "vibrated-bottom"), "particle-steps/s per core")
    add("ref-batch per core/yade-native (N=150)", batch, rate("yade-native", "asym-shear"), "particle-steps/s")
    sr, sy = find(cases, "sweep-ref", SWEEP), find(cases, "sweep-yade-batch", SWEEP)
    if sr and sy:
        out.append({"ratio": "sweep wall-clock ref/yade-batch", "value": sr["wall_clock_s"] / sy["wall_clock_s"],
                    "what": f"{sr['B']} runs x {sr['steps']} steps, both cores, wall-clock"})
    return out


def targets(rat: list[dict]) -> list[dict]:
    by = {r["ratio"]: r["value"] for r in rat}
    out = []
    for label, op, goal in TARGETS:
        if label not in by:
            out.append({"target": f"{label} {op} {goal}", "value": None, "met": None, "margin": None})
            continue
        v = by[label]
        met = v >= goal if op == ">=" else v <= goal
        margin = v / goal if op == ">=" else goal / v
        out.append({"target": f"{label} {op} {goal}", "value": v, "met": met, "margin": margin})
    return out


def fmt_rate(x: float) -> str:
    return f"{x / 1e6:.3f} M" if x >= 1e5 else f"{x / 1e3:.1f} k"


def markdown(result: dict) -> str:
    capped = cap_report_line()  # timings of capped runs: start-up weighs more
    lines = ["# Benchmark results", "", *([capped, ""] if capped else []),
             f"Machine: {result['machine']['cpu']}, {result['machine']['cores']} cores, load average "
             f"{result['machine']['loadavg_start']} at start, {result['machine']['loadavg_end']} at end; "
             f"{result['machine']['numpy']}; {result['machine'].get('lammps', '')}. "
             f"Mode: {'quick' if result['config']['quick'] else 'full'}, median of {result['config']['repeat']} "
             f"repeats (min–max beside it); packings: {result['config']['packing_mode']}. "
             f"Total {result['elapsed_s']:.0f} s.", ""]
    single = find(result["cases"], "ref-single", "asym-shear")
    if single is not None:
        rate = single["particle_steps_per_s"]
        lines += [f"ref-single at N = {single['N']} (asym-shear): {fmt_rate(rate)} particle-steps/s (target "
                  f"{fmt_rate(REF_SINGLE_TARGET)}: {'met' if rate >= REF_SINGLE_TARGET else 'not met'}, "
                  f"{rate / REF_SINGLE_TARGET:.2f}x).", ""]
    lines += ["## Cases", "",
              "| case | scene | engine | law | N | B | steps | wall-clock s median (min–max) | particle-steps/s "
              "median (min–max) | load 1-min start → end | timing |",
              "|---|---|---|---|---:|---:|---:|---:|---:|---:|---|"]
    for c in result["cases"]:
        if c["case"] == "scaling":
            continue
        slow, fast = c["particle_steps_per_s_range"]
        lines.append(f"| {c['case']} | {c['scene']} | {c['engine']} | {c['law']} | {c['N']} | {c['B']} | "
                     f"{c['steps']} | {c['wall_clock_s']:.3f} ({c['wall_clock_min_s']:.3f}–{c['wall_clock_max_s']:.3f}) | "
                     f"{fmt_rate(c['particle_steps_per_s'])} ({fmt_rate(slow)}–{fmt_rate(fast)}) | "
                     f"{c['loadavg'][0]:.2f} → {c['loadavg'][1]:.2f} | "
                     f"{c['timing']}{'; ' + c['note'] if c['note'] else ''} |")
    lines += ["", "## Ratios", "", "| ratio | value | measure |", "|---|---:|---|"]
    lines += [f"| {r['ratio']} | {r['value']:.3g} | {r['what']} |" for r in result["ratios"]]
    lines += ["", "## Targets", "", "| target | measured | met | margin |", "|---|---:|---|---:|"]
    for t in result["targets"]:
        if t["value"] is None:
            lines.append(f"| {t['target']} | not measured | – | – |")
        else:
            lines.append(f"| {t['target']} | {t['value']:.3g} | {'yes' if t['met'] else 'NO'} | "
                         f"{t['margin']:.2f}x |")
    scaling = result["extra"].get("scaling")
    if scaling:
        lines += ["", "## Scaling (reference lee1993 + gear5, asym-shear walls, lattice packing settled briefly)", "",
                  "A short run of a box of width N/80 cm (16 rows of discs) from N = 1000; cost per particle-step "
                  "(median of 3 chunks) relative to N = 1000; target: flat within ±30 % from N = 1000.", "",
                  "| N | W cm | settle steps | steps timed | µs / particle-step | relative | within ±30 % | "
                  "particle-steps/s | contacts/disc | candidates/disc | ru_maxrss MB | RSS after import MB | "
                  "tracemalloc peak per step MB |",
                  "|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
        for r in scaling:
            flat = "–" if r["flat"] is None else "yes" if r["flat"] else "NO"
            lines.append(f"| {r['N']} | {r['width']:g} | {r['settle_steps']} | {r['steps']} | "
                         f"{r['us_per_particle_step']:.3f} | {r['relative_cost']:.2f} | {flat} | "
                         f"{fmt_rate(r['particle_steps_per_s'])} | "
                         f"{r['contacts_per_disc']:.2f} | {r['candidates_per_disc']:.2f} | {r['maxrss_mb']:.0f} | "
                         f"{r['rss_after_import_mb']:.0f} | {r['tracemalloc_step_peak_mb']:.2f} |")
    prof = result["extra"].get("profile")
    if prof:
        for name, p in prof.items():
            lines += ["", f"## Profile: {name}, N = {p['N']}, {p['steps']} steps "
                          f"({p['us_per_step']:.0f} µs/step under cProfile)", "",
                      "| function | calls | own s | cumulative s | own share |", "|---|---:|---:|---:|---:|"]
            lines += [f"| `{r['function']}` | {r['calls']} | {r['tottime_s']:.3f} | {r['cumtime_s']:.3f} | "
                      f"{100 * r['share']:.1f} % |" for r in p["top"]]
    if result["errors"]:
        lines += ["", "## Errors", ""] + [f"* {e}" for e in result["errors"]]
    return "\n".join(lines) + "\n"


def machine_info() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": f"numpy {np.__version__}", "loadavg_start": [round(x, 2) for x in os.getloadavg()]}
