"""LAMMPS as the third engine, tier 0: the mapping of Eq. (1) (compare/lammps/mapping.py) and LAMMPS's runs of
tiny explicit scenes against the analytic and numeric values of shared/notes/verification.md, the walls' motion
against Lee's formula, and a short ``compare lammps run`` read back by compare's loaders.

The mapping's own checks need no LAMMPS; every test that runs ``lmp`` is marked ``lammps`` and skipped with the
reason where Debian's lammps package is not installed. Each physics check is shown to fail on a planted error:
the restitution check on a damping mapping 2 % off (γ_n · 1.02 in the pair model), the wall-motion check on a
wiggle without its quarter-period start (the fixes defined at the run's first step).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from compare.lammps import engine, inputs, mapping
from reference.impact import impact, lee_force
from reference.particles import disc_masses
from reference.scenes import load_scene
from reference.walls import positions as lee_wall_positions
from tests.support.cli import run_module
from tests.support.impact import explicit_impact_scene, hertz_expectation, impact_dt
from tests.support.lammps import REASON, available, needs_lammps, run_in_process
from tests.support.yade_runs import tiny_scene

def lammps(test):
    """Marked ``lammps`` and skipped, with the reason, where ``lmp`` is not installed."""
    return pytest.mark.lammps(needs_lammps(test))

RESTITUTION_RTOL = 5e-3   # 2000 steps per contact: leapfrog's e is within 1.5e-3 of the integral at e = 0.19
HERTZ_RTOL = 5e-3         # δ_max, F_max, t_c at 2000 steps per contact (t_c is counted in whole steps)


# ---------------------------------------------------------------------------------------------- the mapping
def test_radius_classes_keep_every_pair_and_wall_stiffness_within_the_recorded_bound():
    radius = np.random.default_rng(3).normal(0.1, 0.02, 4000).clip(0.05, 0.15)
    types = mapping.radius_classes(radius, mapping.TYPE_LIMIT)
    groups, spans = mapping.nested_groups(radius, types, mapping.GROUP_LIMIT)
    assert types.count <= mapping.TYPE_LIMIT and groups.count <= mapping.GROUP_LIMIT
    # realised k sqrt(R*) / k_n over many random pairs, against the bound sqrt(spread) - 1
    i, j = np.random.default_rng(4).integers(0, len(radius), (2, 20000))
    r_true = radius[i] * radius[j] / (radius[i] + radius[j])
    ri, rj = types.radius[types.index[i]], types.radius[types.index[j]]
    pair = np.sqrt(r_true / (ri * rj / (ri + rj))) - 1.0
    wall = np.sqrt(radius / groups.radius[groups.index]) - 1.0
    assert np.max(np.abs(pair)) <= math.sqrt(types.spread) - 1 + 1e-12 < 2.5e-3
    assert np.max(np.abs(wall)) <= math.sqrt(groups.spread) - 1 + 1e-12 < 1.1e-2
    # the groups are unions of consecutive types, covering them all once
    assert [t for span in spans for t in range(span[0], span[1] + 1)] == list(range(types.count))
    assert np.all(groups.index == np.searchsorted([u for _, u in spans], types.index))


def test_monodisperse_discs_are_one_exact_class_and_distinct_radii_their_own():
    one = mapping.radius_classes(np.full(50, 0.1), mapping.TYPE_LIMIT)
    assert one.count == 1 and one.spread == 1.0 and one.radius[0] == pytest.approx(0.1, rel=1e-15)
    two = mapping.radius_classes(np.array([0.1, 0.15, 0.1]), mapping.TYPE_LIMIT)
    assert two.count == 2 and list(two.index) == [0, 1, 0] and two.spread == 1.0


def test_mass_option_becomes_the_per_atom_density():
    a = np.array([0.05, 0.1, 0.15])
    for option in ("disc", "sphere"):
        rho3 = mapping.density3(a, 0.5, option)
        assert np.allclose(4.0 / 3.0 * math.pi * a ** 3 * rho3, disc_masses(a, 0.5, option), rtol=1e-15)


def test_the_pair_model_carries_eq1_parameters_and_the_normal_option():
    c = {"kn": 1e6, "ks": 1e4, "gn": 1e3, "gs": 50.0, "mu": 0.2}
    words = mapping.granular_model(2e6, c, "literal").split()
    assert words[:3] == ["hertz", "2000000.0", "1000.0"] and words[3:5] == ["damping", "mass_velocity"]
    assert words[5:10] == ["tangential", "linear_history", "10000.0", "0.05", "0.2"] and len(words) == 10
    assert mapping.granular_model(2e6, c, "clamped").endswith(" limit_damping")
    assert mapping.hertz_coefficient(1e6, np.array([0.04]))[0] * math.sqrt(0.04) == pytest.approx(1e6, rel=1e-15)


@pytest.mark.parametrize("overrides, key", [
    ({}, "options.shear_history"),
    ({"options.shear_history": "truncated", "walls.left.velocity": [0.1, -0.2]}, "walls.left.velocity"),
    ({"options.shear_history": "truncated", "contact.side.gn": 0.0, "contact.side.gs": 10.0}, "contact.side.gs"),
    ({"options.shear_history": "truncated", "walls.bottom.motion": "sine", "walls.bottom.amplitude": [0.1, 0.1],
      "walls.bottom.frequency": 20.0}, "walls.bottom.amplitude"),
    ({"options.shear_history": "truncated", "walls.bottom.motion": "sine", "walls.bottom.amplitude": [0.0, 0.1],
      "walls.bottom.frequency": 30.0}, "walls.bottom.frequency"),
])
def test_what_lammps_cannot_run_is_refused_naming_the_key(overrides, key):
    with pytest.raises(mapping.Unsupported, match=key.replace(".", r"\.")):
        mapping.check_scene(load_scene("asym-shear", overrides))


@pytest.mark.parametrize("preset, extra", [("asym-shear", {}), ("sym-shear", {}), ("vibrated-bottom", {}),
                                           ("vibrated-box", {}),
                                           ("asym-shear", {"walls.bottom.motion": "velocity",
                                                           "walls.bottom.velocity": [0.3, 0.0]}),
                                           ("vibrated-bottom", {"walls.left.motion": "sine",
                                                                "walls.left.frequency": 5.0,
                                                                "walls.left.amplitude": [0.05, 0.0]})])
def test_the_walls_lammps_is_given_are_at_lees_positions(preset, extra):
    """The fixes' own formulas (a wiggle started a quarter period early, from rest - A) give Lee's walls: the
    sine along and across a wall, two frequencies at once, constant shear velocity."""
    scene = load_scene(preset, {"options.shear_history": "truncated", "run.steps": 4000, **extra})
    m = mapping.map_scene(scene, np.full(scene["box"]["n"], 0.1))
    steps = np.arange(0, 4001, 7)
    got = mapping.wall_positions(m, steps)
    want = np.array([lee_wall_positions(scene, k * scene["run"]["dt"]) for k in steps])
    assert np.allclose(got, want, rtol=0, atol=1e-12)
    assert m.start_step % scene["run"]["snapshot_every"] == 0
    defined = m.creation_steps()
    assert all(m.start_step - defined[name] == motion["quarter"] for name, motion in m.motions.items())


def test_every_preset_maps_and_its_input_names_each_wall_group_once(tmp_path):
    for preset in ("asym-shear", "sym-shear", "mono-shear", "vibrated-bottom", "vibrated-box"):
        scene = load_scene(preset, {"options.shear_history": "truncated"})
        n = scene["box"]["n"]
        radius = np.random.default_rng(1).normal(0.1, 0.02, n).clip(0.05, 0.15)
        if scene["particles"]["radii"] == "mono":
            radius[:] = 0.1
        m = mapping.map_scene(scene, radius)
        pos = np.column_stack([np.linspace(0.2, scene["box"]["width"] - 0.2, n), np.linspace(0.2, 3, n)])
        engine.write_files(tmp_path / preset, m, pos, np.zeros((n, 2)), 100)
        text = (tmp_path / preset / inputs.INPUT_FILE).read_text()
        fixes = [line.split()[1] for line in text.splitlines() if " wall/gran " in line]
        assert len(fixes) == len(set(fixes)) == 3 * m.groups.count
        assert text.count("pair_coeff ") == m.types.count * (m.types.count + 1) // 2
        assert (m.types.count == 1) == (preset == "mono-shear")
        assert text.splitlines()[-1] == "run 100" and ("reset_timestep" in text) == preset.startswith("vibrated")


# ----------------------------------------------------------------------------------------- LAMMPS's physics
def two_disc_scene(gn=0.0, normal="literal", mass="disc", a1=0.1, a2=0.15, v0=20.0, kn=1e6):
    """Two discs of different radii head-on along x at relative speed v0, no gravity, sampled every step;
    returns the scene, m_e and the time step (2000 steps per undamped contact)."""
    m1, m2 = disc_masses(np.array([a1, a2]), 0.5, mass)
    me = m1 * m2 / (m1 + m2)
    dt = impact_dt(me, kn, v0)
    steps = int(1.6 * hertz_expectation(me, kn, v0)[2] / dt) + 40
    x1, gap = 0.7, 20 * v0 * dt
    scene = explicit_impact_scene([[x1, 0.5], [x1 + a1 + a2 + gap, 0.5]], [a1, a2], [[v0 / 2, 0.0], [-v0 / 2, 0.0]],
                                  2.0, dt, steps, {"particle": {"kn": kn, "gn": gn, "gs": 0.0, "mu": 0.0}})
    scene["options"].update(normal=normal, mass=mass)
    return scene, me, dt


def pair_observables(series, a1, a2, v0, dt):
    """Overlap (S,), δ_max, contact time (steps whose start overlaps) and restitution of a two-disc run."""
    p, v = series["snap_pos"], series["snap_vel"]
    overlap = a1 + a2 - np.hypot(*(p[:, 1] - p[:, 0]).T)
    return overlap, overlap.max(), (overlap[:-1] > 0).sum() * dt, (v[-1, 1, 0] - v[-1, 0, 0]) / v0


@lammps
def test_two_disc_hertz_impact_matches_the_analytic_values_for_unequal_radii(tmp_path):
    a1, a2, v0, kn = 0.1, 0.15, 20.0, 1e6
    scene, me, dt = two_disc_scene(a1=a1, a2=a2, v0=v0, kn=kn)
    _, s = run_in_process(scene, tmp_path / "run")
    d_max, f_max, t_c = hertz_expectation(me, kn, v0)
    overlap, d, t, e = pair_observables(s, a1, a2, v0, dt)
    # leapfrog's positions: a_n = (x_{n+1} - 2 x_n + x_{n-1}) / dt² exactly, the force of x_n (undamped)
    x = s["snap_pos"][:, 0, 0]
    force = -disc_masses(np.array([a1]), 0.5, "disc")[0] * (x[2:] - 2 * x[1:-1] + x[:-2]) / dt ** 2
    on = overlap[1:-1] > 1e-2 * d_max
    assert d == pytest.approx(d_max, rel=HERTZ_RTOL) and t == pytest.approx(t_c, rel=HERTZ_RTOL)
    assert force.max() == pytest.approx(f_max, rel=HERTZ_RTOL) and e == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(force[on], kn * overlap[1:-1][on] ** 1.5, rtol=1e-4)   # k_n δ^1.5 all along: R* mapped


def damped_restitution(tmp_path, gn, normal, mass):
    """(LAMMPS's e, the integral's e) of a damped two-disc impact."""
    v0 = 20.0
    scene, me, dt = two_disc_scene(gn=gn, normal=normal, mass=mass, v0=v0)
    _, s = run_in_process(scene, tmp_path)
    expected = impact(lee_force(scene["contact"]["particle"]["kn"], gn, me), me, v0,
                      end="overlap" if normal == "literal" else "force")
    return pair_observables(s, 0.1, 0.15, v0, dt)[3], expected.restitution


@lammps
@pytest.mark.parametrize("gn, normal, mass", [(1e3, "literal", "disc"), (2e3, "clamped", "disc"),
                                              (2e3, "literal", "sphere"), (4e3, "clamped", "sphere")])
def test_damped_restitution_matches_lees_law_with_each_option(tmp_path, gn, normal, mass):
    e, expected = damped_restitution(tmp_path / "run", gn, normal, mass)
    assert e == pytest.approx(expected, rel=RESTITUTION_RTOL)
    assert expected < 0.8  # the damping matters


@lammps
def test_a_damping_mapping_two_percent_off_fails_the_restitution_check(tmp_path, monkeypatch):
    """The planted error: γ_n · 1.02 in the pair model (a wrong mapping of Eq. (1)'s damping)."""
    right = mapping.granular_model
    monkeypatch.setattr(mapping, "granular_model", lambda k, c, normal: right(k, {**c, "gn": 1.02 * c["gn"]}, normal))
    e, expected = damped_restitution(tmp_path / "run", 2e3, "literal", "sphere")
    assert abs(e / expected - 1) > 2 * RESTITUTION_RTOL


@lammps
def test_literal_and_clamped_differ_at_strong_damping(tmp_path):
    """The option is really applied: at e ≈ 0.2 the two readings of Eq. (1a) are 0.16 apart."""
    es = [damped_restitution(tmp_path / normal, 2e3, normal, "disc")[0] for normal in ("literal", "clamped")]
    assert es[1] > es[0] + 0.1


def riding_disc(kind: str, a=0.1):
    """A disc that a moving wall carries: on the vibrating plate (Γ = 0.5), or one of two discs squeezed side by
    side between sidewalls that shear upwards at 2 cm/s or vibrate along themselves; returns the scene and the
    wall whose motion disc 0 follows."""
    squeeze = 0.004  # the disc overlaps each sidewall by this much
    sidewall = {"kn": 2e6, "ks": 1e6, "gn": 500.0, "mu": 5.0}
    if kind == "plate":
        walls = {"bottom": {"motion": "sine", "amplitude": [0.0, 0.031], "frequency": 20.0}}
        scene = tiny_scene([[0.5, a]], [a], width=1.0, gravity=980.0, dt=5e-5, steps=3000, sample_every=10,
                           walls=walls, contact={"bottom": {"kn": 2e7, "gn": 500.0, "mu": 0.2}})
        return scene, "bottom"
    motion = ({"motion": "velocity", "velocity": [0.0, 2.0]} if kind == "shear" else
              {"motion": "sine", "amplitude": [0.0, 0.05], "frequency": 10.0})
    scene = tiny_scene([[a - squeeze, 1.0], [3 * a - 2 * squeeze, 1.0]], [a, a], width=4 * a - 3 * squeeze,
                       gravity=980.0, dt=5e-5, steps=3000, sample_every=10, walls={"left": motion, "right": motion},
                       contact={"side": sidewall})
    return scene, "left"


def riding_error(tmp_path, kind: str) -> tuple[float, float, float]:
    """How far disc 0 strays from Lee's motion of the wall it rides once its contact has settled (peak to peak,
    cm), the peak-to-peak of that motion (cm), and the largest difference of the recorded wall_pos from Lee's."""
    scene, wall = riding_disc(kind)
    _, s = run_in_process(scene, tmp_path / kind)
    w, dt = ("left", "right", "bottom").index(wall), scene["run"]["dt"]
    lee = np.array([lee_wall_positions(scene, k * dt)[w, 1] for k in s["snap_step"]])
    settled = s["snap_step"] >= 1000
    stray = np.ptp((s["snap_pos"][:, 0, 1] - lee)[settled])
    recorded = np.abs(s["wall_pos"] - np.array([lee_wall_positions(scene, t) for t in s["t"]])).max()
    return float(stray), float(np.ptp(lee)), float(recorded)


RIDING_RTOL = 0.02  # of the wall's peak-to-peak: the contact's own give (overlap, spring stretch) is far less


@lammps
@pytest.mark.parametrize("kind", ["plate", "shear", "sidewall-sine"])
def test_a_disc_rides_each_moving_wall_as_lees_formula_moves_it(tmp_path, kind):
    """LAMMPS's walls themselves, not our record of them: a disc that sticks to a wall follows Lee's x_w(t) (the
    plate along its normal, the sidewalls along themselves) once its contact has settled."""
    stray, amplitude, recorded = riding_error(tmp_path, kind)
    assert stray < RIDING_RTOL * amplitude, (stray, amplitude)
    assert recorded < 1e-12


@lammps
@pytest.mark.parametrize("kind", ["plate", "sidewall-sine"])
def test_a_wiggle_started_without_its_quarter_period_fails_the_riding_check(tmp_path, kind, monkeypatch):
    """The planted error: the wiggle fixes defined at the run's first step (LAMMPS's A(1 - cos 2 pi f t), not
    A sin 2 pi f t): the disc's stray is then of the order of the amplitude."""
    right = mapping.wall_motion
    monkeypatch.setattr(mapping, "wall_motion", lambda scene, name: {**right(scene, name), "quarter": 0})
    stray, amplitude, _ = riding_error(tmp_path, kind)
    assert stray > 10 * RIDING_RTOL * amplitude, (stray, amplitude)


# ------------------------------------------------------------------------------------ the command line
SMALL = ["--set", "box.n=20", "--set", "box.width=1.0", "--set", "run.sample_every=20", "--set",
         "run.snapshot_every=100"]
STEPS = "400"


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    """A packing of 20 discs in a 1 cm box (seed 2), its LAMMPS run of 400 asym-shear steps through the command
    line, and the reference's lee1993 + leapfrog run (truncated history) from the same packing."""
    if not available():
        pytest.skip(REASON)
    d = tmp_path_factory.mktemp("lammps-cli")
    made = run_module("reference", "pack", "asym-shear", *SMALL, "--seed", "2", "--out", str(d / "p.npz"))
    assert made.returncode == 0, made.stderr
    done = run_module("compare", "lammps", "run", "asym-shear", *SMALL, "--steps", STEPS, "--packing",
                      str(d / "p.npz"), "--out", str(d / "lammps"), "--quiet")
    assert done.returncode == 0, done.stderr
    assert "options.shear_history = 'truncated'" in done.stderr
    ref = run_module("reference", "run", "asym-shear", *SMALL, "--steps", STEPS, "--packing", str(d / "p.npz"),
                     "--integrator", "leapfrog", "--set", "options.shear_history=truncated", "--out", str(d / "ref"),
                     "--quiet")
    assert ref.returncode == 0, ref.stderr
    return d


@lammps
def test_a_short_asym_shear_run_is_a_run_directory_that_compare_reads(small_runs):
    from reference.outputs import load_run
    from compare.observables.runs import load_runs
    meta, s = load_run(small_runs / "lammps")
    assert meta["engine"] == "lammps" and meta["engine_version"].startswith("LAMMPS ") and meta["law"] == "lee1993"
    assert meta["options"]["shear_history"] == "truncated" and meta["steps_done"] == int(STEPS)
    assert meta["packing"]["hash"] and meta["lammps"]["types"] >= 1 and meta["lammps"]["kn_error"]["wall_bound"] < 0.02
    assert s["snap_pos"].shape == (5, 20, 2) and s["wall_force"].shape == (21, 3, 2)
    assert np.all(s["coordination"] > 0) and s["wall_force"][0, 2, 1] > 0   # sample 0: the pile on the floor
    assert np.allclose(s["wall_pos"][-1, :, 1], [-0.2 * 0.02, 0.2 * 0.02, 0.0], atol=1e-12)
    assert not (small_runs / "lammps" / "lammps" / inputs.SNAPSHOTS_FILE).exists()   # converted, then removed
    assert (small_runs / "lammps" / "lammps" / inputs.INPUT_FILE).exists()
    assert load_runs([str(small_runs / "lammps")])[0].meta["engine"] == "lammps"
    for argv in (["summary", str(small_runs / "lammps")],
                 ["runs", str(small_runs / "ref"), str(small_runs / "lammps"), "--trajectory"],
                 ["export", str(small_runs / "lammps"), "--out", str(small_runs / "vtk")],
                 ["movie", str(small_runs / "lammps"), "--out", str(small_runs / "m.gif")]):
        result = run_module("compare", *argv)
        assert result.returncode == 0, (argv, result.stdout, result.stderr)


BAD = [("total-history", ["asym-shear", "--set", "options.shear_history=total"], "options.shear_history"),
       ("normal-velocity", ["asym-shear", "--set", "walls.left.velocity=[0.1,0.0]"], "walls.left.velocity"),
       ("unknown-scene", ["nosuch"], "nosuch"),
       ("other-width", ["asym-shear", "--set", "box.width=1.5", "--packing", "{d}/p.npz"], "box.width"),
       ("out-is-a-file", ["asym-shear", "--packing", "{d}/p.npz", "--out", "{d}/p.npz"], "p.npz"),
       ("holds-a-run", ["asym-shear", "--packing", "{d}/p.npz", "--out", "{d}/lammps"], "holds a run"),
       ("no-scene", [], "SCENE")]


@lammps
@pytest.mark.parametrize("argv, word", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(small_runs, tmp_path, argv, word):
    from tests.support.files import paths_under
    before, before_inputs = paths_under(tmp_path), paths_under(small_runs)
    args = [a.format(d=small_runs) for a in argv]
    out = [] if "--out" in args or not args else ["--out", "r"]
    result = run_module("compare", "lammps", "run", *args[:1], *SMALL, *args[1:], *out, cwd=tmp_path)
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert len(errors) == 1 and word in errors[0], result.stderr
    assert paths_under(tmp_path) == before and paths_under(small_runs) == before_inputs


@lammps
def test_lmp_listens_nowhere_and_a_ctrl_c_stops_it_and_marks_the_run_failed(small_runs, tmp_path):
    """OpenMPI's singleton would start orted and listen on 0.0.0.0; the engine's environment keeps it from both.
    A SIGINT (Ctrl-C) while lmp runs: exit 130, lmp gone, the run marked failed (not complete)."""
    import signal
    import subprocess
    import time
    from reference.outputs import read_meta
    from tests.support.cli import environment, python_m
    from tests.support.processes import default_sigint
    from tests.support.yade_runs import descendants, listening_inodes, socket_inodes
    out = tmp_path / "run"
    proc = subprocess.Popen(python_m("compare", "lammps", "run", "asym-shear", *SMALL, "--steps", "200000",
                                     "--packing", small_runs / "p.npz", "--out", out, "--quiet"),
                            env=environment(), stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    seen, leaks, polls_with_lmp, deadline = set(), [], 0, time.time() + 120
    while proc.poll() is None and time.time() < deadline and polls_with_lmp < 10:  # ~1 s of lmp's run watched
        listening = listening_inodes()
        for pid in descendants(proc.pid):
            try:
                name = Path(f"/proc/{pid}/comm").read_text().strip()
            except OSError:
                continue
            seen.add((pid, name))
            polls_with_lmp += name == "lmp"
            leaks += [(name, listening[i]) for i in socket_inodes(pid) & set(listening)]
        time.sleep(0.1)
    lmp = [pid for pid, name in seen if name == "lmp"]
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert lmp and not leaks and not any(name == "orted" for _, name in seen), (seen, leaks)
    assert proc.returncode == 130 and "interrupted" in err, err
    assert read_meta(out)["status"] == "failed" and not (out / "series.npz").exists()
    assert not any(Path(f"/proc/{pid}").exists() for pid in lmp)


# ------------------------------------------------------------------------ tier 1: LAMMPS against the reference
TIER1_CHANGES = {"k_n": {"contact.particle.kn": 1.01e6}, "k_s": {"contact.particle.ks": 1.01e4},
                 "gamma_n": {"contact.particle.gn": 1.01e3}, "mu_pw": {"contact.side.mu": 5.05}}


def tier1_gas(shift_start: bool = False, **overrides) -> dict:
    """28 discs of four radii (each its own LAMMPS class: k_n exact) on a loose grid in a 1.2 cm box, random
    velocities of 15 cm/s, gravity; the right wall moves up at 2 cm/s (μ_pw = 5), the reference's truncated
    history; 2000 steps. No contact at t = 0, so the leapfrog start (x_0, v_{-1/2}) is LAMMPS's (x_0, v_0) with
    v_0 = v_{-1/2} + a_0 dt/2 = v_{-1/2} - (0, g dt/2): ``shift_start`` gives LAMMPS its own velocities."""
    from reference.scenes import apply_overrides, resolve
    rng = np.random.default_rng(5)
    width, n, dt, g = 1.2, 28, 5e-5, 980.0
    radius = rng.choice([0.08, 0.09, 0.1, 0.12], n)
    pos = np.array([[x, 0.15 + 0.27 * k] for k in range(7) for x in np.linspace(0.15, width - 0.15, 4)])
    vel = rng.normal(0.0, 15.0, (n, 2)) - (np.array([0.0, g * dt / 2]) if shift_start else 0.0)
    raw = {"name": "tier1-gas", "box": {"width": width, "n": n}, "gravity": g,
           "particles": {"radii": "explicit", "pos": pos.tolist(), "radius": radius.tolist(), "vel": vel.tolist(),
                         "min": 0.08, "max": 0.12, "mean": 0.1},
           "packing": {"as_given": "tier 1: one state, in each integrator's convention"},
           "walls": {"right": {"motion": "velocity", "velocity": [0.0, 2.0]}},
           "options": {"shear_history": "truncated"},
           "run": {"dt": dt, "steps": 2000, "sample_every": 10, "snapshot_every": 50}}
    return resolve(apply_overrides(raw, overrides))


@pytest.fixture(scope="module")
def tier1(tmp_path_factory):
    """The reference (lee1993 + leapfrog) and LAMMPS on the tier-1 gas, and LAMMPS with each 1 % change."""
    if not available():
        pytest.skip(REASON)
    from compare.crossval import comparison
    from reference import engine as reference_engine
    from reference.packing import explicit_packing, packing_info
    base = tmp_path_factory.mktemp("lammps-tier1")
    scene = tier1_gas()
    start = explicit_packing(scene)
    reference_engine.run(scene, start["radius"], start["pos"], start["vel"], base / "ref", "lee1993", "leapfrog",
                         None, packing_info(start))
    runs = {"ref": comparison.load_runs([base / "ref"])[0]}
    for tag, overrides in {"lammps": {}, **TIER1_CHANGES}.items():
        run_in_process(tier1_gas(shift_start=True, **overrides), base / tag)
        runs[tag] = comparison.load_runs([base / tag])[0]
    return runs


@lammps
def test_tier1_lammps_follows_the_reference_leapfrog_to_round_off(tier1):
    """Same law (truncated history, disc masses), same positions' integrator, same start: LAMMPS and the
    reference agree within the tier-1 tolerances of compare/crossval/tolerances.py (derived for engines whose
    forces differ by ε_e <= 3e-6 per step; here ε_e <= 1e-10, LAMMPS's threshold for turning a shear history
    with its contact), and in fact to round-off grown by the gas's chaos."""
    from compare.crossval import comparison, tolerances as tol
    c = comparison.compare_trajectories(tier1["ref"], tier1["lammps"])
    assert c.verdict == "agree", comparison.format_table(c)
    _, dx, step, df = comparison.trajectory_differences(tier1["ref"], tier1["lammps"])
    in_horizon = tier1["ref"].series["snap_step"][:len(dx)] <= tol.TRAJECTORY_HORIZON
    assert dx[in_horizon].max() < 1e-9 and df[step <= tol.TRAJECTORY_HORIZON].max() < 1e-8
    assert tier1["ref"].series["n_contacts"].max() >= 20 and tier1["ref"].series["n_contacts"][0] == 0


@lammps
@pytest.mark.parametrize("change", list(TIER1_CHANGES))
def test_tier1_catches_a_one_percent_change_in_lammps(tier1, change):
    """The planted errors: each of k_n, k_s, γ_n, μ_pw 1 % off in LAMMPS's input fails the same check."""
    from compare.crossval import comparison
    c = comparison.compare_trajectories(tier1["ref"], tier1[change])
    assert c.verdict == "disagree", comparison.format_table(c)
