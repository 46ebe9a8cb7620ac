"""Movies (compare/viewers/movie.py): GIFs read back with Pillow, MP4s with ffprobe, interrupted movies leave nothing.

One small reference run (40 discs sheared for 4000 steps, 41 snapshots) and a copy of it sampled half as
often (a second run with other snapshot steps) serve every test.
"""
import argparse
import json
import shutil
import signal
import subprocess
import time
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from compare.viewers import movie
from reference.outputs import select_snapshots
from tests.support.cli import ROOT, python_m, run_module

DPI = 40  # small frames: 160 px per panel


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(run with 41 snapshots, a copy keeping every other snapshot)."""
    d = tmp_path_factory.mktemp("movie")
    a = d / "a"
    subprocess.run(python_m("reference", "run", "asym-shear", "--steps", "4000", "--seed", "2",
                            "--set", "observables.transient_steps=1000", "--set", "box.n=40",
                            "--set", "run.snapshot_every=100", "--out", a, "--quiet"), cwd=ROOT, check=True)
    b = d / "b"
    b.mkdir()
    (b / "meta.json").write_text((a / "meta.json").read_text())
    with np.load(a / "series.npz") as data:
        series = {k: data[k] for k in data.files}
    np.savez(b / "series.npz", **select_snapshots(series, slice(None, None, 2)))
    return a, b


cli = partial(run_module, "compare", "movie")


def gif_frames(path: Path) -> list[np.ndarray]:
    """Every frame of a GIF as an RGB array (H, W, 3)."""
    image = Image.open(path)
    frames = []
    for k in range(image.n_frames):
        image.seek(k)
        frames.append(np.asarray(image.convert("RGB")))
    return frames


def red_pixels(frame: np.ndarray) -> int:
    """Pixels tinted by the trails' colour (tab:red, RGB 214, 39, 40; thin lines are antialiased towards the
    background): red exceeds green and blue by 50. Everything else drawn is grey, black or white (r = g = b)."""
    r, g, b = (frame[..., c].astype(int) for c in range(3))
    return int(np.sum((r > g + 50) & (r > b + 50)))


def test_gif_frames_and_size(runs, tmp_path):
    a, _ = runs
    out = tmp_path / "a.gif"
    result = cli(a, "--out", out, "--every", "4", "--dpi", DPI)
    assert result.returncode == 0, result.stderr
    frames = gif_frames(out)
    assert len(frames) == 11  # snapshots 0, 4, ..., 40 of 41
    panels = [movie.Panel.load(a)]
    width, height = (int(x * DPI) for x in movie.figure_inches(panels, movie.frame_indices(panels, 4)))
    assert frames[0].shape == (height, width, 3) and width == movie.PANEL_INCHES * DPI
    assert not any(np.array_equal(frames[0], f) for f in frames[1:])  # every frame shows its own snapshot
    assert red_pixels(frames[-1]) == 0  # no trails asked for
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_side_by_side_common_snapshots_and_trails(runs, tmp_path):
    a, b = runs
    out = tmp_path / "ab.gif"
    result = cli(a, "--b", b, "--out", out, "--trails", "3", "--dpi", DPI)
    assert result.returncode == 0, result.stderr
    frames = gif_frames(out)
    assert len(frames) == 21  # the 21 snapshot steps both runs have
    assert frames[0].shape[1] == 2 * movie.PANEL_INCHES * DPI


def synthetic_panel(steps, pos, walls=None) -> movie.Panel:
    """A Panel of one unit disc at positions pos (S, 1, 2) cm at the given steps, in a 10 cm box."""
    steps = np.asarray(steps)
    walls = np.tile([[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]], (len(steps), 1, 1)) if walls is None else walls
    return movie.Panel("p", {"walls": {}}, steps, steps * 1e-3, np.asarray(pos, float), np.ones(1), walls, 10.0,
                       walls[0])


@pytest.mark.parametrize("trails", [0, 2])
def test_trails_drawn_only_when_asked(tmp_path, trails, monkeypatch):
    """A disc crossing the box: its path shows in the trails' colour with --trails, not without."""
    monkeypatch.setattr(movie.Panel, "caption", lambda self, k: "")  # the synthetic scene has no walls' motion
    pos = [[[2.0 + 2.0 * k, 5.0]] for k in range(4)]
    out = tmp_path / "m.gif"
    assert movie.write_movie([synthetic_panel([0, 1, 2, 3], pos)], out, trails=trails, dpi=DPI) == 4
    frames = gif_frames(out)
    assert (red_pixels(frames[-1]) > 0) == (trails > 0) and red_pixels(frames[0]) == 0
    # The disc is drawn where its snapshot puts it: the middle of its fill moves by the 2 cm of each frame in
    # pixels, from the figure's own data-to-pixel transform (about 25 px); 1 px of slack covers the rounding
    # of the run's ends to whole pixels, and a disc left in place (0 px) fails.
    # Measured along the pixel row 0.5 cm above the path (off the trail; only the disc is grey there).
    drawing = movie.Drawing([synthetic_panel([0, 1, 2, 3], pos)], [[0, 1, 2, 3]], trails)
    drawing.fig.set_dpi(DPI)
    drawing.fig.canvas.draw()
    (x0, y), (x1, _) = drawing.axes[0].transData.transform([[2.0, 5.5], [4.0, 5.5]])
    drawing.close()
    row = frames[0].shape[0] - int(round(y))
    centre = [disc_column(f[row]) for f in frames]
    np.testing.assert_allclose(np.diff(centre), x1 - x0, atol=1.0)


