"""Surface estimators that a fluidised bed cannot fool, run windows in physical units, and the diagnostics.

Synthetic piles: hexagonal stacks of discs filling the region under a line (tilted) or a triangle (peaked), so
the true surface and the bulk packing fraction (π/(2√3)) are known. Saltating discs are added well above it.
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from compare.observables import diagnostics, heap, summary
from reference.scenes import SceneError, load_scene

HEX = math.pi / (2 * math.sqrt(3))  # area fraction of a hexagonal packing
BIN = 0.3


def hex_pile(surface, width, a=0.05):
    """Discs of radius a on a hexagonal lattice whose tops lie under y = surface(x); pos (N, 2), radius (N,)."""
    pts, row, y = [], 0, a
    while y < 20.0:
        xs = np.arange(a + (a if row % 2 else 0.0), width - a + 1e-9, 2 * a)
        pts += [(x, y) for x in xs[y + a <= surface(xs)]]
        y += math.sqrt(3) * a
        row += 1
    pos = np.array(pts)
    return pos, np.full(len(pos), a)


def tilted(deg):
    return lambda x: 2.0 + math.tan(math.radians(deg)) * x


def peaked(deg, width):
    return lambda x: 2.0 + math.tan(math.radians(deg)) * (0.5 * width - np.abs(x - 0.5 * width))


def with_saltators(pos, radius, width, n, seed, a=0.1):
    """Add n discs of radius a at 1–4 cm above the highest disc, in random interior columns."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(BIN + a, width - BIN - a, n)
    y = pos[:, 1].max() + rng.uniform(1.0, 4.0, n)
    return np.vstack([pos, np.column_stack([x, y])]), np.concatenate([radius, np.full(n, a)])


def scene(kind, width, surface):
    return {"observables": {"heap": kind, "bin_width": BIN, "surface": surface, "packing_fraction": HEX},
            "walls": {"left": {"motion": "velocity", "velocity": [0.0, -0.2]},
                      "right": {"motion": "velocity", "velocity": [0.0, 0.2]}, "bottom": {"motion": "fixed"}}}


def walls(width):
    return np.array([[0.0, 0.0], [width, 0.0], [0.0, 0.0]])


def test_column_areas_conserve_disc_area():
    rng = np.random.default_rng(1)
    x, a = rng.uniform(0.3, 2.7, 200), rng.uniform(0.05, 0.15, 200)
    assert heap.column_areas(x, a, 0.0, 10, BIN).sum() == pytest.approx(float(np.sum(math.pi * a * a)), rel=1e-12)
    # a disc centred on a column edge puts half of its area on each side
    halves = heap.column_areas(np.array([0.9]), np.array([0.1]), 0.0, 10, BIN)
    assert halves[2] == pytest.approx(halves[3]) and halves[2] == pytest.approx(0.5 * math.pi * 0.01)


@pytest.mark.parametrize("kind,deg,width", [("tilted", 20.0, 3.0), ("tilted", 5.0, 3.0), ("tilted", -10.0, 3.0),
                                            ("peaked", 15.0, 10.0), ("peaked", 5.0, 10.0)])
def test_material_surface_recovers_known_slope(kind, deg, width):
    pos, radius = hex_pile(tilted(deg) if kind == "tilted" else peaked(deg, width), width)
    theta = heap.heap_angle(pos, radius, walls(width), scene(kind, width, "material"))
    assert theta == pytest.approx(deg, abs=0.5)


@pytest.mark.parametrize("kind,deg,width,n_salt", [("tilted", 20.0, 3.0, 2), ("peaked", 10.0, 10.0, 20),
                                                   ("peaked", 0.0, 10.0, 20)])
def test_saltating_discs_move_highest_surface_not_material(kind, deg, width, n_salt):
    """Over 10 random gases of bed-sized discs 1–4 cm above the pile, the material estimator stays within 1° of
    the true angle every time, while the highest-disc one is off by more than 5° (rms).

    Why 1° holds: one disc of area π a² raises one column by π a² / (bin · φ) = 0.029 cm (a = 0.05); at the end
    of an 8-column fit (W = 3) that tilts the line by 0.029 · 1.05 / Σ(x − x̄)² = 0.0064 (0.37°), so two such
    discs stay below 0.8°; a 15-column half of W = 10 spreads 20 discs over 31 columns.
    """
    pos, radius = hex_pile(tilted(deg) if kind == "tilted" else peaked(deg, width), width)
    material, highest = [], []
    for seed in range(10):
        gas_pos, gas_radius = with_saltators(pos, radius, width, n_salt, seed, a=radius[0])
        material.append(heap.heap_angle(gas_pos, gas_radius, walls(width), scene(kind, width, "material")))
        highest.append(heap.heap_angle(gas_pos, gas_radius, walls(width), scene(kind, width, "highest")))
    assert np.max(np.abs(np.array(material) - deg)) < 1.0
    assert np.sqrt(np.mean((np.array(highest) - deg) ** 2)) > 5.0


