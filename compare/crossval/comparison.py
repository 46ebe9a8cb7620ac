"""Comparison of runs and sets of runs: observables per run, seed means, tables with tolerances and verdicts.

Data flow: run directories → :func:`compare.observables.runs.load_runs` (complete runs only,
:class:`reference.outputs.RunIncomplete` otherwise) → :func:`observe_run` (per run: ⟨θ⟩ after the transient with its block error, mean coordination, mean
wall forces, and for vibrated scenes c(φ), f_s(φ) and their cycle summaries; all from :mod:`compare.observables`)
→ :func:`combine` (seed means, :func:`compare.observables.stats.seed_mean`) → :func:`compare_sets` (one
:class:`Row` per observable with the floor of :mod:`compare.crossval.tolerances`, paired when the sets share
packings, the verdicts decided across the table by :mod:`compare.crossval.decision`) → :func:`format_table`.

Trajectories (tier 1): :func:`compare_trajectories` for two runs from the same packing.

Windows: every time average starts at the scene's ``observables.transient_steps`` (or ``transient`` given here)
and runs to the end of the run; the window in steps is printed with the table. Phase averages use the complete
cycles after the transient.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from compare.crossval import decision as dc
from compare.crossval import tolerances as tol
from compare.observables import bulk, stats, summary, windows
from compare.observables.runs import Run, load_runs, total_weight
from reference.commandline import BadInput
from reference.particles import disc_masses
from reference.scenes.drive import drive_frequency, window_text

WALL_COMPONENTS = summary.WALL_COMPONENTS


@dataclass(frozen=True, kw_only=True)
class Value(stats.Estimate):
    """An observable of a run or a set: an :class:`~compare.observables.stats.Estimate` (mean ± se, n samples:
    blocks, cycles or seeds, window, reliable, dof) with its unit and the window as text.

    window_text: the window in steps, seconds and travel or cycles (", K seeds" appended for a set); profile: for
    profiles, (centres (B,), mean (B,), se (B,)), mean then the mean over the bins and se NaN; per_run: the mean
    of each run of a set.
    """

    unit: str
    window_text: str = ""
    profile: tuple | None = None
    per_run: list = field(default_factory=list)


def value(e: stats.Estimate, unit: str, text: str, profile: tuple | None = None, per_run: list | None = None) -> Value:
    """An Estimate as a :class:`Value` with its unit and window text (and profile, and the means of its runs)."""
    return Value(e.mean, e.se, e.n, e.window, e.reliable, e.dof, unit=unit, window_text=text, profile=profile,
                 per_run=per_run or [])


@dataclass
class Row:
    """One line of a comparison table.

    verdict: 'agree' | 'inconclusive' | 'disagree' (:mod:`compare.crossval.decision`, applied across the
    table); rows built with ``ok`` alone (trajectories) get 'agree' or 'disagree'. bound: for a statistical
    row the equivalence bound |A − B| + t_{1−α,ν} se_c (the row agrees when it is within the floor, and its
    difference is not shown beyond zero); for a trajectory the tolerance. detectable: the |A − B| that the
    row's disagreement test flags with 80 % probability (at the strictest level Holm can give it); threshold:
    the physical threshold (floor) in the row's unit; dof: of se_c; paired: the difference was formed per
    packing (``pairs`` pairs, Pearson ``correlation`` of the pairs when known); test: what the table rule decided
    the row on (:class:`compare.crossval.decision.RowTest`; None for a trajectory row), which
    :mod:`compare.crossval.power` sizes seeds from.
    """

    name: str
    a: float
    a_se: float
    b: float
    b_se: float
    difference: float
    se_combined: float
    bound: float
    ok: bool
    unit: str
    note: str = ""
    verdict: str = ""
    detectable: float = math.nan
    threshold: float = math.nan
    dof: float = math.nan
    paired: bool = False
    pairs: int = 0
    correlation: float | None = None
    test: dc.RowTest | None = None

    def __post_init__(self):
        if not self.verdict:
            self.verdict = "agree" if self.ok else "disagree"


@dataclass
class Comparison:
    """A table of rows for two runs or sets, with their labels and what differs between them."""

    label_a: str
    label_b: str
    rows: list
    window: str
    differences: list  # (kind, text): kind 'model' | 'engine' | 'scene'
    values_a: dict = field(default_factory=dict)
    values_b: dict = field(default_factory=dict)
    pairing: str = ""  # how the differences were formed: "paired on K packings ..." or "unpaired (Welch) ..."
    selection: list = field(default_factory=list)  # lines of :func:`selection_check`, one per side that lost pairs

    @property
    def verdict(self) -> str:
        """'disagree' if any row disagrees, 'agree' if every row agrees, else 'inconclusive'
        (:func:`compare.crossval.decision.table_verdict`)."""
        return dc.table_verdict([r.verdict for r in self.rows])

    @property
    def agree(self) -> bool:
        return self.verdict == "agree"

    def names(self, verdict: str) -> list[str]:
        return [r.name for r in self.rows if r.verdict == verdict]


def observe_run(run: Run, transient: int | None = None) -> dict[str, Value]:
    """The observables of one run over its analysis window, keyed by name (see the module docstring).

    transient: steps excluded instead of the scene's window (the window then runs to the end of the run).
    """
    s, sc = run.series, run.scene
    try:
        first, last = windows.analysis_window(sc, int(s["step"][-1]), transient)
        window = window_text(sc, first, last)
        sc = scene_with_window(sc, first, last)
        out = {}
        out["heap_angle"] = value(summary.heap_estimate(s, sc), "deg", window)
        means = summary.time_means(s, sc)
        out["coordination"] = value(means["coordination"], "contacts/particle", window)
        for name, _, _ in WALL_COMPONENTS:
            out[name] = value(means[name], "dyn", window)
        if drive_frequency(sc) is not None:
            out.update(observe_cycles(s, sc))
    except ValueError as err:
        raise BadInput(f"{run.path}: {err}") from None
    return out


def scene_with_window(scene: dict, first: int, last: int) -> dict:
    """A copy of ``scene`` whose resolved window is [first, last] (for a window given on the command line)."""
    obs = {**scene["observables"], "transient_steps": first, "window_steps": last - first}
    return {**scene, "observables": obs}


def observe_cycles(series: dict, scene: dict) -> dict[str, Value]:
    """Cycle summaries and phase profiles c(φ), f_s(φ) over the complete cycles of the scene's analysis window
    (:func:`compare.observables.summary.vibration_cycles`)."""
    cycles = summary.vibration_cycles(series, scene)
    profiles = {"c(phi)": cycles["c_profile"], "f_s(phi)": cycles["fs_profile"]}
    cwin = f"cycles {int(profiles['c(phi)'].cycles[0])}-{int(profiles['c(phi)'].cycles[-1])}"
    out = {}
    for key, unit in (("c_down_minus_up", "contacts/particle"), ("fs_net", "dyn"), ("fs_cos", "dyn")):
        out[key] = value(cycles[key], unit, cwin)
    for key, prof in profiles.items():
        unit = "contacts/particle" if key == "c(phi)" else "dyn"
        out[key] = value(stats.Estimate(float(np.mean(prof.mean)), math.nan, len(prof.cycles), prof.window,
                                        len(prof.cycles) > 1), unit, cwin, (prof.centres, prof.mean, prof.se))
    return out


def combine(values: list[Value]) -> Value:
    """Seed mean of one observable over runs (:func:`compare.observables.stats.seed_mean` with ``own_floor``).

    With one run its own (block or cycle) error and dof are kept (``keep_single``). With K >= 2 runs the error is
    the seed spread s/√K but never less than the runs' own errors combined, sqrt(Σ se_i²)/K (with 2–3 seeds the
    spread alone can come out accidentally small); its dof are K − 1 (the spread's, the smaller of the two), and
    it is reliable whatever the runs' own errors are, because independent seeds give independent means.
    Profiles are combined bin by bin by the same rule.
    """
    first, k = values[0], len(values)
    per_run = [v.mean for v in values]
    if k == 1:
        return dataclasses.replace(first, per_run=per_run)
    text = first.window_text + f", {k} seeds"
    if first.profile is not None:
        bins = stats.seed_mean([stats.Estimate(v.profile[1], v.profile[2], v.n) for v in values], own_floor=True)
        return value(stats.Estimate(float(bins.mean.mean()), math.nan, k, None, True, bins.dof), first.unit, text,
                     (first.profile[0], bins.mean, bins.se), per_run)
    est = stats.seed_mean(values, own_floor=True)
    return value(est, first.unit, text, per_run=per_run)


def observe_bulk(run: Run, transient: int | None = None) -> dict[str, Value]:
    """The bulk observables of one run (:mod:`compare.observables.bulk`) over the scene's window."""
    try:
        start, end = windows.analysis_window(run.scene, int(run.series["step"][-1]), transient)
    except ValueError as err:
        raise BadInput(f"{run.path}: {err}") from None
    text = window_text(run.scene, start, end)
    sc = run.scene
    masses = disc_masses(np.asarray(run.series["radius"], float), sc["particles"]["density"], sc["options"]["mass"])
    ke = bulk.kinetic_energy_per_disc(run.series, start, end)
    com = bulk.com_height(run.series, masses, start, end)
    prof = bulk.packing_profile(run.series, sc, start, end)
    return {"kinetic_energy": value(ke, "erg", text), "com_height": value(com, "cm", text),
            "packing(y)": value(stats.Estimate(float(prof.mean.mean()), math.nan, prof.n, None, prof.reliable),
                                "1", text + " (snapshots)", (prof.centres, prof.mean, prof.se))}


def observe_all(run: Run, transient: int | None = None) -> dict[str, Value]:
    """Every observable of one run: :func:`observe_run` and :func:`observe_bulk`."""
    return {**observe_run(run, transient), **observe_bulk(run, transient)}


TOLERANCE_OF = {"heap_angle": tol.HEAP_ANGLE, "coordination": tol.COORDINATION, "c_down_minus_up": tol.CONTRAST,
                "fs_net": tol.SHEAR_SUMMARY, "fs_cos": tol.SHEAR_SUMMARY, "c(phi)": tol.COORDINATION_PROFILE,
                "f_s(phi)": tol.SHEAR_FORCE_PROFILE, "kinetic_energy": tol.KINETIC_ENERGY,
                "com_height": tol.COM_HEIGHT, "packing(y)": tol.PACKING_PROFILE}


def tolerance_for(name: str) -> tol.Tolerance:
    if name.startswith("F_"):
        return tol.WALL_FORCE
    return TOLERANCE_OF[name]


def run_values(values: list[Value], k: int | None) -> np.ndarray:
    """The per-run means (K,) of one observable, or of bin ``k`` of its profile, over a set's runs."""
    return np.array([v.mean if k is None else v.profile[1][k] for v in values], float)


def bin_differences(a: Value, b: Value, per_a: list[Value] | None, per_b: list[Value] | None) -> list[dc.Difference]:
    """A − B of one observable, one Difference per bin of a profile (one for a scalar): paired over the runs of
    ``per_a``/``per_b`` (run i of each from the same packing) when given, else unpaired from the sets' seed means
    (:func:`combine`: se and dof of the seed spread, or a single run's own)."""
    bins = [None] if a.profile is None else range(len(a.profile[1]))
    if per_a is not None and len(per_a) >= 2:
        return [dc.paired(run_values(per_a, k), run_values(per_b, k)) for k in bins]
    if a.profile is None:
        return [dc.unpaired(a.mean, a.se, a.degrees, b.mean, b.se, b.degrees)]
    return [dc.unpaired(float(a.profile[1][k]), float(a.profile[2][k]), a.degrees, float(b.profile[1][k]),
                        float(b.profile[2][k]), b.degrees) for k in bins]


def row_floor(name: str, a: Value, b: Value, weight: float) -> float:
    """The row's physical threshold in its unit (:mod:`compare.crossval.tolerances`)."""
    magnitude = max(abs(a.mean), abs(b.mean)) if math.isfinite(a.mean) and math.isfinite(b.mean) else math.nan
    return tolerance_for(name).threshold(weight, magnitude)


def row_test(name: str, a: Value, b: Value, weight: float, per_a: list[Value] | None = None,
             per_b: list[Value] | None = None) -> dc.RowTest:
    """What the table rule needs of one row: its differences, floor and reliability."""
    if a.profile is not None and len(a.profile[1]) != len(b.profile[1]):
        raise BadInput(f"{name}: profiles have {len(a.profile[1])} and {len(b.profile[1])} bins")
    return dc.RowTest(tuple(bin_differences(a, b, per_a, per_b)), row_floor(name, a, b, weight),
                      a.reliable and b.reliable)


def build_row(name: str, a: Value, b: Value, test: dc.RowTest, verdict: str, n_rows: int) -> Row:
    """The displayed row: for a profile the bin with the widest equivalence bound stands for it."""
    bounds = [abs(d.value) + dc.t_quantile(1 - dc.ALPHA_EQUIVALENCE, d.dof) * d.se if d.usable else math.inf
              for d in test.differences]
    k = int(np.argmax(bounds))
    d = test.differences[k]
    n_bins = len(test.differences)
    detect = dc.detectable(d.se, d.dof, dc.ALPHA_FAMILY / (n_rows * n_bins)) if d.usable else math.nan
    if a.profile is None:
        shown = (a.mean, a.se, b.mean, b.se)
        note = ""
    else:
        shown = (float(a.profile[1][k]), float(a.profile[2][k]), float(b.profile[1][k]), float(b.profile[2][k]))
        note = f"worst of {n_bins} bins: {a.profile[0][k]:.3f}; "
    if not test.reliable:
        note += "se unreliable (short window); "
    elif not d.usable:
        note += "no usable error; "
    elif verdict == "inconclusive":
        note += "bound > floor (more seeds); " if bounds[k] > test.floor else "within the floor, not shown; "
    if d.paired and d.correlation is not None:
        note += f"r = {d.correlation:.2f}; "
    return Row(name, *shown, d.value, d.se, bounds[k] if math.isfinite(bounds[k]) else math.nan,
               verdict == "agree", a.unit, note, verdict, detect, test.floor, d.dof, d.paired, d.n, d.correlation,
               test)


def compare_values(name: str, a: Value, b: Value, weight: float) -> Row:
    """One row compared on its own (a table of one row): unpaired, from the two values."""
    test = row_test(name, a, b, weight)
    return build_row(name, a, b, test, dc.table_verdicts([test])[0], 1)


def flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


IGNORED_SCENE_KEYS = ("name", "description", "run.checkpoint_every", "run.skin")  # no effect on the physics


def differences(meta_a: dict, meta_b: dict) -> list[tuple[str, str]]:
    """What differs between two runs' set-ups, classified:

    * 'model': the contact law (native ``hertz-mindlin`` is a different model than Eq. (1): radius-dependent
      kno, damping ∝ δ^¼, kso·sqrt(δ), truncated incremental shear, F_n clipped) or a law option;
    * 'engine': the engine (YADE vs reference: summation order, first-order shear rotation), the
      integrator (Gear vs leapfrog: O(dt²) vs O(dt⁴)-class truncation errors) and the time step, with the
      step counts that keep the same times at it (run.steps, sampling, transient and window in steps);
    * 'scene': any other scene parameter (these runs are then not of the same system).
    """
    out = []
    fa, fb = flatten(meta_a.get("scene", {})), flatten(meta_b.get("scene", {}))
    if meta_a.get("law") != meta_b.get("law"):
        out.append(("model", f"law {meta_a.get('law')} vs {meta_b.get('law')}"
                             + (" (native Hertz-Mindlin is a different model than Eq. 1)"
                                if "hertz-mindlin" in (meta_a.get("law"), meta_b.get("law")) else "")))
    dt_ratio = time_step_ratio(fa, fb)
    for key in sorted(set(fa) | set(fb)):
        if key in IGNORED_SCENE_KEYS or fa.get(key) == fb.get(key):
            continue
        if key not in fa or key not in fb:
            out.append(("scene", f"{key} present on one side only (scene schema versions differ)"))
            continue
        if key == "run.dt" or (key in STEP_COUNT_KEYS and same_time(fa[key], fb[key], dt_ratio)):
            out.append(("engine", f"{key}: {fa.get(key)!r} vs {fb.get(key)!r}"
                                  + (" (the same time at the other dt)" if key != "run.dt" else "")))
            continue
        kind = "model" if key.startswith("options.") else "scene"
        out.append((kind, f"{key}: {fa.get(key)!r} vs {fb.get(key)!r}"))
    if meta_a.get("engine") != meta_b.get("engine"):
        out.append(("engine", f"engine {meta_a.get('engine')} vs {meta_b.get('engine')}"))
    ia, ib = (str((m.get("integrator") or {}).get("name", "?")).split()[0] for m in (meta_a, meta_b))
    if ia != ib:
        out.append(("engine", f"integrator {ia} vs {ib}"))
    return out


STEP_COUNT_KEYS = ("run.steps", "run.sample_every", "run.snapshot_every", "observables.transient_steps",
                   "observables.window_steps")


def time_step_ratio(scene_a: dict, scene_b: dict) -> float:
    """dt_b / dt_a of two flattened scenes (1 when either lacks run.dt)."""
    dt_a, dt_b = scene_a.get("run.dt"), scene_b.get("run.dt")
    return dt_b / dt_a if dt_a and dt_b else 1.0


def same_time(steps_a, steps_b, dt_ratio: float) -> bool:
    """Whether ``steps_a`` steps at dt_a last as long as ``steps_b`` at dt_b = dt_ratio · dt_a."""
    try:
        return dt_ratio != 1.0 and math.isclose(float(steps_a), float(steps_b) * dt_ratio, rel_tol=1e-9)
    except (TypeError, ValueError):
        return False


def check_comparable(a: list[Run], b: list[Run]) -> None:
    n = {len(r.series["radius"]) for r in a + b}
    if len(n) != 1:
        raise BadInput(f"runs hold different numbers of discs: {sorted(n)}")
    vib = {drive_frequency(r.scene) is not None for r in a + b}
    if len(vib) != 1:
        raise BadInput("some runs are vibrated and some are not")


def packing_of(run: Run) -> str | None:
    """The SHA-256 of the packing file a run started from (meta.json's packing.hash), None if not recorded."""
    packing = run.meta.get("packing") or {}
    return packing.get("hash") if isinstance(packing, dict) else None


def shared_packings(a: list[Run], b: list[Run]) -> tuple[list[Run], list[Run], str]:
    """The runs to compare and how: paired — run i of each side from the same packing — when the two sides are
    the same scene (no 'scene' difference) and share at least two packings, each at most once per side; the
    runs of a packing the other side lacks (its run failed) are dropped with it. Otherwise unpaired (Welch),
    all runs kept. Returns (a, b, a line saying which and why)."""
    keys_a, keys_b = [packing_of(r) for r in a], [packing_of(r) for r in b]
    if any(kind == "scene" for kind, _ in differences(a[0].meta, b[0].meta)):
        return a, b, "unpaired (Welch): the scenes differ"
    if None in keys_a + keys_b or len(set(keys_a)) < len(keys_a) or len(set(keys_b)) < len(keys_b):
        return a, b, "unpaired (Welch): packings not recorded, or repeated within a side"
    common = [k for k in keys_a if k in set(keys_b)]
    if len(common) < 2:
        return a, b, "unpaired (Welch): the sides share fewer than 2 packings"
    pa = [a[keys_a.index(k)] for k in common]
    pb = [b[keys_b.index(k)] for k in common]
    dropped = len(a) + len(b) - 2 * len(common)
    return pa, pb, (f"paired on {len(common)} packings" + (f" ({dropped} run(s) without a partner dropped)"
                                                             if dropped else ""))


def compare_sets(a: list[Run], b: list[Run], transient: int | None = None, only: list[str] | None = None,
                 skip: tuple = (), observed: dict | None = None) -> Comparison:
    """Compare two sets of runs (one or more seeds each) observable by observable (``only`` these, none of
    ``skip``): paired when they share packings (:func:`shared_packings`), the verdicts decided across the
    table (:func:`compare.crossval.decision.table_verdicts`). ``observed``: a cache of :func:`observe_all` by
    run directory, for a caller that compares the same runs (read from disk, unchanged) in several tables."""
    check_comparable(a, b)
    given_a, given_b = a, b
    a, b, pairing = shared_packings(a, b)
    per_a, per_b = [observe_cached(r, transient, observed) for r in a], [observe_cached(r, transient, observed)
                                                                         for r in b]
    paired = pairing.startswith("paired")
    names = [k for k in per_a[0] if all(k in p for p in per_a + per_b) and (only is None or k in only)
             and k not in skip]
    va = {k: combine([p[k] for p in per_a]) for k in names}
    vb = {k: combine([p[k] for p in per_b]) for k in names}
    weight = total_weight(a[0])
    tests = [row_test(k, va[k], vb[k], weight, [p[k] for p in per_a] if paired else None,
                      [p[k] for p in per_b] if paired else None) for k in names]
    verdicts = dc.table_verdicts(tests)
    selection = [line for side, given, runs, kept in (("A", given_a, a, va), ("B", given_b, b, vb)) if paired
                 for line in selection_check(side, without(given, runs), kept.get("heap_angle"), transient, observed)]
    rows = [build_row(k, va[k], vb[k], t, v, len(names)) for k, t, v in zip(names, tests, verdicts)]
    window = "; ".join(sorted({without_seeds(va["heap_angle"].window_text),
                               without_seeds(vb["heap_angle"].window_text)})) if "heap_angle" in va else ""
    if "c(phi)" in va:
        window += f"; phase averages over {va['c(phi)'].window_text}"
    return Comparison(set_label(a), set_label(b), rows, window, differences(a[0].meta, b[0].meta), va, vb,
                      pairing, selection)


def without(runs: list[Run], kept: list[Run]) -> list[Run]:
    """The runs of ``runs`` that are not in ``kept`` (by identity: a table's runs are the objects it was given)."""
    ids = {id(r) for r in kept}
    return [r for r in runs if id(r) not in ids]


def selection_check(side: str, lone: list[Run], kept: Value | None, transient: int | None,
                    observed: dict | None) -> list[str]:
    """Are the packings a paired table dropped (the other side's run failed) like the ones it kept? One line:
    this side's heap angle on the dropped packings (its runs there completed) against ``kept``, its seed mean on
    the kept ones, the difference in their standard errors (seed means, :func:`combine`). Several se say the
    failures picked packings of another heap, so the table is a selection; a description, not a verdict. None
    when nothing was dropped or the table has no heap angle."""
    name = "heap_angle"
    dropped = [v[name] for v in (observe_cached(r, transient, observed) for r in lone) if name in v]
    if not dropped or kept is None:
        return []
    out = combine(dropped)
    diff, se = out.mean - kept.mean, math.hypot(out.se, kept.se)
    size = f"{diff / se:+.1f} se" if se > 0 and math.isfinite(se) else "no error"
    return [f"Selection check: {side}'s {name} on the {len(dropped)} packing(s) dropped {fmt(out.mean, 0)} ± "
            f"{fmt(out.se, 0)} {out.unit} against {fmt(kept.mean, 0)} ± {fmt(kept.se, 0)} on the "
            f"{len(kept.per_run)} kept (difference {fmt(diff, 0)}, {size})."]


def observe_cached(run: Run, transient: int | None, observed: dict | None) -> dict[str, Value]:
    """:func:`observe_all` of ``run``, kept in ``observed`` (keyed by run directory and transient) when given."""
    if observed is None:
        return observe_all(run, transient)
    key = (str(run.path), transient)
    if key not in observed:
        observed[key] = observe_all(run, transient)
    return observed[key]


def without_seeds(window: str) -> str:
    """A set's window text without the ", K seeds" that :func:`combine` appends."""
    head, _, tail = window.rpartition(", ")
    return head if tail.endswith(" seeds") else window


def set_label(runs: list[Run]) -> str:
    seeds = [r.meta.get("seed") for r in runs]
    return f"{runs[0].label} ({len(runs)} run{'s' if len(runs) > 1 else ''}, seeds {','.join(map(str, seeds))})"


def compare_paths(a_paths, b_paths, transient: int | None = None) -> Comparison:
    return compare_sets(load_runs(a_paths), load_runs(b_paths), transient)


# -- tier 1: trajectories -----------------------------------------------------------------------------------
def trajectory_differences(a: Run, b: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Differences of two runs from the same initial state: (snapshot steps, max_i |x_A - x_B| in cm, sample
    steps, max_w |F_A - F_B| / W), each over the steps both runs hold; raises BadInput for different packings or
    sampling."""
    sa, sb = a.series, b.series
    # 1e-10 cm: above the 1e-12 cm chaos seed (tolerances.CHAOS_SEED), far below any two settled packings' difference
    if not np.array_equal(sa["radius"], sb["radius"]) or not np.allclose(sa["snap_pos"][0], sb["snap_pos"][0],
                                                                          rtol=0, atol=1e-10):
        raise BadInput(f"{a.path} and {b.path} do not start from the same packing")
    if not (np.array_equal(sa["step"][:2], sb["step"][:2]) and np.array_equal(sa["snap_step"][:2], sb["snap_step"][:2])):
        raise BadInput("runs are sampled at different steps")
    n_s = min(len(sa["snap_step"]), len(sb["snap_step"]))
    n_t = min(len(sa["step"]), len(sb["step"]))
    dx = np.abs(sa["snap_pos"][:n_s] - sb["snap_pos"][:n_s]).max(axis=(1, 2))
    df = np.abs(sa["wall_force"][:n_t] - sb["wall_force"][:n_t]).max(axis=(1, 2)) / total_weight(a)
    return sa["snap_step"][:n_s], dx, sa["step"][:n_t], df


def compare_trajectories(a: Run, b: Run, horizon: int = tol.TRAJECTORY_HORIZON,
                         position_tol: float = tol.POSITION, force_tol: float = tol.TRAJECTORY_FORCE) -> Comparison:
    """Max position difference (cm) and max wall-force difference (in units of the weight W) over the first
    ``horizon`` steps of two runs from the same initial state; also reports the whole run (not checked)."""
    snap_step, dx, step, df = trajectory_differences(a, b)
    snap_in, samp_in = snap_step <= horizon, step <= horizon
    weight = total_weight(a)
    rows = [
        Row(f"max|dx| (<= step {horizon})", float(dx[snap_in].max()), math.nan, 0.0, math.nan,
            float(dx[snap_in].max()), math.nan, position_tol, bool(dx[snap_in].max() <= position_tol), "cm",
            f"whole run ({int(snap_step[-1])} steps): {dx.max():.2e} cm (not checked)"),
        Row(f"max|dF|/W (<= step {horizon})", float(df[samp_in].max()), math.nan, 0.0, math.nan,
            float(df[samp_in].max()), math.nan, force_tol, bool(df[samp_in].max() <= force_tol), "W",
            f"W = {weight:.1f} dyn; whole run: {df.max():.2e} W (not checked)"),
    ]
    contacts = a.series["n_contacts"][:len(step)][samp_in]
    note = (f"contacts in the horizon: {int(contacts.min())}..{int(contacts.max())}"
            if len(contacts) else "no samples in the horizon")
    return Comparison(a.label, b.label, rows, f"steps 0-{horizon}; {note}", differences(a.meta, b.meta))


# -- output ---------------------------------------------------------------------------------------------------
def fmt(x: float, width: int = 10) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-".rjust(width)
    ax = abs(x)
    text = f"{x:.3g}" if (ax >= 1e-2 and ax < 1e4) or ax == 0 else f"{x:.2e}"
    return text.rjust(width)


VERDICT_TEXT = {"agree": "agree", "inconclusive": "inconclusive", "disagree": "DISAGREE"}


def overall_text(c: Comparison) -> str:
    """One line: 'all agree', 'DISAGREE in ...' (and inconclusive rows), or 'INCONCLUSIVE in ...'."""
    bad, open_ = c.names("disagree"), c.names("inconclusive")
    if bad:
        return "DISAGREE in " + ", ".join(bad) + (f"; inconclusive: {', '.join(open_)}" if open_ else "")
    if open_:
        return "INCONCLUSIVE in " + ", ".join(open_) + " (errors too large to decide; none disagrees)"
    return "all agree"


RULE_TEXT = (f"rule: agree = TOST at {dc.ALPHA_EQUIVALENCE:.0%} (bound = |A-B| + t se_c within the floor); "
             f"disagree = t-test of A = B, Holm across the table at {dc.ALPHA_FAMILY:.0%} family-wise, and "
             "|A-B| beyond the floor")


def format_table(c: Comparison) -> str:
    """The comparison as aligned text: one row per observable, then the verdict and what differs.

    Columns: A, B with their se; A − B; se_c (of the difference: paired or Welch); bound (statistical rows:
    |A − B| + t_{1−α,ν} se_c, within the floor for "agree"; trajectories: the tolerance); detect (the |A − B|
    the disagreement test flags with 80 % probability); floor (the physical threshold).
    """
    head = (f"A = {c.label_a}\nB = {c.label_b}\nwindow: {c.window}\n"
            + (f"differences: {c.pairing}\n{RULE_TEXT}\n" if c.pairing else "")
            + f"{'observable':<24}{'A':>10} {'± se':>9}{'B':>11} {'± se':>9}{'A-B':>11}{'se_c':>10}{'bound':>10}"
            f"{'detect':>10}{'floor':>10}  verdict")
    lines = [head, "-" * len(head.splitlines()[-1])]
    for r in c.rows:
        lines.append(f"{r.name:<24}{fmt(r.a)} {fmt(r.a_se, 9)}{fmt(r.b, 11)} {fmt(r.b_se, 9)}{fmt(r.difference, 11)}"
                     f"{fmt(r.se_combined)}{fmt(r.bound)}{fmt(r.detectable)}{fmt(r.threshold)}  "
                     f"{VERDICT_TEXT[r.verdict]}  [{r.unit}] {r.note}".rstrip())
    lines.append(f"overall: {overall_text(c)}")
    if c.differences:
        lines.append("set-ups differ in:")
        lines += [f"  [{kind}] {text}" for kind, text in c.differences]
    else:
        lines.append("set-ups identical (same engine, law, integrator and scene)")
    return "\n".join(lines)
