"""Force chains in the ParaView export: the ``contacts`` block, read back with VTK, is the run's contact network.

Runs: ``asym-shear`` with 40 discs, 600 driven steps, a snapshot every 200 (4 snapshots), in the reference
(lee1993, gear5) and, marked ``yade``, in YADE with both laws. Every check reads the exported ``.vtm`` files
with VTK's XML reader and compares them with quantities computed here from the run's own series:

1. Pairs and wall contacts. The recorded contacts are those of the force evaluation that gave the snapshot's
   sample, at the positions that evaluation saw: the snapshot's for gear5 (its predictor's, which differ from
   the corrected ones by c_0 Δ, measured below 5e-9 cm here) and for step 0; x_n = x_{n+1} - dt v_{n+1/2} (the
   snapshot's positions and velocities) for YADE's leapfrog. At those positions the block's disc pairs and
   (disc, wall) contacts must be exactly those with overlap > 0 (brute force over all N² pairs and 3 N disc-wall
   distances), each line must run from disc i's centre to disc j's or to the projection of i's centre on the
   wall (at the snapshot's positions, exactly), and ``overlap`` must agree within 1e-7 cm (the float32 storage:
   1e-11 cm at these overlaps, and the predictor's gap).
2. Eq. (1) (lee1993 runs): ``normal_force`` = k_n δ^{3/2} - γ_n m_e v_n from the block's own ``overlap`` and
   ``normal_velocity``, with each contact's parameter set and effective mass (m_i m_j/(m_i + m_j), or m_i at a
   wall), to 1e-6 of k_n δ^{3/2} + |γ_n m_e v_n| (float32: about 2e-7); and |F_s| ≤ μ |F_n| (γ_s = 0 here) to the
   same relative round-off.
3. Wall forces. For each wall, the sum over its contacts of F_n n_w + F_s s_w (n_w its normal into the box, s_w
   n_w turned clockwise) equals the walls block's ``force`` and the run's ``wall_force`` series at that step,
   to 1e-6 of the sum of the |F| (float32 forces summed in float64).

Planted errors fail these checks: the contacts of each snapshot handed to the next (offsets rolled), the sign of
F_s flipped (check 3), the sign of v_n flipped (check 2), the left and right walls swapped (checks 1 and 3).
Swapping i and j of every disc pair is no error: n and s both turn over, so (F_n, F_s) is the same force pair;
the checks pass. A run without contact arrays (one written before them) is exported from its geometry, with
one printed line saying so.
"""
from __future__ import annotations

import json
import shutil
import subprocess
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from compare.viewers import export
from reference.outputs import (CONTACT_KEYS, RunIncomplete, check_series, contact_arrays, load_run,
                               snapshot_contacts)
from reference.particles import disc_masses
from reference.walls import NORMALS, TANGENTS
from tests.support.cli import ROOT, python_m, run_module
from tests.support.yade import needs_yade

vtk_io = pytest.importorskip("vtkmodules.vtkIOXML", reason="python3-vtk9 is not installed")

KINDS = ("side", "side", "bottom")  # the parameter set of each wall
OVERLAP_TOLERANCE = 1e-7            # cm
FORCE_ROUND_OFF = 1e-6              # relative, float32 storage
cli = partial(run_module, "compare")


def short_run(out: Path, engine: str = "reference", law: str = "lee1993") -> Path:
    """A complete run of 40 sheared discs, 600 steps, a snapshot every 200."""
    extra = ("--law", law) if engine == "yade_scenes" else ()
    subprocess.run(python_m(engine, "run", "asym-shear", *extra, "--steps", "600", "--seed", "2",
                            "--set", "observables.transient_steps=0", "--set", "box.n=40",
                            "--set", "run.sample_every=100", "--set", "run.snapshot_every=200",
                            "--out", out, "--quiet"), cwd=ROOT, check=True)
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return short_run(tmp_path_factory.mktemp("contacts") / "run")


