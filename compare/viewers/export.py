"""``python3 -m compare export RUN --out DIR [--force]``: a run as a time series that ParaView opens.

Any complete run directory, of either engine, becomes one VTK multiblock file per snapshot,
``DIR/snapshot_<step>.vtm`` (8-digit step), written with VTK's own XML writers (Debian's ``python3-vtk9``),
and ``DIR/snapshots.vtm.series``, ParaView's JSON index of a file series (name and time of each file). Each
multiblock holds two blocks:

* ``discs`` — vtkPolyData, one vertex per disc at (x, y, 0) cm, point data ``radius`` (cm), ``velocity``
  (cm/s, z = 0) and ``contacts`` (particle–particle overlaps of that disc in that snapshot, from positions and
  radii: :func:`compare.observables.order.close_pairs` with factor 1);
* ``walls`` — vtkPolyData, three line segments (left, right, bottom; cell data ``wall`` = 0, 1, 2) at the
  walls' positions of that snapshot; the side walls reach one largest disc diameter above the highest disc
  top of the whole run, so the walls keep one height over the series.

Every file carries field data ``TimeValue`` (s; VTK's XML readers report it as the file's time, and
ParaView's file-series reader orders by it) and ``step``. In ParaView, open ``snapshots.vtm.series`` (or the
``snapshot_..vtm`` group), then draw the discs to scale with the *Point Gaussian* representation, *Scale By
Array* ``radius`` (or a Glyph filter: sphere, scale array ``radius``, scale factor 2).

The series is written into a fresh hidden directory beside ``DIR`` and moved into place when complete, so
a failure leaves nothing behind. Exit status 0; 2 on bad input (a missing or incomplete run, an unwritable
``--out``, an existing non-empty ``--out`` without ``--force``), with one line on stderr.
"""
from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from compare.commands import export as add_arguments
from reference.commandline import BadInput
from compare.observables.heap import snapshot_walls
from compare.observables.order import close_pairs, neighbour_counts
from reference.commandline import writer_failure
from reference.outputs import load_run
from reference.ownership import check_replaceable, remove_output, write_manifest, writer_lock

SERIES_INDEX = "snapshots.vtm.series"
WALL_NAMES = ("left", "right", "bottom")


# ------------------------------------------------------------------------------------------ snapshot data
def snapshot_times(series: dict) -> np.ndarray:
    """Time in s (S,) of each snapshot: the sample time ``t`` at its step (snapshots are sample steps)."""
    idx = np.searchsorted(series["step"], series["snap_step"])
    if np.any(idx >= len(series["step"])) or not np.array_equal(series["step"][idx], series["snap_step"]):
        raise BadInput("snapshots are not taken at sample steps (run.snapshot_every must be a multiple of "
                       "run.sample_every)")
    return series["t"][idx]


def wall_top(series: dict) -> float:
    """Upper end (cm) of the drawn side walls: the highest disc top over all snapshots plus one largest
    diameter, so that every disc stays inside the drawn box in every snapshot."""
    radius = series["radius"]
    return float(np.max(series["snap_pos"][:, :, 1] + radius) + 2.0 * radius.max())


def wall_segments(walls: np.ndarray, top: float) -> np.ndarray:
    """End points (3, 2, 2) cm of the left, right and bottom walls for wall reference points ``walls`` (3, 2):
    left x = walls[0, 0], right x = walls[1, 0], bottom y = walls[2, 1]; side walls from the bottom to ``top``."""
    x_left, x_right, y_bottom = walls[0, 0], walls[1, 0], walls[2, 1]
    return np.array([[[x_left, y_bottom], [x_left, top]],
                     [[x_right, y_bottom], [x_right, top]],
                     [[x_left, y_bottom], [x_right, y_bottom]]], float)


def contact_counts(pos: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Particle–particle contacts (N,) of each disc: pairs with overlap > 0; pos (N, 2), radius (N,) cm."""
    return neighbour_counts(close_pairs(pos, radius, 1.0), len(pos))


# -------------------------------------------------------------------------------------------- VTK blocks
def _array(values, name: str):
    """A named VTK array holding a copy of ``values`` ((n,) or (n, k))."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    array = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
    array.SetName(name)
    return array


def _xyz(points2d: np.ndarray) -> np.ndarray:
    """(n, 2) → (n, 3) with z = 0."""
    return np.column_stack([points2d, np.zeros(len(points2d))])


def _polydata(points2d: np.ndarray, cells: np.ndarray, kind: str):
    """vtkPolyData with points (n, 2) and cells (c, k) of point indices, as vertices or lines (``kind``)."""
    from vtkmodules.util.numpy_support import numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    points = vtkPoints()
    points.SetData(_array(_xyz(points2d), "Points"))
    offsets = np.arange(0, cells.size + 1, cells.shape[1], dtype=np.int64)
    cell_array = vtkCellArray()
    cell_array.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True),
                       numpy_to_vtkIdTypeArray(cells.ravel().astype(np.int64), deep=True))
    poly = vtkPolyData()
    poly.SetPoints(points)
    (poly.SetVerts if kind == "verts" else poly.SetLines)(cell_array)
    return poly


