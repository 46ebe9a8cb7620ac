"""ParaView export (compare/viewers/export.py): the series read back with VTK equals the run's snapshots.

One small reference run (40 discs, 2000 steps, 5 snapshots) is exported through the CLI; every .vtm is read
with VTK's own XML reader. Positions, velocities and radii must come back exactly (the appended raw binary
format stores float64 unchanged); the contact counts are recomputed here by brute force over all pairs (not
with the exporter's neighbour search); times and walls come from the run's sample series.
"""
import json
import subprocess
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from compare.viewers import export
from reference.outputs import load_run
from tests.support.cli import ROOT, python_m, run_module

vtk_io = pytest.importorskip("vtkmodules.vtkIOXML", reason="python3-vtk9 is not installed")


def small_run(out: Path) -> Path:
    """A complete reference run: 40 discs sheared for 2000 steps, a snapshot every 500 steps."""
    subprocess.run(python_m("reference", "run", "asym-shear", "--steps", "2000", "--seed", "2",
                            "--set", "observables.transient_steps=1000", "--set", "box.n=40",
                            "--set", "run.snapshot_every=500", "--out", out, "--quiet"), cwd=ROOT, check=True)
    return out


cli = partial(run_module, "compare")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return small_run(tmp_path_factory.mktemp("export") / "run")


def read_vtm(path: Path):
    """(discs point arrays as numpy, wall segments (3, 2, 2), time from the reader's TIME_STEPS, step)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    reader = vtk_io.vtkXMLMultiBlockDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    block = reader.GetOutput()
    names = [block.GetMetaData(k).Get(block.NAME()) for k in range(block.GetNumberOfBlocks())]
    discs, walls = block.GetBlock(names.index("discs")), block.GetBlock(names.index("walls"))
    data = {"points": vtk_to_numpy(discs.GetPoints().GetData())}
    for name in ("radius", "velocity", "contacts"):
        data[name] = vtk_to_numpy(discs.GetPointData().GetArray(name))
    data["n_verts"] = discs.GetNumberOfVerts()
    segments = vtk_to_numpy(walls.GetPoints().GetData())[:, :2].reshape(3, 2, 2)
    step = int(vtk_to_numpy(block.GetFieldData().GetArray("step"))[0])
    return data, segments, times, step


def brute_force_contacts(pos, radius):
    """Overlapping pairs per disc from all N² distances."""
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    touching = d < radius[:, None] + radius[None, :]
    np.fill_diagonal(touching, False)
    return touching.sum(axis=1)


def test_export_reads_back_as_the_snapshots(run, tmp_path):
    out = tmp_path / "vtk"
    result = cli("export", run, "--out", out)
    assert result.returncode == 0, result.stderr
    _, series = load_run(run)
    steps = series["snap_step"]
    index = json.loads((out / export.SERIES_INDEX).read_text())
    assert [f["name"] for f in index["files"]] == [f"snapshot_{s:08d}.vtm" for s in steps]
    t_snap = series["t"][np.searchsorted(series["step"], steps)]
    np.testing.assert_array_equal([f["time"] for f in index["files"]], t_snap)
    top = np.max(series["snap_pos"][:, :, 1] + series["radius"])
    contacts_seen = 0
    for k, entry in enumerate(index["files"]):
        data, segments, times, step = read_vtm(out / entry["name"])
        assert step == steps[k] and times == (t_snap[k],)
        pos, vel, radius = series["snap_pos"][k], series["snap_vel"][k], series["radius"]
        assert data["n_verts"] == len(pos)
        np.testing.assert_array_equal(data["points"], np.column_stack([pos, np.zeros(len(pos))]))
        np.testing.assert_array_equal(data["velocity"], np.column_stack([vel, np.zeros(len(vel))]))
        np.testing.assert_array_equal(data["radius"], radius)
        np.testing.assert_array_equal(data["contacts"], brute_force_contacts(pos, radius))
        contacts_seen += data["contacts"].sum()
        wall = series["wall_pos"][np.searchsorted(series["step"], steps[k])]
        np.testing.assert_array_equal(segments[0, :, 0], [wall[0, 0]] * 2)   # left wall at its x
        np.testing.assert_array_equal(segments[1, :, 0], [wall[1, 0]] * 2)   # right wall at its x
        np.testing.assert_array_equal(segments[2, :, 1], [wall[2, 1]] * 2)   # bottom at its y
        assert segments[0, 1, 1] > top and segments[2, 0, 0] == wall[0, 0] and segments[2, 1, 0] == wall[1, 0]
    assert contacts_seen > 0  # a settled pile has contacts: the comparison above is not between zeros


def test_force_replaces_an_earlier_export_only(run, tmp_path):
    """--force replaces what an export wrote; a directory holding anything else (a file of the user's, even
    beside an earlier export) is refused with --force too, and left as it was."""
    out = tmp_path / "vtk"
    assert cli("export", run, "--out", out).returncode == 0
    assert cli("export", run, "--out", out).returncode == 2  # not empty, no --force
    assert cli("export", run, "--out", out, "--force").returncode == 0
    assert (out / export.SERIES_INDEX).exists()
    (out / "notes.txt").write_text("the user's own notes")
    result = cli("export", run, "--out", out, "--force")
    assert result.returncode == 2 and "did not write" in result.stderr and "notes.txt" in result.stderr
    assert (out / "notes.txt").read_text() == "the user's own notes" and (out / export.SERIES_INDEX).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vtk"]  # no staging directory, no lock left


def incomplete_run(run: Path, tmp_path: Path) -> Path:
    """A copy of ``run`` whose meta.json says it is still running (a killed run)."""
    copy = tmp_path / "killed"
    copy.mkdir()
    meta = json.loads((run / "meta.json").read_text())
    (copy / "meta.json").write_text(json.dumps({**meta, "status": "running"}))
    (copy / "series.npz").write_bytes((run / "series.npz").read_bytes())
    return copy


@pytest.mark.parametrize("case, message", [
    ("missing", "no readable meta.json"),
    ("incomplete", "not complete"),
    ("under-a-file", "cannot write"),
    ("non-empty", "not empty"),
    ("into-the-run", "contains the run"),
])
def test_bad_input_one_line_exit_2_nothing_written(run, tmp_path, case, message):
    source, out = run, tmp_path / "out"
    if case == "missing":
        source = tmp_path / "no-such-run"
    elif case == "incomplete":
        source = incomplete_run(run, tmp_path)
    elif case == "under-a-file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "out"
    elif case == "non-empty":
        out.mkdir()
        (out / "keep.txt").write_text("x")
    elif case == "into-the-run":
        out = run.parent
    before = sorted(p.name for p in tmp_path.rglob("*"))
    run_files = sorted(p.name for p in run.parent.rglob("*"))
    result = cli("export", source, "--out", out)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: ") and message in result.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    assert sorted(p.name for p in run.parent.rglob("*")) == run_files


def test_wall_segments_follow_each_wall():
    """Distinct coordinates for every wall reference point, so that no coordinate can stand in for another
    (in the run above the bottom's reference point is (0, 0))."""
    walls = np.array([[0.1, -0.3], [2.9, 0.4], [1.5, 0.05]])
    expected = [[[0.1, 0.05], [0.1, 5.0]], [[2.9, 0.05], [2.9, 5.0]], [[0.1, 0.05], [2.9, 0.05]]]
    np.testing.assert_array_equal(export.wall_segments(walls, 5.0), expected)
