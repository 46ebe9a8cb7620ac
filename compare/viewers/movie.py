"""``python3 -m compare movie RUN --out FILE.mp4|FILE.gif [--b RUN2] [--trails K] [--every K]``: a run as a movie.

One frame per snapshot (every K-th with ``--every K``): the discs to scale (matplotlib EllipseCollection in
data units), the three walls at their positions of that snapshot (:func:`compare.viewers.export.wall_segments`), and
in each panel's title the time in s and, for a vibrated scene, the drive phase φ = f t mod 1, for a sheared
one the wall travel in cm (the largest displacement of a wall's reference point since the first sample).
``--trails K`` draws each disc's path through its positions in the previous K frames (the displacement over
those frames). ``--b RUN2`` puts a second run beside the first, frame by frame at the snapshot steps both
runs have (a cross-validation: the same scene in two engines). ``.mp4`` is encoded by ffmpeg (Debian's
``ffmpeg``), ``.gif`` by Pillow (``python3-pil``), both through matplotlib's animation writers.

The movie is written to a hidden temporary file beside FILE and moved onto FILE when the last frame is written
(onto an existing FILE only with ``--force``, and only onto an MP4 or GIF file); an interrupted movie (Ctrl-C,
SIGTERM, an error) removes its temporary file and leaves FILE as it was. Exit status 0; 2 on bad input (one line on stderr); 130 when interrupted.
"""
from __future__ import annotations

import errno
import logging
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.commands import MAX_DPI, MIN_DISC_PIXELS, MOVIE_DPI, PANEL_INCHES
from compare.commands import movie as add_arguments
from reference.commandline import BadInput
from compare.viewers.export import snapshot_times, wall_segments, wall_top
from compare.observables.heap import snapshot_walls
from reference.commandline import writer_failure
from reference.outputs import load_run
from reference.ownership import check_file_output, writer_lock
from reference.scenes.drive import drive_frequency, wall_speed

FORMATS = (".mp4", ".gif")
TITLE_INCHES = 1.2      # above and below a panel's box: its two title lines and the x axis label
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's convention


@dataclass
class Panel:
    """One run as drawn: label, its scene, snapshot steps (S,), times (S,) s, positions (S, N, 2) cm, radii
    (N,) cm, wall reference points (S, 3, 2) cm, the side walls' top (cm) and the first sample's walls (3, 2)."""

    label: str
    scene: dict
    steps: np.ndarray
    times: np.ndarray
    pos: np.ndarray
    radius: np.ndarray
    walls: np.ndarray
    top: float
    walls_start: np.ndarray

    @classmethod
    def load(cls, run_dir) -> "Panel":
        meta, series = load_run(run_dir)
        try:
            walls = snapshot_walls(series)
        except ValueError as err:
            raise BadInput(f"{run_dir}: {err}") from None
        label = f"{Path(run_dir).name} ({meta['engine']}/{meta['law']})"
        return cls(label, meta["scene"], series["snap_step"], snapshot_times(series), series["snap_pos"],
                   series["radius"], walls, wall_top(series), series["wall_pos"][0])

    def caption(self, k: int) -> str:
        """'t = … s' and the drive phase (vibrated) or the wall travel (sheared) of snapshot k."""
        t = float(self.times[k])
        text = f"t = {t:.4f} s"
        frequency = drive_frequency(self.scene)
        if frequency is not None:
            text += f", φ = {(frequency * t) % 1.0:.2f}"
        elif wall_speed(self.scene) is not None:
            travel = np.linalg.norm(self.walls[k] - self.walls_start, axis=1).max()
            text += f", wall travel {travel:.3f} cm"
        return text


def frame_indices(panels: list[Panel], every: int) -> list[list[int]]:
    """Per panel, the snapshot index of each frame: the snapshot steps all panels share, every ``every``-th."""
    common = panels[0].steps
    for panel in panels[1:]:
        common = np.intersect1d(common, panel.steps)
    if len(common) == 0:
        raise BadInput("the runs share no snapshot step; they cannot be shown side by side")
    common = common[::every]
    return [list(np.searchsorted(p.steps, common)) for p in panels]


