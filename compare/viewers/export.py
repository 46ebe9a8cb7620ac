"""``python3 -m compare export RUN --out DIR [--force]``: a run as a time series that ParaView opens.

Any complete run directory, of either engine, becomes one VTK multiblock file per snapshot,
``DIR/snapshot_<step>.vtm`` (8-digit step), written with VTK's own XML writers (Debian's ``python3-vtk9``),
and ``DIR/snapshots.vtm.series``, ParaView's JSON index of a file series (name and time of each file). Each
multiblock holds three blocks:

* ``discs`` — vtkPolyData, one vertex per disc at (x, y, 0) cm, point data ``radius`` (cm), ``velocity``
  (cm/s, z = 0) and ``contacts`` (particle–particle overlaps of that disc in that snapshot, from positions and
  radii: :func:`compare.observables.order.close_pairs` with factor 1);
* ``walls`` — vtkPolyData, three line segments (left, right, bottom; cell data ``wall`` = 0, 1, 2) at the
  walls' positions of that snapshot; the side walls reach one largest disc diameter above the highest disc
  top of the whole run, so the walls keep one height over the series; cell data ``force`` (dyn, z = 0), the
  force of each wall on the particles at that step (the ``wall_force`` series);
* ``contacts`` — vtkPolyData, one line cell per touching contact, with its own two points: from the centre of
  disc ``i`` to the centre of disc ``j``, or, at a wall, to the disc centre's projection on the wall (its
  contact point), at the snapshot's positions. Cell data ``i``, ``j`` (disc indices; j = -1 at a wall),
  ``wall`` (-1 for a disc pair, else 0, 1, 2), ``overlap`` (cm), and, where the run recorded its contacts
  (:data:`reference.outputs.CONTACT_KEYS`), ``normal_force`` (dyn; > 0 pushes the discs apart),
  ``tangential_force`` (dyn, signed: the component along s, the unit normal n from j, or the wall, to i turned
  clockwise by π/2; the force on i is F_n n + F_s s and j gets the opposite, so the sign does not depend on
  which disc is called i) and ``normal_velocity`` (cm/s, (v_i - v_j)·n; left out where the engine does not
  give it: YADE's native law). ``normal_force`` and ``overlap`` are also point data (both ends of a line), so
  that a Tube filter can vary its radius by them. The recorded contacts are those of the force evaluation of
  the snapshot's sample (their wall contacts sum to ``force`` of the walls block), made at the positions that
  evaluation saw (gear5's predictor; x_n before the update for leapfrog and YADE): their ``overlap`` is the
  recorded one, and a contact that opened or closed within that last step can differ from the snapshot's
  own geometry. A run without recorded contacts (written before they were) gets each snapshot's contacts
  from its positions: the pairs and (disc, wall) contacts with overlap > 0, ``overlap`` only, no forces; the
  command then says so in one line. A snapshot without any contact has no ``contacts`` block in its file
  (VTK's writer leaves empty datasets out).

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
from reference.outputs import has_contacts, load_run, snapshot_contacts
from reference.ownership import check_replaceable, remove_output, write_manifest, writer_lock
from reference.walls import AXIS, NORMALS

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


def geometric_contacts(pos: np.ndarray, radius: np.ndarray, walls: np.ndarray) -> dict:
    """The contacts of a configuration from its geometry alone, in the form of
    :func:`reference.outputs.snapshot_contacts` but only ``i``, ``j`` (the other disc, or -1 - wall) and
    ``overlap`` (cm, > 0): the pairs i < j with overlap > 0, then each disc at each wall (reference points
    ``walls`` (3, 2)) that it overlaps; pos (N, 2), radius (N,) cm."""
    pairs = close_pairs(pos, radius, 1.0)
    i, j = pairs[:, 0], pairs[:, 1]
    overlap = radius[i] + radius[j] - np.linalg.norm(pos[i] - pos[j], axis=1)
    gap = (pos[:, AXIS] - walls[np.arange(3), AXIS]) * NORMALS[np.arange(3), AXIS]  # (N, 3) centre to wall
    disc, wall = np.nonzero(radius[:, None] - gap > 0)
    return {"i": np.concatenate((i, disc)), "j": np.concatenate((j, -1 - wall)),
            "overlap": np.concatenate((overlap, radius[disc] - gap[disc, wall]))}


def contact_lines(pos: np.ndarray, contacts: dict, walls: np.ndarray) -> np.ndarray:
    """End points (C, 2, 2) cm of each contact's line: disc i's centre, then disc j's, or for a wall contact
    (j = -1 - wall) the centre's projection on that wall (reference points ``walls`` (3, 2))."""
    i, j = np.asarray(contacts["i"], np.int64), np.asarray(contacts["j"], np.int64)
    start, end = pos[i], pos[np.maximum(j, 0)].copy()
    at_wall = np.flatnonzero(j < 0)
    wall = -1 - j[at_wall]
    end[at_wall] = start[at_wall]
    end[at_wall, AXIS[wall]] = walls[wall, AXIS[wall]]
    return np.stack((start, end), axis=1)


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