def disc_column(row: np.ndarray) -> float:
    """Middle column (px) of the longest run of the disc fill colour (grey 0.75, RGB 191; ±20 for the GIF
    palette) in one pixel row (W, 3); shorter runs are antialiased edges of walls and text."""
    grey = np.all(np.abs(row.astype(int) - 191) < 20, axis=-1).astype(int)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], grey, [0]])))
    starts, ends = edges[::2], edges[1::2]
    longest = np.argmax(ends - starts)
    return 0.5 * (starts[longest] + ends[longest] - 1)


def test_frame_indices_and_trails():
    """Frames at the common steps, every K-th; trails are each disc's last K+1 positions in frame order."""
    def panel(steps):
        return synthetic_panel(steps, np.zeros((len(steps), 1, 2)))
    a, b = panel([0, 100, 200, 300, 400]), panel([0, 200, 400, 600])
    assert movie.frame_indices([a, b], 1) == [[0, 2, 4], [0, 1, 2]]
    assert movie.frame_indices([a], 2) == [[0, 2, 4]]
    with pytest.raises(movie.BadInput, match="share no snapshot"):
        movie.frame_indices([a, panel([50])], 1)
    pos = np.arange(5 * 2 * 2, dtype=float).reshape(5, 2, 2)  # 5 snapshots, 2 discs
    segments = movie.trail_segments(pos, [0, 2, 4], 2, 1)
    np.testing.assert_array_equal(segments, np.transpose(pos[[2, 4]], (1, 0, 2)))
    assert movie.trail_segments(pos, [0, 2, 4], 0, 3).shape == (2, 1, 2)


def vibrated_box_panel(seed: int = 1) -> movie.Panel:
    """One snapshot of the 800 discs of the vibrated scenes in their 10 cm box (radii as the presets draw them,
    0.05–0.15 cm, the smallest one 0.05 cm)."""
    rng = np.random.default_rng(seed)
    radius = np.clip(rng.normal(0.1, 0.02, 800), 0.05, 0.15)
    radius[0] = 0.05
    pos = np.column_stack((rng.uniform(0.2, 9.8, 800), rng.uniform(0.2, 6.5, 800)))[None]
    walls = np.array([[[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]]])
    return movie.Panel("p", {"walls": {}}, np.array([0]), np.array([0.0]), pos, radius, walls, 7.0, walls[0])


def smallest_disc_pixels(drawing: movie.Drawing, dpi: int, radius: np.ndarray) -> float:
    """The smallest disc's diameter in pixels at ``dpi``, from the laid-out axis' own data-to-pixel transform."""
    drawing.fig.set_dpi(dpi)
    drawing.fig.canvas.draw()
    (x0, _), (x1, _) = drawing.axes[0].transData.transform([[0.0, 0.0], [2.0 * radius.min(), 0.0]])
    return x1 - x0


def test_the_default_resolution_tells_800_discs_apart(tmp_path, monkeypatch):
    """Without --dpi the 10 cm box's smallest disc is at least MIN_DISC_PIXELS (4) across, and the rule picks no
    more than that needs (at one dpi fewer it would be under 4 px); the former 60 dpi drew it 2 px wide. A small
    box keeps the legibility floor. The GIF is written at that resolution; an explicit --dpi is kept."""
    monkeypatch.setattr(movie.Panel, "caption", lambda self, k: "")
    panel = vibrated_box_panel()
    drawing = movie.Drawing([panel], [[0]], 0)
    dpi = movie.movie_dpi(drawing.axes, [panel.radius])
    assert smallest_disc_pixels(drawing, dpi, panel.radius) >= movie.MIN_DISC_PIXELS
    assert smallest_disc_pixels(drawing, dpi - 1, panel.radius) < movie.MIN_DISC_PIXELS and dpi > movie.MOVIE_DPI
    assert smallest_disc_pixels(drawing, 60, panel.radius) < 2.5
    drawing.close()
    small = movie.Panel("p", {"walls": {}}, panel.steps, panel.times, panel.pos * 0.3, panel.radius,
                        panel.walls * 0.3, 2.1, panel.walls_start * 0.3)
    small_drawing = movie.Drawing([small], [[0]], 0)
    assert movie.movie_dpi(small_drawing.axes, [small.radius]) == movie.MOVIE_DPI
    small_drawing.close()
    out = tmp_path / "box.gif"
    movie.write_movie([panel], out)
    assert gif_frames(out)[0].shape[1] == round(movie.PANEL_INCHES * dpi)
    movie.write_movie([panel], out, dpi=DPI)
    assert gif_frames(out)[0].shape[1] == movie.PANEL_INCHES * DPI


