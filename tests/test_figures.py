"""Every figure says what its error bars are and how many seeds each point rests on, with units on its axes.

Each figure function is built from small synthetic inputs and its matplotlib objects are read back (legend and
label texts, errorbar containers and their points, the fitted line's values, hatched cells), never its pixels:
``Figure.savefig`` is replaced by a recorder, so nothing is written and the figure stays inspectable after the
function closes it. The shared wording is :mod:`compare.plotting`; the cross-validation forest is tested in
tests/test_xval_report.py, the movies' resolution in tests/test_movie.py.
"""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.container import ErrorbarContainer  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from compare import plotting  # noqa: E402
from compare.crossval import comparison, figures  # noqa: E402
from compare.execution.sweep_results import PointResult, plot_results  # noqa: E402
from compare.observables import transition  # noqa: E402
from compare.observables.heap import Stroboscopic  # noqa: E402
from compare.observables.phase import PhaseProfile  # noqa: E402
from compare.observables.stats import Estimate  # noqa: E402
from compare.studies import mono_shear, mu_pw_transition, shear_drift, vibrated_map  # noqa: E402
from compare.studies.shared import plots  # noqa: E402
from reference.scenes import load_scene  # noqa: E402


@pytest.fixture
def saved(monkeypatch):
    """The figures the code under test saves, in order (nothing is written)."""
    out = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *args, **kwargs: out.append(self))
    return out


def legend_texts(ax) -> list[str]:
    """The legend's entries and its title (if any), each on one line."""
    legend = ax.get_legend()
    if legend is None:
        return []
    texts = [t.get_text() for t in legend.get_texts()] + [t for t in [legend.get_title().get_text()] if t]
    return [t.replace(":\n", ": ") for t in texts]


def errorbars(ax) -> list[ErrorbarContainer]:
    return [c for c in ax.containers if isinstance(c, ErrorbarContainer)]


def points_of(container: ErrorbarContainer) -> tuple[np.ndarray, np.ndarray]:
    line = container.lines[0]
    return np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)


def bar_lengths(container: ErrorbarContainer) -> np.ndarray:
    """Each point's bar length (0 where a point has none), from the bars' line segments."""
    (bars,) = container.lines[2]
    return np.array([np.ptp(np.asarray(s)[:, 1]) if len(s) else 0.0 for s in bars.get_segments()])