def vibrated_series(theta_strobe=10.0, cycles=12, seed=0):
    """A synthetic run of a vibrated peaked pile: four snapshots per cycle; at phase 0 a pile of angle
    ``theta_strobe``, at the other phases a flat bed with a gas of 30 discs above it. Returns (scene, series)."""
    sc = load_scene("vibrated-bottom", {"box.width": 10.0, "run.cycles": cycles,
                                        "observables.transient_cycles": 2, "observables.packing_fraction": HEX})
    per_cycle = 1000
    snap_every = sc["run"]["snapshot_every"]
    snap_step = np.arange(0, cycles * per_cycle + 1, snap_every)
    heap_pos, heap_r = hex_pile(peaked(theta_strobe, 10.0), 10.0)
    flat_pos, flat_r = hex_pile(peaked(0.0, 10.0), 10.0)
    rng = np.random.default_rng(seed)
    n = len(heap_r)
    snaps = []
    for s in snap_step:
        if s % per_cycle == 0:
            snaps.append(heap_pos)
        else:  # same disc count: a flat bed, the surplus thrown up as a gas
            gas = flat_pos[:n] if len(flat_pos) >= n else np.vstack([flat_pos, np.column_stack([
                rng.uniform(0.5, 9.5, n - len(flat_pos)), rng.uniform(5.0, 9.0, n - len(flat_pos))])])
            snaps.append(gas)
    steps = np.arange(0, cycles * per_cycle + 1, sc["run"]["sample_every"])
    wall_pos = np.zeros((len(steps), 3, 2))
    wall_pos[:, 1, 0] = 10.0
    series = {"step": steps, "wall_pos": wall_pos, "snap_step": snap_step, "snap_pos": np.array(snaps),
              "radius": heap_r}
    return sc, series


def test_stroboscopic_surface_reads_only_the_strobe_phase():
    sc, series = vibrated_series(10.0)
    idx = heap.strobe_snapshots(series, sc, first_step=2000)
    assert np.all(series["snap_step"][idx] % 1000 == 0) and len(idx) == 11
    s = heap.stroboscopic(series, sc, 2000)
    assert s.theta_of_mean == pytest.approx(10.0, abs=0.5)
    assert np.allclose(s.theta, s.theta[0]) and list(s.cycles) == list(range(2, 13))
    est = summary.heap_estimate(series, sc)
    assert est.mean == pytest.approx(10.0, abs=0.5) and est.window == (2000, 12000)
    # can fail: strobing at phase 1/2 sees the flat bed instead
    half = {**sc, "observables": {**sc["observables"], "strobe_phase": 0.5}}
    assert abs(heap.stroboscopic(series, half, 2000).theta_of_mean) < 3.0


def test_stroboscopic_refuses_snapshots_off_the_phase():
    sc, series = vibrated_series()
    off = {**sc, "observables": {**sc["observables"], "strobe_phase": 0.1}}
    with pytest.raises(ValueError, match="no snapshot at drive phase"):
        heap.strobe_snapshots(series, off)


def test_drift_finds_a_trend_and_not_noise():
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 50.0, 2000)
    noise = np.zeros_like(t)
    for k in range(1, len(t)):  # AR(1), correlation time ~ 20 samples
        noise[k] = 0.95 * noise[k - 1] + rng.normal(0.0, 1.0)
    flat = diagnostics.drift(t, 20.0 + noise)
    trend = diagnostics.drift(t, 20.0 - 0.2 * t + noise)
    assert not flat.significant
    assert trend.significant and abs(trend.slope + 0.2) < 3 * trend.se