def test_captions_phase_and_travel():
    walls = {"left": {"motion": "fixed"}, "right": {"motion": "fixed"}, "bottom": {"motion": "fixed"}}
    vibrated = {"walls": {**walls, "bottom": {"motion": "sine", "frequency": 20.0}}}
    sheared = {"walls": {**walls, "left": {"motion": "velocity", "velocity": [0.0, -0.2]}}}
    wall_track = np.zeros((2, 3, 2))
    wall_track[1, 0] = [0.0, -0.03]  # the left wall moved 0.03 cm down
    panel = movie.Panel("p", vibrated, np.array([0, 2250]), np.array([0.0, 0.1125]), np.zeros((2, 1, 2)),
                        np.ones(1), wall_track, 1.0, np.zeros((3, 2)))
    assert panel.caption(1) == "t = 0.1125 s, φ = 0.25"
    panel.scene = sheared
    assert panel.caption(1) == "t = 0.1125 s, wall travel 0.030 cm"
    panel.scene = {"walls": walls}
    assert panel.caption(1) == "t = 0.1125 s"


def test_mp4_frames(runs, tmp_path):
    if shutil.which("ffprobe") is None:
        pytest.skip("ffmpeg is not installed")
    out = tmp_path / "a.mp4"
    assert cli(runs[0], "--out", out, "--every", "5", "--dpi", DPI).returncode == 0
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                            "stream=nb_read_frames,codec_name", "-of", "json", str(out)],
                           capture_output=True, text=True, check=True)
    stream = json.loads(probe.stdout)["streams"][0]
    assert stream["codec_name"] == "h264" and int(stream["nb_read_frames"]) == 9  # snapshots 0, 5, ..., 40


def test_interrupted_movie_leaves_nothing(runs, tmp_path, monkeypatch):
    """A movie stopped at its third frame leaves no partial file and an existing FILE untouched."""
    out = tmp_path / "a.gif"
    out.write_bytes(b"GIF89a an older movie")
    draw = movie.Drawing.draw

    def stop_at_third(self, f):
        if f == 2:
            raise KeyboardInterrupt
        draw(self, f)

    monkeypatch.setattr(movie.Drawing, "draw", stop_at_third)
    args = argparse.Namespace(run=str(runs[0]), out=out, b=None, trails=0, every=1, fps=10.0, dpi=DPI, force=True)
    assert movie.main(args) == movie.EXIT_INTERRUPTED
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # main installed its handler in this process
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"] and out.read_bytes() == b"GIF89a an older movie"


def test_sigterm_mid_movie_leaves_nothing(runs, tmp_path):
    """SIGTERM while ffmpeg encodes (its partial file exists, frames still to come): exit 130, no file."""
    if shutil.which("ffmpeg") is None:
        pytest.skip("ffmpeg is not installed")
    out = tmp_path / "a.mp4"
    proc = subprocess.Popen(python_m("compare", "movie", runs[0], "--out", out, "--trails", "5"),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while proc.poll() is None and not list(tmp_path.glob(".a.partial-*")):
            time.sleep(0.01)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == movie.EXIT_INTERRUPTED and "interrupted" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("case, message", [
    ("suffix", "must end in .mp4 or .gif"),
    ("missing", "no readable meta.json"),
    ("no-directory", "does not exist"),
    ("every", "--every"),
])
def test_bad_input(runs, tmp_path, case, message):
    run, out, extra = runs[0], tmp_path / "m.gif", []
    if case == "suffix":
        out = tmp_path / "m.avi"
    elif case == "missing":
        run = tmp_path / "no-such-run"
    elif case == "no-directory":
        out = tmp_path / "no-such-dir" / "m.gif"
    elif case == "every":
        extra = ["--every", "0"]
    result = cli(run, "--out", out, *extra)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: ") and message in result.stderr
    assert list(tmp_path.iterdir()) == []