def annotations(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def assert_units(ax, x: bool = True) -> None:
    """The y label and (unless the x axis is shared with a panel below, ``x`` False) the x label carry a unit in
    parentheses."""
    for label in (ax.get_xlabel(), ax.get_ylabel())[0 if x else 1:]:
        assert "(" in label and ")" in label, label


# -- the shared wording --------------------------------------------------------------------------------------
def test_counts_and_error_text():
    assert plotting.count_text([8, 8, 8]) == "n = 8 seeds"
    assert plotting.count_text([2, 8, 4]) == "n = 2–8 seeds"
    assert plotting.count_text([1]) == "n = 1 seed"
    assert plotting.error_text([3, 3]) == "mean ± 1 s.e. over n = 3 seeds"
    assert plotting.error_text([3, 1]) == "mean ± 1 s.e. over n = 3 seeds; 1 seed: no error bar (open marker)"
    assert plotting.error_text([1], one="its own") == "1 seed: its own"
    assert plotting.per_seed_text(4) == "one line per seed (n = 4 seeds), no error bars"


def test_seed_errorbar_draws_every_point_bars_where_there_is_an_error_and_the_counts():
    fig = Figure()
    ax = fig.subplots()
    c = plotting.seed_errorbar(ax, [1, 2, 3], [5.0, 6.0, 7.0], [0.5, math.nan, 1.0], [4, 1, 4], "A")
    x, y = points_of(c)
    assert x.tolist() == [1, 2, 3] and y.tolist() == [5, 6, 7]
    np.testing.assert_allclose(bar_lengths(c), [1.0, 0.0, 2.0])  # ± 1 s.e.: the bar spans 2 se
    assert c.get_label() == "A:\nmean ± 1 s.e. over n = 4 seeds; 1 seed: no error bar (open marker)"
    assert annotations(ax) == ["n=4", "n=1", "n=4"]
    open_markers = [ln for ln in ax.lines if ln.get_markerfacecolor() == "white"]
    assert len(open_markers) == 1 and open_markers[0].get_xdata().tolist() == [2.0]
    ax2 = Figure().subplots()
    plotting.seed_errorbar(ax2, [1, 2], [1, 2], [0.1, 0.1], [3, 3], "B")
    assert annotations(ax2) == []  # uniform counts: the legend says them once
    c = plotting.seed_errorbar(ax2, [1, 2], [1, 2], [0.1, math.nan], [3, 1], "C", one="its own blocks")
    assert c.get_label().endswith("1 seed: its own blocks; open marker: no error bar")  # a promised bar missing


# -- the studies' shared figures -----------------------------------------------------------------------------
def test_estimates_against_says_seeds_and_single_seed_errors(saved, tmp_path):
    lines = {"reference": ([0.5, 1.0, 2.0], [Estimate(0.1, 0.4, 8), Estimate(5.0, 1.0, 8), Estimate(20.0, 2.0, 5)],
                           [8, 8, 1]),
             "YADE": ([0.5, 1.0, 2.0], [Estimate(0.2, 0.5, 2), None, Estimate(18.0, 1.0, 2)], [2, 0, 2])}
    plots.estimates_against("sidewall friction μ_pw (dimensionless)", lines, tmp_path / "f.png", {2.0: 20.0})
    (ax,) = saved[0].axes
    bars = errorbars(ax)
    assert [len(points_of(c)[0]) for c in bars] == [3, 2]  # the missing estimate is left out
    texts = legend_texts(ax)
    assert "reference: mean ± 1 s.e. over n = 8 seeds; 1 seed: ± 1 s.e. of its time average (blocks)" in texts
    assert "YADE: mean ± 1 s.e. over n = 2 seeds" in texts and "paper (quoted)" in texts
    assert annotations(ax) == ["n=8", "n=8", "n=1"]
    np.testing.assert_allclose(bar_lengths(bars[0]), [0.8, 2.0, 4.0])
    assert_units(ax)


def profile(mean, se, cycles=30) -> PhaseProfile:
    centres = (np.arange(len(mean)) + 0.5) / len(mean)
    return PhaseProfile(centres, np.asarray(mean, float), np.asarray(se, float), np.zeros((cycles, len(mean))),
                        np.arange(cycles))


def test_phase_panels_are_one_run_over_its_cycles(saved, tmp_path):
    curves = {"reference (seed 1)": {"c": profile([3.0, 2.5, 2.8, 3.1], [0.1] * 4),
                                     "fs": profile([1.0, -2.0, 0.5, 3.0], [0.3] * 4)}}
    plots.phase_panels(curves, tmp_path / "p.png")
    axes = saved[0].axes
    for ax in axes:
        (c,) = errorbars(ax)
        assert len(points_of(c)[0]) == 4
        assert_units(ax)
    assert legend_texts(axes[0]) == ["reference (seed 1): mean ± 1 s.e. over n = 30 cycles"]


def test_per_cycle_panels_say_one_line_per_seed(saved, tmp_path):
    strobe = Stroboscopic(np.arange(5), np.linspace(0, 4, 5), np.linspace(0, 0.2, 5), np.zeros(3), np.zeros(3), 0.0)
    plots.per_cycle_panels({"reference": [(1, strobe), (2, strobe)]}, tmp_path / "c.png")
    top, bottom = saved[0].axes
    assert "one line per seed (n = 2 seeds), no error bars" in legend_texts(top)
    assert not errorbars(top) and len(top.lines) == 3  # two seeds and the zero line
    assert_units(bottom)


def synthetic_run(seed: int, snapshots: int = 6) -> tuple[dict, dict]:
    """(meta, series) of a made-up sheared run in the asym-shear box: columns of discs whose tops tilt."""
    scene = load_scene("asym-shear", {"observables.transient_steps": 200, "run.steps": 1000})
    xs = np.arange(0.15, 2.9, 0.2)
    pos = np.array([[(x, y) for x in xs for y in np.arange(0.1, 1.0, 0.2)] for _ in range(snapshots)])
    pos[:, :, 1] *= 1 + 0.05 * seed * pos[:, :, 0] / 3
    steps = np.arange(snapshots) * 200
    return {"scene": scene, "seed": seed}, {
        "step": steps, "snap_step": steps, "snap_pos": pos, "radius": np.full(pos.shape[1], 0.1),
        "wall_pos": np.tile([[0.0, 0.0], [3.0, 0.0], [0.0, 0.0]], (snapshots, 1, 1))}


def test_configurations_are_drawn_in_cm(saved, tmp_path):
    meta, series = synthetic_run(1)
    plots.configurations([("reference (seed 1)", meta["scene"], series)], tmp_path / "c.png")
    figures.configurations([synthetic_run(2)], ["YADE (seed 2)"], tmp_path / "d.png")
    for fig in saved:
        (ax,) = fig.axes
        assert ax.get_xlabel() == "x (cm)" and ax.get_ylabel() == "y (cm)"
        assert "seed" in ax.get_title() and not errorbars(ax)


def test_heap_angle_series_says_one_line_per_seed(saved, tmp_path):
    figures.heap_angle_series({"reference": [synthetic_run(1), synthetic_run(2), synthetic_run(3)]},
                              tmp_path / "t.png")
    ax = saved[0].axes[0]
    assert "one line per seed (n = 3 seeds), no error bars" in legend_texts(ax)
    assert_units(ax)


def value(mean, se, per_run, n) -> comparison.Value:
    centres = (np.arange(len(mean)) + 0.5) / len(mean)
    return comparison.value(Estimate(float(np.mean(mean)), math.nan, n), "dyn", "", (centres, np.asarray(mean),
                                                                                     np.asarray(se)), per_run)


def test_phase_profiles_of_sets_and_of_single_runs(saved, tmp_path):
    sets = {"reference": {"f_s(phi)": value([1.0, 2.0, 3.0], [0.1, 0.2, 0.1], [1.0, 2.0, 3.0], 3)},
            "YADE": {"f_s(phi)": value([1.5, 2.5, 3.5], [0.3, 0.3, 0.3], [2.0], 40)}}
    figures.phase_profiles(sets, tmp_path / "p.png")
    c_ax, fs_ax = saved[0].axes
    assert [len(points_of(c)[0]) for c in errorbars(fs_ax)] == [3, 3]
    labels = [c.get_label().replace(":\n", ": ") for c in errorbars(fs_ax)]
    assert labels == ["reference: mean ± 1 s.e. over n = 3 seeds (≥ their cycle errors combined)",
                      "YADE (1 seed): mean ± 1 s.e. over n = 40 cycles"]
    assert_units(fs_ax)


# -- the studies beyond the paper ----------------------------------------------------------------------------
MU = np.round(np.arange(0.5, 2.01, 0.1), 2)


def fine_sweep(seeds: int = 4) -> dict:
    rng = np.random.default_rng(3)
    out = {}
    for mu in MU:
        level = 15.0 * np.clip((mu - 0.7) / 0.5, 0, 1)
        out[float(mu)] = [{"theta": Estimate(level + rng.normal(0, 2.0), 0.5, 8),
                           **{k: 0.1 * level / 15 + rng.normal(0, 0.02) for k in
                              ("carried_left", "carried_right", "v_left", "v_right")}} for _ in range(seeds)]
    return out


def test_mu_pw_transition_draws_the_fitted_rise_through_the_fit(saved, tmp_path):
    fine = fine_sweep()
    wide = {0.7: fine[0.7][:2], 1.0: fine[1.0][:1]}
    theta = {mu: mu_pw_transition.over_seeds([r["theta"].mean for r in runs]) for mu, runs in fine.items()}
    rise = transition.rise_fit(list(theta), [e.mean for e in theta.values()], [e.se for e in theta.values()],
                               starts=60, widths=30)
    mu_pw_transition.figure_sweep(fine, wide, rise, tmp_path / "t.png")
    ax, bx = saved[0].axes
    narrow, broad = errorbars(ax)
    assert len(points_of(narrow)[0]) == len(MU) and len(points_of(broad)[0]) == 2
    np.testing.assert_allclose(points_of(narrow)[1], [e.mean for e in theta.values()])
    texts = legend_texts(ax)
    assert "W = 3, n = 150: mean ± 1 s.e. over n = 4 seeds" in texts
    assert "W = 6, n = 300: mean ± 1 s.e. over n = 2 seeds; 1 seed: no error bar (open marker)" in texts
    assert "single seeds (W = 3)" in texts
    (fit,) = [ln for ln in ax.lines if ln.get_label().startswith("fitted rise")]
    x, y = fit.get_xdata(), fit.get_ydata()
    np.testing.assert_allclose(y, rise.curve(x))
    # through the fit's own values: the flat level up to x0, level + height at the end of the rise
    assert np.interp(rise.x0, x, y) == pytest.approx(rise.level, abs=1e-9)
    assert np.interp(rise.x0 + rise.width, x, y) == pytest.approx(rise.level + rise.height, abs=1e-9)
    assert f"{rise.height:.1f}°" in fit.get_label()
    assert len(errorbars(bx)) == 4 and all("n = 4 seeds" in t for t in legend_texts(bx))
    assert_units(ax)
    assert_units(bx)


def test_mu_pw_sweep_without_a_fit_draws_no_fitted_line(saved, tmp_path):
    mu_pw_transition.figure_sweep(fine_sweep(), {}, None, tmp_path / "t.png")
    assert not [ln for ln in saved[0].axes[0].lines if ln.get_label().startswith("fitted rise")]


def test_hysteresis_loops_have_seed_errors(saved, tmp_path):
    centres = np.array([0.55, 0.65, 0.75])
    loops = {"ramp=0.25/cm": [transition.Loop(centres, np.array([0.0, 1.0, np.nan]), np.array([2.0, 3.0, 4.0]), 1.0),
                              transition.Loop(centres, np.array([1.0, 2.0, 5.0]), np.array([3.0, 4.0, 5.0]), 1.0)]}
    mu_pw_transition.figure_loops(loops, tmp_path / "h.png")
    (ax,) = saved[0].axes
    up, down = errorbars(ax)
    np.testing.assert_allclose(points_of(up)[1], [0.5, 1.5, 5.0])
    np.testing.assert_allclose(bar_lengths(up), [1.0, 1.0, 0.0])  # s.e. of two seeds 0.5; one seed: none
    assert "ramp=0.25/cm: μ_pw rising: mean ± 1 s.e. over n = 2 seeds; 1 seed: no error bar (open marker)" in \
        legend_texts(ax)
    assert annotations(ax) == ["n=2", "n=2", "n=1"]
    assert_units(ax)


def test_heaping_map_shows_errors_seeds_and_undecided_cells(saved, tmp_path):
    runs = {(1.0, 10.0): [9.0, 10.0, 11.0],  # a heap: shown above 2°
            (1.0, 20.0): [0.0, 6.0, 1.0],    # undecided
            (2.0, 10.0): [4.0],              # one seed
            (2.0, 20.0): []}                 # every run blew up
    grid = {k: {"runs": [{"theta": t} for t in v], "failed": [] if v else ["blew up"], "amplitude": 0.1}
            for k, v in runs.items()}
    vibrated_map.figure(grid, tmp_path / "m.png")
    ax = saved[0].axes[0]
    hatches = {(p.get_x() + 0.5, p.get_y() + 0.5): p.get_hatch() for p in ax.patches if isinstance(p, Rectangle)
               and p.get_hatch()}
    assert hatches == {(1, 0): vibrated_map.UNDECIDED_HATCH, (0, 1): vibrated_map.ONE_SEED_HATCH}
    cells = annotations(ax)
    assert "10° ± 1°\nn = 3" in cells and "2° ± 2°\nn = 3" in cells and "4°\nn = 1" in cells
    assert "1× blew up" in cells
    title = ax.get_title()
    assert "mean ± 1 s.e. over n = 3 seeds" in title and "1 seed: no s.e." in title
    assert "neither shown nor excluded" in title
    assert_units(ax)


def drift_run(seed: int) -> dict:
    centres = np.arange(0.5, 10, 1.0)
    return {"block_centres": centres, "theta_blocks": 10 + seed + 0.1 * centres, "jam_blocks_left": 0.5 + 0 * centres,
            "episodes_left": (np.array([0.01, 0.1, 1.0]), np.array([0.02, 0.3]))}


def test_shear_drift_figures_say_seeds_and_no_error_bars(saved, tmp_path):
    groups = {"history=total,mass=disc": [drift_run(1), drift_run(2)], "history=truncated,mass=disc": [drift_run(3)]}
    shear_drift.figure(groups, tmp_path / "d.png")
    shear_drift.figure_episodes(groups["history=total,mass=disc"], tmp_path / "e.png")
    top, bottom = saved[0].axes
    texts = legend_texts(top)
    assert "history=total,mass=disc (n = 2 seeds)" in texts and "history=truncated,mass=disc (n = 1 seed)" in texts
    assert "one line per seed, no error bars" in texts
    assert "history=total,mass=disc: one line per seed (n = 2 seeds), no error bars" in legend_texts(bottom)
    assert_units(top, x=False)
    assert_units(bottom)
    (ax,) = saved[1].axes
    assert "pooled over n = 2 seeds" in ax.get_ylabel() and "no error bars" in ax.get_ylabel()
    assert_units(ax)


def test_mono_order_figure_says_seeds_and_no_error_bars(saved, tmp_path):
    history = [{"psi6_bulk": 0.8, "psi4_bulk": 0.2}, {"psi6_bulk": 0.7, "psi4_bulk": 0.3}]
    results = {(start, 0.2, 3.0): [{"t": [0.0, 1.0], "history": history}] * (2 if start == "hexagonal" else 1)
               for start in mono_shear.STARTS}
    mono_shear.order_figure(results, 0.2, 3.0, tmp_path / "o.png")
    left, right = saved[0].axes
    texts = legend_texts(right)
    assert "hexagonal start (n = 2 seeds)" in texts and "random start (n = 1 seed)" in texts
    assert "one line per seed, no error bars" in texts
    assert_units(left)
    assert_units(right)


# -- the sweep command's plot --------------------------------------------------------------------------------
def point(label: str, seeds: list[float], block_se: float, planned: int = 3) -> PointResult:
    from compare.execution.sweep_results import label_params
    from compare.observables.stats import seed_mean
    return PointResult("windows", 0, label, label_params(label), "reference", "lee1993", planned, len(seeds),
                       seed_mean(seeds), seeds, block_se, None, None, None, "", [])


def test_sweep_plot_says_seeds_and_the_single_seed_error(saved, tmp_path):
    results = [point("Gamma=1,f=20", [1.0, 2.0, 3.0], 0.3), point("Gamma=2,f=20", [4.0], 0.7),
               point("Gamma=3,f=20", [], math.nan), point("Gamma=1,f=30", [1.0, 1.5, 2.0], 0.2),
               point("Gamma=2,f=30", [2.0, 2.2, 2.4], 0.2)]
    plot_results(results, tmp_path / "s.png", title="reference")
    (ax,) = saved[0].axes
    first, second = errorbars(ax)
    assert len(points_of(first)[0]) == 2 and len(points_of(second)[0]) == 2  # the point with no seed: no mark
    np.testing.assert_allclose(bar_lengths(first), [2 * math.sqrt(1 / 3), 1.4])  # seed s.e.; one seed: blocks
    texts = legend_texts(ax)
    assert ("f = 20: mean ± 1 s.e. over n = 3 seeds; 1 seed: ± 1 s.e. of its time average (blocks)" in texts
            and "f = 30: mean ± 1 s.e. over n = 3 seeds" in texts)
    assert annotations(ax) == ["n=3", "n=1"]
    assert ax.get_xlabel() == "Gamma (dimensionless)" and ax.get_ylabel() == "⟨θ⟩ (deg)"