def trail_segments(pos: np.ndarray, frames: list[int], f: int, trails: int) -> np.ndarray:
    """Each disc's path (N, m, 2) through its positions in frames f − trails … f (m ≤ trails + 1)."""
    history = frames[max(0, f - trails):f + 1]
    return np.transpose(pos[history], (1, 0, 2))


def limits(panel: Panel, indices: list[int]) -> tuple[tuple, tuple]:
    """((x0, x1), (y0, y1)) cm: the box over the frames' wall positions, 0.1 cm margin, up to the walls' top."""
    used = panel.walls[indices]
    return ((used[:, 0, 0].min() - 0.1, used[:, 1, 0].max() + 0.1), (used[:, 2, 1].min() - 0.1, panel.top))


def figure_inches(panels: list[Panel], frames: list[list[int]]) -> tuple[float, float]:
    """(width, height) in: PANEL_INCHES wide per panel, as tall as the tallest box drawn to scale plus
    TITLE_INCHES for the titles and axis labels."""
    aspect = max((y1 - y0) / (x1 - x0) for (x0, x1), (y0, y1) in map(limits, panels, frames))
    return PANEL_INCHES * len(panels), PANEL_INCHES * aspect + TITLE_INCHES


def movie_dpi(axes, radii) -> int:
    """The resolution of a movie without ``--dpi``: the smallest pixels per inch at which the smallest disc of
    every panel is ``MIN_DISC_PIXELS`` (4) across, but at least ``MOVIE_DPI`` (100) and at most ``MAX_DPI``
    (:mod:`compare.commands`, which the ``--dpi`` help quotes).

    The rule: a disc of diameter d cm in an axis w inches wide that shows L cm is d·w/L inches, so
    d·w·dpi/L pixels, and dpi = ceil(MIN_DISC_PIXELS · L / (d · w)), d the smallest diameter, w/L read from the
    laid-out axes (aspect applied). The 800 discs of the vibrated scenes (W = 10 cm, L = 10.2 cm with the
    margins; radii redrawn outside 0.05–0.15 cm, so d ≥ 0.1 cm; w ≈ 3.3 in of the 4-in panel) need about
    4 · 10.2 / (0.1 · 3.3) ≈ 125 dpi, a 500-px panel; at the former 60 dpi their smallest discs were 2 px and
    merged. The 3-cm sheared box needs about 40, so the legibility floor sets it there.
    axes: one laid-out matplotlib axis per panel; radii: the panels' radii (N,) cm, in the same order.
    """
    needed = MOVIE_DPI
    for ax, radius in zip(axes, radii):
        ax.apply_aspect()
        inches = ax.get_position().width * ax.figure.get_figwidth()
        span = abs(np.diff(ax.get_xlim())[0])
        needed = max(needed, math.ceil(MIN_DISC_PIXELS * span / (2.0 * float(np.min(radius)) * inches)))
    return min(needed, MAX_DPI)


class Drawing:
    """The figure: one axis per panel with discs, walls and trails, updated in place frame by frame."""

    def __init__(self, panels: list[Panel], frames: list[list[int]], trails: int):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import EllipseCollection, LineCollection
        self.panels, self.frames, self.trails = panels, frames, trails
        self.fig, axes = plt.subplots(1, len(panels), figsize=figure_inches(panels, frames), squeeze=False)
        self.axes, self.discs, self.walls, self.paths = list(axes[0]), [], [], []
        for ax, panel, indices in zip(self.axes, panels, frames):
            diameter = 2.0 * panel.radius
            discs = EllipseCollection(diameter, diameter, np.zeros_like(diameter), units="xy",
                                      offsets=panel.pos[indices[0]], offset_transform=ax.transData,
                                      facecolors="0.75", edgecolors="k", linewidths=0.3)
            ax.add_collection(discs)
            paths = LineCollection([], colors="tab:red", linewidths=1.0)
            ax.add_collection(paths)
            self.discs.append(discs)
            self.paths.append(paths)
            self.walls.append([ax.plot([], [], "k-", lw=2)[0] for _ in range(3)])
            ax.set_xlim(*limits(panel, indices)[0])
            ax.set_ylim(*limits(panel, indices)[1])
            ax.set_aspect("equal")
            ax.set_xlabel("x (cm)")
        self.axes[0].set_ylabel("y (cm)")
        self.fig.tight_layout()

    def draw(self, f: int) -> None:
        """Move every artist to frame ``f``."""
        for k, panel in enumerate(self.panels):
            s = self.frames[k][f]
            self.discs[k].set_offsets(panel.pos[s])
            for line, segment in zip(self.walls[k], wall_segments(panel.walls[s], panel.top)):
                line.set_data(segment[:, 0], segment[:, 1])
            if self.trails:
                self.paths[k].set_segments(trail_segments(panel.pos, self.frames[k], f, self.trails))
            self.axes[k].set_title(f"{panel.label}\nstep {int(panel.steps[s])}, {panel.caption(s)}", fontsize=8)

    def close(self) -> None:
        import matplotlib.pyplot as plt
        plt.close(self.fig)