def read_blocks(path: Path) -> dict:
    """Every block of one exported .vtm as {name: {"points": (P, 3), "lines": (L, 2), cell and point arrays}}."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    reader = vtk_io.vtkXMLMultiBlockDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    root = reader.GetOutput()
    out = {}
    for k in range(root.GetNumberOfBlocks()):
        poly = root.GetBlock(k)
        data = {"points": vtk_to_numpy(poly.GetPoints().GetData()) if poly.GetNumberOfPoints() else np.zeros((0, 3)),
                "lines": vtk_to_numpy(poly.GetLines().GetConnectivityArray()).reshape(-1, 2)}
        for attributes, prefix in ((poly.GetCellData(), ""), (poly.GetPointData(), "point:")):
            for a in range(attributes.GetNumberOfArrays()):
                data[prefix + attributes.GetArrayName(a)] = vtk_to_numpy(attributes.GetArray(a))
        out[root.GetMetaData(k).Get(root.NAME())] = data
    return out


def exported(run_dir: Path, out: Path) -> list[dict]:
    """Export ``run_dir`` in this process and read every snapshot back, in order."""
    files = export.export_run(run_dir, out)
    return [read_blocks(f) for f in files]


# -- the checks -------------------------------------------------------------------------------------------------
def evaluated_positions(meta: dict, series: dict, k: int) -> np.ndarray:
    """The positions (N, 2) at which snapshot k's forces were evaluated (module docstring, check 1)."""
    pos = series["snap_pos"][k]
    if meta["integrator"]["name"] == "gear5" or series["snap_step"][k] == 0:
        return pos
    return pos - meta["dt"] * series["snap_vel"][k]


def true_contacts(pos: np.ndarray, radius: np.ndarray, walls: np.ndarray) -> dict:
    """{(i, j): overlap} of the disc pairs i < j and {(i, wall): overlap} of the wall contacts, overlap > 0, by
    brute force over all pairs."""
    d = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(axis=-1))
    overlap = radius[:, None] + radius[None, :] - d
    i, j = np.nonzero(np.triu(overlap > 0, k=1))
    out = {(a, b): overlap[a, b] for a, b in zip(i.tolist(), j.tolist())}
    for w in range(3):
        axis = int(np.flatnonzero(NORMALS[w])[0])
        wall_overlap = radius - (pos[:, axis] - walls[w, axis]) * NORMALS[w, axis]
        out.update({(a, -1 - w): wall_overlap[a] for a in np.flatnonzero(wall_overlap > 0).tolist()})
    return out


def block_contacts(block: dict) -> dict:
    """{(i, j): overlap} of the block, j = -1 - wall at a wall, disc pairs ordered i < j."""
    i, j, wall, overlap = block["i"], block["j"], block["wall"], block["overlap"]
    keys = [(min(a, b), max(a, b)) if w < 0 else (a, -1 - w) for a, b, w in zip(i.tolist(), j.tolist(), wall.tolist())]
    assert len(set(keys)) == len(keys), "a contact listed twice"
    return dict(zip(keys, overlap.tolist()))


def check_pairs(meta: dict, series: dict, blocks: list[dict]) -> None:
    """Check 1 of the module docstring."""
    walls = export.snapshot_walls(series)
    for k, block in enumerate(blocks):
        c, pos = block["contacts"], series["snap_pos"][k]
        want = true_contacts(evaluated_positions(meta, series, k), series["radius"], walls[k])
        got = block_contacts(c)
        assert set(got) == set(want), f"snapshot {k}: contacts differ: {sorted(set(got) ^ set(want))[:6]}"
        assert max((abs(got[key] - want[key]) for key in want), default=0.0) < OVERLAP_TOLERANCE, f"snapshot {k}"
        ends = c["points"][:, :2].reshape(-1, 2, 2)
        np.testing.assert_array_equal(ends[:, 0], pos[c["i"]])
        at_wall = c["wall"] >= 0
        np.testing.assert_array_equal(ends[~at_wall, 1], pos[c["j"][~at_wall]])
        projection = pos[c["i"][at_wall]].copy()
        for row, w in enumerate(c["wall"][at_wall].tolist()):
            axis = int(np.flatnonzero(NORMALS[w])[0])
            projection[row, axis] = walls[k][w, axis]
        np.testing.assert_array_equal(ends[at_wall, 1], projection)
        np.testing.assert_array_equal(c["lines"], np.arange(2 * len(c["i"])).reshape(-1, 2))
    assert sum(len(b["contacts"]["i"]) for b in blocks) > 0  # not a comparison between empty sets