def snapshot_block(pos: np.ndarray, vel: np.ndarray, radius: np.ndarray, walls: np.ndarray, top: float,
                   time: float, step: int):
    """The vtkMultiBlockDataSet of one snapshot: block 0 ``discs`` (pos, vel (N, 2), radius (N,)), block 1
    ``walls`` (reference points walls (3, 2), side walls up to ``top`` cm); field data TimeValue (s), step."""
    from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet, vtkMultiBlockDataSet
    discs = _polydata(pos, np.arange(len(pos))[:, None], "verts")
    point_data = discs.GetPointData()
    point_data.AddArray(_array(radius, "radius"))
    point_data.AddArray(_array(_xyz(vel), "velocity"))
    point_data.AddArray(_array(contact_counts(pos, radius).astype(np.int32), "contacts"))
    point_data.SetActiveScalars("radius")
    walls_poly = _polydata(wall_segments(walls, top).reshape(6, 2), np.arange(6).reshape(3, 2), "lines")
    walls_poly.GetCellData().AddArray(_array(np.arange(3, dtype=np.int32), "wall"))
    block = vtkMultiBlockDataSet()
    for k, (name, data) in enumerate((("discs", discs), ("walls", walls_poly))):
        block.SetBlock(k, data)
        block.GetMetaData(k).Set(vtkCompositeDataSet.NAME(), name)
    block.GetFieldData().AddArray(_array(np.array([time], float), "TimeValue"))
    block.GetFieldData().AddArray(_array(np.array([step], np.int64), "step"))
    return block


def write_block(block, path: Path) -> None:
    """Write a multiblock with VTK's XML writer (``path`` .vtm plus its folder of pieces); raises OSError on
    failure (ENOSPC for a full disk), VTK's own messages silenced (thousands of lines for one failed series)."""
    from vtkmodules.vtkCommonCore import vtkObject
    from vtkmodules.vtkIOXML import vtkXMLMultiBlockDataWriter
    vtkObject.GlobalWarningDisplayOff()
    writer = vtkXMLMultiBlockDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(block)
    writer.SetDataModeToAppended()
    if writer.Write() != 1:
        raise writer_failure(path, "VTK's XML writer")


def snapshot_name(step: int) -> str:
    return f"snapshot_{int(step):08d}.vtm"


def write_series(series: dict, out: Path) -> list[Path]:
    """Write every snapshot of a run's series into the existing directory ``out``; returns the .vtm paths."""
    times, walls, top = snapshot_times(series), snapshot_walls(series), wall_top(series)
    files = []
    for k, step in enumerate(series["snap_step"]):
        path = out / snapshot_name(step)
        write_block(snapshot_block(series["snap_pos"][k], series["snap_vel"][k], series["radius"], walls[k], top,
                                   float(times[k]), int(step)), path)
        files.append(path)
    index = {"file-series-version": "1.0",
             "files": [{"name": p.name, "time": float(t)} for p, t in zip(files, times)]}
    (out / SERIES_INDEX).write_text(json.dumps(index, indent=1))
    return files


# ------------------------------------------------------------------------------------------- placement
def check_out(run_dir: Path, out: Path, force: bool) -> None:
    """Refuse an --out that would hold or replace the run itself, that is not a directory, or that is a
    non-empty directory without ``force``; with ``force``, one that holds anything an export did not write
    (:func:`reference.ownership.check_replaceable`)."""
    run, target = run_dir.resolve(), out.resolve()
    if target == run or target in run.parents:
        raise BadInput(f"--out {out} contains the run {run_dir}; choose another directory")
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise BadInput(f"--out {out} exists and is not empty (use --force to replace an earlier export)")
        check_replaceable(out, "--out", inputs=(run_dir,))


def export_run(run_dir, out, force: bool = False) -> list[Path]:
    """Export a complete run directory to ``out`` (see the module docstring); returns the .vtm paths.

    Raises :class:`BadInput` (RunIncomplete for a missing or incomplete run) before anything is written.
    """
    run_dir, out = Path(run_dir), Path(out)
    _, series = load_run(run_dir)
    with writer_lock(out):
        check_out(run_dir, out, force)
        return write_export(series, out)


def write_export(series: dict, out: Path) -> list[Path]:
    """Write the series into a hidden staging directory beside ``out`` with its manifest, then put it in
    place of ``out`` (an earlier export that :func:`check_out` accepted)."""
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.export-", dir=parent))
        staging.chmod(0o755)  # mkdtemp's 0700 would otherwise become --out's mode
    except OSError as err:
        raise BadInput(f"cannot write --out {out}: {err.strerror or err}") from None
    try:
        write_series(series, staging)
        write_manifest(staging, "python3 -m compare export")
        if out.exists():
            remove_output(out)
        staging.rename(out)
    except OSError as err:
        raise BadInput(f"cannot write --out {out}: {err.strerror or err}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [out / p.name for p in sorted(out.glob("snapshot_*.vtm"))]


def main(args) -> int:
    """``python3 -m compare export``: exit 0, or BadInput / RunIncomplete (exit 2 from :mod:`compare.cli`)."""
    files = export_run(args.run, args.out, args.force)
    print(f"{len(files)} snapshot(s) of {args.run} -> {args.out / SERIES_INDEX} (ParaView: open that file)")
    return 0