def movie_writer(suffix: str, fps: float):
    """matplotlib's ffmpeg (.mp4) or Pillow (.gif) writer; BadInput when ffmpeg is not installed."""
    from matplotlib import animation
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if not animation.writers.is_available("ffmpeg"):
        raise BadInput("writing .mp4 needs ffmpeg (apt-get install ffmpeg); or write a .gif")
    logging.getLogger(animation.__name__).setLevel(logging.ERROR)  # ffmpeg's own failure report: one line is ours
    return animation.FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])


def check_args(args) -> None:
    if args.out.suffix.lower() not in FORMATS:
        raise BadInput(f"--out {args.out}: the movie must end in .mp4 or .gif")
    if args.out.is_dir():
        raise BadInput(f"--out {args.out} is a directory")
    if not args.out.parent.is_dir():
        raise BadInput(f"--out {args.out}: directory {args.out.parent} does not exist")
    check_file_output(args.out, args.force, is_movie_file)


def is_movie_file(path: Path) -> bool:
    """Whether ``path`` starts as a GIF or an MP4 file does (what ``--force`` may replace)."""
    with open(path, "rb") as fh:
        head = fh.read(12)
    return head[:6] in (b"GIF87a", b"GIF89a") or head[4:8] == b"ftyp"


def write_movie(panels: list[Panel], out: Path, every: int = 1, trails: int = 0, fps: float = 10.0,
                dpi: int | None = None) -> int:
    """Render the panels' frames into ``out`` through a temporary file at ``dpi`` (None: :func:`movie_dpi`);
    returns the number of frames."""
    frames = frame_indices(panels, every)
    writer = movie_writer(out.suffix.lower(), fps)
    partial = out.with_name(f".{out.stem}.partial-{os.getpid()}{out.suffix}")
    drawing = Drawing(panels, frames, trails)
    if dpi is None:
        dpi = movie_dpi(drawing.axes, [p.radius for p in panels])
    try:
        with writer.saving(drawing.fig, str(partial), dpi):
            for f in range(len(frames[0])):
                drawing.draw(f)
                writer.grab_frame()
        os.replace(partial, out)
    except (OSError, subprocess.CalledProcessError) as err:
        if not isinstance(err, OSError) or err.errno == errno.EPIPE:  # ffmpeg gave up: it says why only to itself
            err = writer_failure(partial, "ffmpeg")
        raise BadInput(f"cannot write --out {out}: {err.strerror or err}") from None
    finally:
        partial.unlink(missing_ok=True)
        drawing.close()
    return len(frames[0])


def main(args) -> int:
    """``python3 -m compare movie``: exit 0, 130 when interrupted, BadInput / RunIncomplete (exit 2 from
    :mod:`compare.cli`)."""
    check_args(args)  # before the lock, which would make FILE's missing directory
    panels = [Panel.load(args.run)] + ([Panel.load(args.b)] if args.b else [])
    try:  # SIGTERM unwinds as Ctrl-C does (compare.cli): no partial file
        with writer_lock(args.out):
            n = write_movie(panels, args.out, args.every, args.trails, args.fps, args.dpi)
    except KeyboardInterrupt:
        print(f"interrupted: {args.out} not written", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"{n} frame(s) -> {args.out}")
    return 0