def shear_series(carried_first, carried_second, n_snap=21, v=0.2, dt_snap=0.025):
    """Snapshots of 5 discs touching the right wall that move with fraction ``carried_*`` of the wall's
    displacement in the first / second half of the intervals; 5 bulk discs stay put."""
    wall_y = v * dt_snap * np.arange(n_snap)
    pos = np.zeros((n_snap, 10, 2))
    pos[:, :5, 0] = 3.0 - 0.1  # touching the right wall (radius 0.1)
    pos[:, 5:, 0] = 1.5
    y = np.zeros(n_snap)
    for s in range(1, n_snap):
        y[s] = y[s - 1] + (carried_first if s <= n_snap // 2 else carried_second) * (wall_y[s] - wall_y[s - 1])
    pos[:, :5, 1] = 1.0 + y[:, None] + 0.2 * np.arange(5)
    pos[:, 5:, 1] = 1.0
    wall_pos = np.zeros((n_snap, 3, 2))
    wall_pos[:, 1, 0], wall_pos[:, 1, 1], wall_pos[:, 0, 1] = 3.0, wall_y, -wall_y
    steps = 500 * np.arange(n_snap)
    sc = {"walls": {"left": {"motion": "velocity", "velocity": [0.0, -v]},
                    "right": {"motion": "velocity", "velocity": [0.0, v]}, "bottom": {"motion": "fixed"}}}
    return sc, {"step": steps, "snap_step": steps, "wall_pos": wall_pos, "snap_pos": pos, "radius": np.full(10, 0.1)}


def test_wall_column_carried_and_jam_fractions():
    sc, series = shear_series(1.0, 0.02)
    right = diagnostics.wall_columns(series, sc)["right"]
    assert right.n_intervals == 20
    assert right.jam_fraction == pytest.approx(0.5)
    assert np.allclose(right.ratios[:10], 1.0) and np.allclose(right.ratios[10:], 0.02)
    sc1, series1 = shear_series(1.0, 1.0)
    carried = diagnostics.wall_columns(series1, sc1)["right"]
    assert carried.jam_fraction == 0.0 and carried.carried_fraction == pytest.approx(1.0)
    assert np.isnan(diagnostics.wall_columns(series, sc)["left"].carried_fraction)  # nobody touches the left wall


def test_lengths_in_travel_and_cycles_resolve_to_steps():
    s = load_scene("asym-shear", {"walls.left.velocity": [0.0, -0.1], "walls.right.velocity": [0.0, 0.1]})
    assert s["run"]["steps"] == round(s["run"]["travel"] / (0.1 * 5e-5))
    assert s["observables"]["transient_steps"] == round(3.0 / (0.1 * 5e-5))
    v = load_scene("vibrated-bottom")
    assert v["run"]["steps"] == 40 * 1000 and v["observables"]["transient_steps"] == 10 * 1000
    # an explicit step count replaces the preset's travel; the transient must then fit
    short = load_scene("asym-shear", {"run.steps": 20000, "observables.transient_steps": 5000})
    assert short["run"]["steps"] == 20000 and short["run"]["travel"] == 0.0


@pytest.mark.parametrize("overrides,key", [
    ({"run.travel": 4.0}, "run.travel"),                                      # no wall moves in vibrated-bottom
    ({"run.steps": 1000, "observables.transient_steps": 2000}, "observables.transient_steps"),  # outlives the run
    ({"observables.window_cycles": 35.0}, "observables.window_cycles"),       # window past the end: the key given
])
def test_length_errors_name_the_key(overrides, key):
    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        load_scene("vibrated-bottom", overrides)


def test_conflicting_lengths_are_refused():
    from reference.scenes import raw_scene
    from reference.scenes.schema import resolve
    raw = raw_scene("asym-shear")
    raw["run"]["steps"] = 1234
    with pytest.raises(SceneError, match=r"'run\.steps' = 1234 conflicts with 'run\.travel'"):
        resolve(raw)
    resolved = load_scene("asym-shear")
    assert resolve(resolved) == resolved  # a resolved scene resolves to itself


def test_summary_command_reports_window_after_transient(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "reference", "run", "asym-shear", "--quiet", "--steps", "6000", "--set",
           "observables.transient_steps=3000", "--set", "box.n=60", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True)
    res = subprocess.run([sys.executable, "-m", "compare", "summary", str(out), "--json"], capture_output=True,
                         text=True, check=True)
    s = json.loads(res.stdout)[str(out)]
    h = s["heap_angle"]
    assert h["window_steps"] == [3000, 6000] and h["window_travel_cm"] == pytest.approx([0.03, 0.06])
    assert math.isfinite(h["mean"]) and "drift_deg_per_s" in h and "se" in h
    assert set(s["walls"]) == {"left", "right"}
    bad = subprocess.run([sys.executable, "-m", "compare", "summary", str(tmp_path / "missing")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