def check_normal_law(meta: dict, series: dict, blocks: list[dict]) -> None:
    """Check 2 of the module docstring (lee1993)."""
    scene = meta["scene"]
    mass = disc_masses(series["radius"], scene["particles"]["density"], scene["options"]["mass"])
    for k, block in enumerate(blocks):
        c = block["contacts"]
        i, j, wall = c["i"], c["j"], c["wall"]
        kind = np.where(wall < 0, 0, 1 + (wall == 2))  # particle, side, bottom
        table = {p: np.array([scene["contact"][name][p] for name in ("particle", "side", "bottom")])[kind]
                 for p in ("kn", "gn", "mu")}
        m_e = np.where(wall < 0, mass[i] * mass[np.maximum(j, 0)] / (mass[i] + mass[np.maximum(j, 0)]), mass[i])
        overlap, vn = c["overlap"].astype(float), c["normal_velocity"].astype(float)
        elastic, damping = table["kn"] * overlap ** 1.5, table["gn"] * m_e * vn
        expected = elastic - damping
        if scene["options"]["normal"] == "clamped":
            expected = np.maximum(expected, 0.0)
        scale = elastic + np.abs(damping)
        fn, fs = c["normal_force"].astype(float), c["tangential_force"].astype(float)
        worst = np.max(np.abs(fn - expected) / scale, initial=0.0)
        assert worst < FORCE_ROUND_OFF, f"snapshot {k}: F_n off Eq. (1) by {worst:.2g} of its terms"
        assert np.all(np.abs(fs) <= table["mu"] * np.abs(fn) + FORCE_ROUND_OFF * scale), f"snapshot {k}: |F_s| > μ|F_n|"


def check_wall_sums(series: dict, blocks: list[dict]) -> None:
    """Check 3 of the module docstring."""
    at = np.searchsorted(series["step"], series["snap_step"])
    for k, block in enumerate(blocks):
        c = block["contacts"]
        np.testing.assert_array_equal(block["walls"]["force"][:, :2], series["wall_force"][at[k]])
        fn, fs = c["normal_force"].astype(float), c["tangential_force"].astype(float)
        for w in range(3):
            mine = c["wall"] == w
            total = fn[mine].sum() * NORMALS[w] + fs[mine].sum() * TANGENTS[w]
            scale = np.abs(fn[mine]).sum() + np.abs(fs[mine]).sum()
            error = np.abs(total - series["wall_force"][at[k], w]).max()
            assert error <= FORCE_ROUND_OFF * scale + 1e-9, f"snapshot {k}, wall {w}: sum off by {error:.3g} dyn"


# -- the reference engine ---------------------------------------------------------------------------------------
def test_the_contacts_block_is_the_runs_contact_network(run, tmp_path):
    meta, series = load_run(run)
    assert meta["integrator"]["name"] == "gear5" and len(series["snap_step"]) == 4
    blocks = exported(run, tmp_path / "vtk")
    assert all(set(b) == {"discs", "walls", "contacts"} for b in blocks)
    check_pairs(meta, series, blocks)
    check_normal_law(meta, series, blocks)
    check_wall_sums(series, blocks)
    walls_touched = {w for b in blocks for w in b["contacts"]["wall"].tolist() if w >= 0}
    assert walls_touched == {0, 1, 2}  # every wall's sum is a sum over contacts, not over nothing
    c = blocks[-1]["contacts"]
    np.testing.assert_array_equal(c["point:normal_force"], np.repeat(c["normal_force"], 2))  # for the Tube filter


def test_the_cli_exports_contacts_without_a_notice(run, tmp_path):
    result = cli("export", run, "--out", tmp_path / "vtk")
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("\n") == 1 and "no contact forces" not in result.stdout


def planted(series: dict, error: str) -> dict:
    """A copy of the series' contact arrays with one error planted (module docstring)."""
    per = snapshot_contacts(series)
    if error == "offsets rolled":
        return contact_arrays(per[1:] + per[:1])
    out = {k: series[k].copy() for k in CONTACT_KEYS}
    if error == "fs sign":
        out["contact_fs"] *= -1
    elif error == "vn sign":
        out["contact_vn"] *= -1
    elif error == "left and right swapped":
        j = out["contact_j"]
        out["contact_j"] = np.where(j == -1, -2, np.where(j == -2, -1, j)).astype(j.dtype)
    elif error == "i and j swapped":
        pair = out["contact_j"] >= 0
        out["contact_i"][pair], out["contact_j"][pair] = series["contact_j"][pair], series["contact_i"][pair]
    return out


