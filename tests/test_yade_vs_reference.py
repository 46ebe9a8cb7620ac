"""YADE against the NumPy reference with the same law and YADE's integrator (leapfrog), short horizon.

A small sheared pile (12 discs, contacts that open, close and slide at the walls): YADE ``lee1993`` (the
override hook) must equal the reference ``lee1993`` + ``leapfrog``, and YADE ``hertz-mindlin`` the reference
``hertz-mindlin`` + ``leapfrog``, to round-off and the O(dθ²) rotation error of YADE's shear force. Sample 0 (the step-0 evaluation) must agree exactly.
"""
import numpy as np
import pytest

from reference.engine import run as reference_run
from reference.outputs import load_run, snapshot_contacts
from reference.packing import explicit_packing
from tests.support.yade_runs import run_in_process, tiny_scene

pytestmark = pytest.mark.yade




def sheared_pile(options=None, steps=600, gs=0.0):
    """12 discs: a bottom row (radii 0.09-0.11) with a column of smaller discs (0.08-0.085) on each, all
    overlapping by 0.5 %, between walls moving at -/+ 2 cm/s; the columns topple."""
    rng = np.random.default_rng(3)
    low, high = rng.uniform(0.09, 0.11, 6), rng.uniform(0.08, 0.085, 6)
    x = [low[0] * 0.995]
    for k in range(1, 6):
        x.append(x[-1] + (low[k - 1] + low[k]) * 0.995)
    pos = [[xk, a * 0.995] for xk, a in zip(x, low)]
    pos += [[xk, p[1] + (a + b) * 0.995] for xk, p, a, b in zip(x, pos, low, high)]
    width = x[-1] + low[-1] * 0.995
    vel = rng.normal(0.0, 2.0, (12, 2))
    walls = {"left": {"motion": "velocity", "velocity": [0.0, -2.0]},
             "right": {"motion": "velocity", "velocity": [0.0, 2.0]}}
    contact = {"side": {"mu": 5.0, "ks": 3e4, "gs": gs}, "particle": {"mu": 0.3, "gs": gs}}
    return tiny_scene(pos, np.concatenate([low, high]), vel, width=width, gravity=980.0, dt=5e-5,
                          steps=steps, sample_every=20, snapshot_every=20, walls=walls, contact=contact,
                          options=options or {})


def compare(yade, scene, law, tmp_path):
    _, ys = run_in_process(yade, scene, law, tmp_path / "yade")
    p = explicit_packing(scene)
    reference_run(scene, p["radius"], p["pos"], p["vel"], tmp_path / "ref", law=law, integrator="leapfrog")
    _, rs = load_run(tmp_path / "ref")
    scale = np.abs(rs["wall_force"]).max()
    assert np.abs(ys["wall_force"][0] - rs["wall_force"][0]).max() < 1e-12 * scale
    assert np.array_equal(ys["n_contacts"], rs["n_contacts"])
    # measured: positions 1e-9 cm, wall forces 4e-8 of the largest, KE 5e-7 (YADE's first-order rotation of
    # the shear force with the contact normal, O(dθ²) per step, amplified by the collisions)
    assert np.abs(ys["snap_pos"] - rs["snap_pos"]).max() < 1e-8
    assert np.abs(ys["wall_force"] - rs["wall_force"]).max() < 1e-6 * scale
    assert np.allclose(ys["kinetic_energy"], rs["kinetic_energy"], rtol=1e-5)
    same_contacts(ys, rs, scale)
    return ys, rs


def contact_table(series: dict, k: int) -> dict:
    """Snapshot k's contacts as {(i, j): (F_n, F_s, overlap)}, a disc pair as (smaller, larger) index: the
    engines name the two discs of a pair in opposite orders (YADE's i is body 2, the reference's i < j), which
    leaves (F_n, F_s) as they are (n and s both turn over)."""
    c = snapshot_contacts(series)[k]
    keys = [(min(i, j), max(i, j)) if j >= 0 else (i, j) for i, j in zip(c["i"].tolist(), c["j"].tolist())]
    return dict(zip(keys, zip(c["fn"].tolist(), c["fs"].tolist(), c["overlap"].tolist())))


def same_contacts(ys: dict, rs: dict, scale: float) -> None:
    """The snapshots' recorded contacts: the same pairs and wall contacts, F_n and F_s within the wall forces'
    bound above (and float32), overlaps within 1e-8 cm (positions agree to 1e-9)."""
    for k in range(len(rs["snap_step"])):
        y, r = contact_table(ys, k), contact_table(rs, k)
        assert set(y) == set(r), f"snapshot {k}"
        worst = np.abs(np.array([y[key] for key in r]) - np.array([r[key] for key in r]))
        assert worst[:, :2].max(initial=0.0) < 1e-6 * scale and worst[:, 2].max(initial=0.0) < 1e-8, f"snapshot {k}"


@pytest.mark.parametrize("normal, history, gs", [("literal", "total", 0.0), ("clamped", "truncated", 0.0),
                                                 ("literal", "truncated", 300.0)])
def test_lee1993_hook_equals_reference_leapfrog(yade, tmp_path, normal, history, gs):
    scene = sheared_pile({"normal": normal, "shear_history": history}, gs=gs)
    ys, _ = compare(yade, scene, "lee1993", tmp_path)
    assert ys["n_contacts"].min() != ys["n_contacts"].max()     # contacts open and close in the horizon


def test_shear_history_option_changes_the_yade_result(yade, tmp_path):
    """The check above can fail: total and truncated histories give different YADE trajectories."""
    a = run_in_process(yade, sheared_pile({"shear_history": "total"}), "lee1993", tmp_path / "a")[1]
    b = run_in_process(yade, sheared_pile({"shear_history": "truncated"}), "lee1993", tmp_path / "b")[1]
    assert np.abs(a["snap_pos"] - b["snap_pos"]).max() > 1e-6


def test_hertz_mindlin_equals_reference_leapfrog(yade, tmp_path):
    compare(yade, sheared_pile(), "hertz-mindlin", tmp_path)