def contacts_block(pos: np.ndarray, contacts: dict, walls: np.ndarray):
    """vtkPolyData of one snapshot's contacts (the module docstring's ``contacts`` block) from ``contacts``, a
    dict of :data:`reference.outputs.CONTACT_FIELDS` (or only ``i``, ``j``, ``overlap``: geometry only)."""
    c = len(contacts["i"])
    poly = _polydata(contact_lines(pos, contacts, walls).reshape(2 * c, 2), np.arange(2 * c).reshape(c, 2), "lines")
    j = np.asarray(contacts["j"], np.int32)
    cells, points = poly.GetCellData(), poly.GetPointData()
    cells.AddArray(_array(np.asarray(contacts["i"], np.int32), "i"))
    cells.AddArray(_array(np.maximum(j, -1), "j"))
    cells.AddArray(_array(np.where(j < 0, -1 - j, -1).astype(np.int32), "wall"))
    named = {"overlap": "overlap", "fn": "normal_force", "fs": "tangential_force", "vn": "normal_velocity"}
    for key, name in named.items():
        if key in contacts and not (key == "vn" and np.all(np.isnan(contacts[key]))):
            cells.AddArray(_array(contacts[key], name))
            if key in ("overlap", "fn"):
                points.AddArray(_array(np.repeat(contacts[key], 2), name))  # both ends of each line
    cells.SetActiveScalars("normal_force" if "fn" in contacts else "overlap")
    points.SetActiveScalars("normal_force" if "fn" in contacts else "overlap")
    return poly


def snapshot_block(pos: np.ndarray, vel: np.ndarray, radius: np.ndarray, walls: np.ndarray, top: float,
                   time: float, step: int, wall_force: np.ndarray | None = None, contacts: dict | None = None):
    """The vtkMultiBlockDataSet of one snapshot: block 0 ``discs`` (pos, vel (N, 2), radius (N,)), block 1
    ``walls`` (reference points walls (3, 2), side walls up to ``top`` cm; ``wall_force`` (3, 2) dyn as cell data
    ``force``, when given), block 2 ``contacts`` (:func:`contacts_block`; None: from the geometry,
    :func:`geometric_contacts`); field data TimeValue (s), step."""
    from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet, vtkMultiBlockDataSet
    discs = _polydata(pos, np.arange(len(pos))[:, None], "verts")
    point_data = discs.GetPointData()
    point_data.AddArray(_array(radius, "radius"))
    point_data.AddArray(_array(_xyz(vel), "velocity"))
    point_data.AddArray(_array(contact_counts(pos, radius).astype(np.int32), "contacts"))
    point_data.SetActiveScalars("radius")
    walls_poly = _polydata(wall_segments(walls, top).reshape(6, 2), np.arange(6).reshape(3, 2), "lines")
    walls_poly.GetCellData().AddArray(_array(np.arange(3, dtype=np.int32), "wall"))
    if wall_force is not None:
        walls_poly.GetCellData().AddArray(_array(_xyz(wall_force), "force"))
    lines = contacts_block(pos, geometric_contacts(pos, radius, walls) if contacts is None else contacts, walls)
    block = vtkMultiBlockDataSet()
    for k, (name, data) in enumerate((("discs", discs), ("walls", walls_poly), ("contacts", lines))):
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
    wall_force = series["wall_force"][np.searchsorted(series["step"], series["snap_step"])]
    contacts = snapshot_contacts(series) if has_contacts(series) else [None] * len(series["snap_step"])
    files = []
    for k, step in enumerate(series["snap_step"]):
        path = out / snapshot_name(step)
        write_block(snapshot_block(series["snap_pos"][k], series["snap_vel"][k], series["radius"], walls[k], top,
                                   float(times[k]), int(step), wall_force[k], contacts[k]), path)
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


def export_run(run_dir, out, force: bool = False, notice=None) -> list[Path]:
    """Export a complete run directory to ``out`` (see the module docstring); returns the .vtm paths.
    ``notice(line)`` is told, once, when the run recorded no contacts (the contacts block is then geometry only).

    Raises :class:`BadInput` (RunIncomplete for a missing or incomplete run) before anything is written.
    """
    run_dir, out = Path(run_dir), Path(out)
    _, series = load_run(run_dir)
    with writer_lock(out):
        check_out(run_dir, out, force)
        files = write_export(series, out)
    if notice is not None and not has_contacts(series):
        notice(f"{run_dir} records no contact forces (a run written before they were): the contacts block holds "
               "each snapshot's overlaps from positions, without forces")
    return files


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
    files = export_run(args.run, args.out, args.force, notice=print)
    print(f"{len(files)} snapshot(s) of {args.run} -> {args.out / SERIES_INDEX} (ParaView: open that file)")
    return 0