def planted_run(run: Path, directory: Path, error: str) -> Path:
    """A copy of ``run`` whose contact arrays carry the planted ``error``."""
    directory.mkdir()
    shutil.copy(run / "meta.json", directory / "meta.json")
    _, series = load_run(run)
    np.savez(directory / "series.npz", **{**series, **planted(series, error)})
    return directory


@pytest.mark.parametrize("error, failing", [("offsets rolled", ("pairs",)), ("fs sign", ("walls",)),
                                            ("vn sign", ("law",)), ("left and right swapped", ("pairs", "walls")),
                                            ("i and j swapped", ())])
def test_planted_errors_fail_the_checks(run, tmp_path, error, failing):
    meta, series = load_run(run)
    blocks = exported(planted_run(run, tmp_path / "planted", error), tmp_path / "vtk")
    checks = {"pairs": lambda: check_pairs(meta, series, blocks), "law": lambda: check_normal_law(meta, series, blocks),
              "walls": lambda: check_wall_sums(series, blocks)}
    for name in failing:
        with pytest.raises(AssertionError):
            checks[name]()
    if not failing:  # no error: every check passes
        for check in checks.values():
            check()


def test_a_run_without_contact_arrays_exports_its_geometry_and_says_so(run, tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    shutil.copy(run / "meta.json", old / "meta.json")
    meta, series = load_run(run)
    np.savez(old / "series.npz", **{k: v for k, v in series.items() if k not in CONTACT_KEYS})
    result = cli("export", old, "--out", tmp_path / "vtk")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 2 and "no contact forces" in lines[0] and "overlaps from positions" in lines[0]
    walls = export.snapshot_walls(series)
    for k, name in enumerate(json.loads((tmp_path / "vtk" / export.SERIES_INDEX).read_text())["files"]):
        c = read_blocks(tmp_path / "vtk" / name["name"])["contacts"]
        assert "normal_force" not in c and "tangential_force" not in c and "normal_velocity" not in c
        want = true_contacts(series["snap_pos"][k], series["radius"], walls[k])  # the snapshot's own geometry
        got = block_contacts(c)
        assert set(got) == set(want) and max(abs(got[key] - want[key]) for key in want) < 1e-12


def test_the_schema_refuses_malformed_contact_arrays(run):
    _, series = load_run(run)
    check_series(Path("series.npz"), series)
    bad = {"a contact array missing": {k: v for k, v in series.items() if k != "contact_vn"},
           "offsets one short": {**series, "contact_offsets": series["contact_offsets"][:-1]},
           "offsets beyond the contacts": {**series, "contact_offsets": series["contact_offsets"] + 1},
           "j beyond the walls": {**series, "contact_j": np.where(series["contact_j"] == -3, -4, series["contact_j"])},
           "i a float": {**series, "contact_i": series["contact_i"].astype(float)}}
    for name, arrays in bad.items():
        with pytest.raises(RunIncomplete, match="contact_"):
            check_series(Path("series.npz"), arrays)


# -- YADE -------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def yade_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("yade-contacts")
    return {law: short_run(d / law, "yade_scenes", law) for law in ("lee1993", "hertz-mindlin")}


@needs_yade
@pytest.mark.yade
@pytest.mark.parametrize("law", ["lee1993", "hertz-mindlin"])
def test_a_yade_runs_contacts_block_is_its_contact_network(yade_runs, tmp_path, law):
    meta, series = load_run(yade_runs[law])
    assert meta["engine"] == "yade" and meta["law"] == law
    blocks = exported(yade_runs[law], tmp_path / "vtk")
    check_pairs(meta, series, blocks)
    check_wall_sums(series, blocks)
    if law == "lee1993":
        check_normal_law(meta, series, blocks)
    else:  # YADE keeps no relative velocity of its native law's
        assert np.all(np.isnan(series["contact_vn"])) and all("normal_velocity" not in b["contacts"] for b in blocks)
