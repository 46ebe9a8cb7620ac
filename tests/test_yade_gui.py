"""``yade scene.py OUT`` opens YADE's 3-D view and draws the discs: the real launcher, its Qt GUI, under Xvfb.

The launcher is started as a user starts it: ``yade scene.py OUT`` on a terminal (a pty here: IPython's prompt
then runs Qt's event loop), without ``-n``/``-x``, so the script's GUI branch calls ``yade.qt.View()`` and runs
the steps in the background. Everything runs inside private user, network, mount and PID namespaces
(``unshare -rnmpf --kill-child``):

* network: the launcher's TCP prompt and unauthenticated XMLRPC server bind 0.0.0.0 (ports 9000 and 21000) in a
  namespace whose only interface is a loopback left down, and Xvfb listens on its abstract socket only
  (``-nolisten tcp -nolisten unix``), which is private to that namespace: nothing can be reached from outside and
  no display number can clash with another X server;
* processes: the test SIGKILLs the process group it started (a new session) at the end or at its deadline, and
  ``--kill-child`` takes the namespace's first process with ``unshare``, whereupon the kernel ends every process
  left in the PID namespace; the test then checks that none of the group is left;
* files: inside the mount namespace, tmp_path/tmp is mounted over /tmp (it catches the /tmp/yade-XXXXXX that
  YADE makes at every start and never removes, HOME, XDG_RUNTIME_DIR, TMPDIR) and tmp_path/xkb over /var/lib/xkb
  (Xvfb's compiled keymap); the screenshot is Xvfb's own framebuffer, an XWD file in tmp_path (``-fbdir``: no
  xwd needed); no lock file (``-nolock``).

The check: the screenshot holds round blobs, one per disc. The foreground is every pixel unlike the view's
background colour (the commonest colour of the windows); a 5x5 erosion removes the walls' grid lines, the axes
and the text (1-2 px wide), and a connected blob counts as a disc when it is about as wide as high and fills
about pi/4 of its bounding box (measured 0.73-0.76: the spheres are polygons; a rectangle fills 1). The discs of
the scene (20, radius 0.07-0.12 cm in a 1.2 cm box; 26-70 px across after the erosion in the 550 px view) hardly
overlap, and the erosion cuts their contacts, so each is one blob (20 of 20 found in every run so far); at least
half of them must be found. The same
check on a view that shows the walls but no discs, and on the same script with ``qt.View()`` taken out (only the
Controller window, with its rectangular buttons), finds none: those two variants must give False.
"""
import ctypes
import os
import pty
import re
import shutil
import signal
import struct
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from reference.outputs import read_meta
from tests.support.cli import PYTHON, run_module
from tests.support.yade import needs_yade, py_dir

pytestmark = [pytest.mark.yade, pytest.mark.slow]

SCENE = "vibrated-bottom"
N_DISCS = 20
SETS = [f"box.n={N_DISCS}", "box.width=1.2", "run.steps=300", "run.sample_every=5", "run.snapshot_every=50",
        "observables.transient_steps=0"]
SCREEN = (1024, 768)
DEADLINE_S = 150        # the whole launch: Xvfb, the launcher, the scene, the view, the 300 steps (about 20 s)
GRACE_S = 8.0           # after the prompt, how long a view is watched (measured: the discs show within 1.5 s)
X_FILES = (Path("/tmp/.X1-lock"), Path("/tmp/.X11-unix/X1"))
NAMESPACES = ["unshare", "--user", "--map-root-user", "--net", "--mount", "--pid", "--fork", "--kill-child"]

# Inside the namespaces, in the work directory (relative paths only from here on: /tmp is covered next): /tmp
# becomes work/tmp (YADE's /tmp/yade-XXXXXX, which it never removes, HOME, Qt's runtime directory), Xvfb's keymap
# directory work/xkb; Xvfb on display :1 (private to this network namespace), then the launcher.
INNER = r"""
fail() { echo "$1" >&2; exit 97; }
mount --bind tmp /tmp || fail "cannot mount over /tmp"
if [ -d /var/lib/xkb ]; then mount --bind xkb /var/lib/xkb || fail "cannot mount over /var/lib/xkb"; fi
mkdir -m 700 /tmp/home /tmp/run || fail "cannot write /tmp"
export HOME=/tmp/home XDG_RUNTIME_DIR=/tmp/run TMPDIR=/tmp
Xvfb :1 -screen 0 WxHx24 -fbdir fb -nolisten tcp -nolisten unix -nolock -displayfd 4 4>display >xvfb.log 2>&1 &
i=0
while [ ! -s display ]; do
    i=$((i + 1)); if [ $i -gt 300 ]; then fail "Xvfb did not start"; fi; sleep 0.1
done
DISPLAY=:$(cat display) "$@"
""".replace("WxH", f"{SCREEN[0]}x{SCREEN[1]}")


def missing_piece() -> str | None:
    """Why the GUI cannot be checked here, or None."""
    if py_dir() is None:
        return "YADE is not installed"
    if shutil.which("yade") is None:
        return "the yade launcher is not on PATH"
    if shutil.which("Xvfb") is None:
        return "Xvfb is not installed (Debian package xvfb; 'make setup' installs it)"
    if not list(Path(py_dir(), "yade", "qt").glob("_GLViewer*.so")):    # built with QT5 (not imported here:
        return "YADE's Qt GUI is not available (no yade/qt/_GLViewer)"  # YADE leaves a /tmp/yade-* per import)
    gui = subprocess.run([PYTHON, "-c", "import PyQt5.QtWidgets, Xlib.display"], capture_output=True, text=True,
                         timeout=120)
    if gui.returncode != 0:
        return f"YADE's Qt GUI is not available (PyQt5, python3-xlib): {gui.stderr.strip()[-200:]}"
    if shutil.which("unshare") is None:
        return "unshare (util-linux) is not installed"
    ns = subprocess.run(NAMESPACES + ["true"], capture_output=True, text=True, timeout=30)
    if ns.returncode != 0:
        return f"private user/network/mount/PID namespaces are refused here ({ns.stderr.strip()[-200:]})"
    return None


# ------------------------------------------------------------------------------------------------- the screen
def read_xwd(path: Path) -> np.ndarray:
    """Xvfb's framebuffer file (XWD, 24-bit TrueColor, 32 bits a pixel) as an (h, w, 3) uint8 array."""
    data = path.read_bytes()
    (header, _, _, depth, width, height, _, byte_order, _, _, _, bpp, stride, _, rmask, gmask, bmask,
     _, _, ncolors) = struct.unpack(">20I", data[:80])
    assert (depth, bpp, rmask, gmask, bmask) == (24, 32, 0xFF0000, 0xFF00, 0xFF), "unexpected XWD format"
    px = np.frombuffer(data, dtype="<u4" if byte_order == 0 else ">u4", count=height * stride // 4,
                       offset=header + 12 * ncolors).reshape(height, stride // 4)[:, :width]
    return np.stack([(px >> 16) & 255, (px >> 8) & 255, px & 255], axis=-1).astype(np.uint8)


def disc_blobs(rgb: np.ndarray) -> int:
    """How many round blobs (drawn discs) the screenshot holds; see the module docstring."""
    from scipy import ndimage
    packed = (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2]
    window = packed != packed[-1, -1]           # not the root window, which lies beyond every window (at 0, 0)
    if not window.any():
        return 0
    colours, counts = np.unique(packed[window], return_counts=True)
    c = int(colours[np.argmax(counts)])
    background = np.array([c >> 16, (c >> 8) & 255, c & 255])
    foreground = (np.abs(rgb.astype(int) - background).max(axis=-1) > 24) & window
    solid = ndimage.binary_erosion(foreground, structure=np.ones((5, 5), bool))
    labels, n = ndimage.label(solid)
    found = 0
    for k, box in enumerate(ndimage.find_objects(labels), start=1):
        h, w = box[0].stop - box[0].start, box[1].stop - box[1].start
        fill = (labels[box] == k).sum() / (w * h)
        if min(w, h) >= 10 and abs(w - h) <= max(2, 0.1 * max(w, h)) and 0.65 <= fill <= 0.86:
            found += 1
    return found


def discs_drawn(rgb: np.ndarray) -> bool:
    """At least half the scene's discs show as round blobs."""
    return disc_blobs(rgb) >= N_DISCS // 2


def save_png(rgb: np.ndarray, path: Path) -> None:
    """For a person reading a failure (Pillow where present)."""
    try:
        from PIL import Image
    except ImportError:
        return
    Image.fromarray(rgb).save(path)


# ------------------------------------------------------------------------------------------------ the launch
def die_with_parent() -> None:
    """In the child before exec: SIGKILL when the test process dies (PR_SET_PDEATHSIG), so that even a killed
    pytest leaves nothing running (``--kill-child`` then takes the namespace)."""
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)


def host_listening_ports() -> set[int]:
    """TCP ports listening in this (the host's) network namespace."""
    ports = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[3] == "0A":                       # LISTEN
                ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


class Launch:
    """``yade SCRIPT OUT`` (both in ``work``) under Xvfb in the namespaces, in ``work``, on a pty whose output is
    kept in ``log``."""

    def __init__(self, script: Path, out: Path, work: Path):
        self.work = work
        for d in ("fb", "xkb", "tmp"):
            (work / d).mkdir(mode=0o700)
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "PYTHONPATH", "WAYLAND_DISPLAY")}
        env.update(TERM="xterm", PYTHONDONTWRITEBYTECODE="1", OMP_NUM_THREADS="1")
        master, slave = pty.openpty()
        self.master = master
        self.log = bytearray()
        try:
            self.proc = subprocess.Popen(NAMESPACES + ["sh", "-c", INNER, "sh", "yade", str(script.relative_to(work)),
                                                       str(out.relative_to(work))],
                                         stdin=slave, stdout=slave, stderr=slave, cwd=work, env=env,
                                         start_new_session=True, preexec_fn=die_with_parent)
        finally:
            os.close(slave)
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except OSError:
                return
            if not chunk:
                return
            self.log += chunk

    def text(self) -> str:
        return re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", bytes(self.log).decode(errors="replace"))

    def prompted(self) -> bool:
        """The launcher's IPython prompt is up: the script has returned, the GUI's event loop runs."""
        return re.search(r"(In|Yade) \[\d+\]:", self.text()) is not None

    def launcher_ports(self) -> set[int]:
        """The ports the launcher says it listens on (its TCP prompt and XMLRPC server)."""
        found = re.findall(r"(?:TCP python prompt on |XMLRPC info provider on http://)[^\s:]*:(\d+)", self.text())
        return {int(p) for p in found}

    def screenshot(self) -> np.ndarray | None:
        path = self.work / "fb" / "Xvfb_screen0"
        return read_xwd(path) if path.exists() else None

    def stop(self) -> None:
        """SIGKILL the whole process group; wait until nothing of it is left."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=30)
        end = time.monotonic() + 20
        while time.monotonic() < end:
            try:
                os.killpg(self.proc.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            raise AssertionError("processes of the launch are still running")
        os.close(self.master)
        self.reader.join(timeout=10)


def watch(script: Path, out: Path, work: Path, stop_when_drawn: bool) -> dict:
    """Launch, take a screenshot every 0.5 s until the discs show (``stop_when_drawn``) or GRACE_S after the
    prompt, and end everything. Returns the largest blob count, its screenshot, the log, timings."""
    started = time.monotonic()
    ports_before = host_listening_ports()
    launch = Launch(script, out, work)
    best, best_shot, prompt_at, drawn_at, exited, exposed = -1, None, None, None, None, None
    try:
        while time.monotonic() - started < DEADLINE_S:
            time.sleep(0.5)
            exited = launch.proc.poll()
            if prompt_at is None and launch.prompted():
                prompt_at = time.monotonic() - started
                # the launcher listens now (inside): none of its ports may listen here, outside
                exposed = launch.launcher_ports(), (host_listening_ports() - ports_before) & launch.launcher_ports()
            shot = launch.screenshot()
            if shot is not None:
                blobs = disc_blobs(shot)
                if blobs >= best:     # the latest of equals: a view drawn late
                    best, best_shot = blobs, shot
                if drawn_at is None and discs_drawn(shot):
                    drawn_at = time.monotonic() - started
            if exited is not None:
                break
            if stop_when_drawn and drawn_at is not None:
                # the run goes on in the background: let it write its run directory, then stop
                if out.joinpath("meta.json").exists() and read_meta(out).get("status") == "complete":
                    break
            elif prompt_at is not None and time.monotonic() - started > prompt_at + GRACE_S:
                break
    finally:
        launch.stop()
    if best_shot is not None:
        save_png(best_shot, work / "screenshot.png")
    return dict(blobs=best, shot=best_shot, log=launch.text(), prompt_at=prompt_at, drawn_at=drawn_at,
                exited=exited, exposed=exposed, seconds=time.monotonic() - started)


# -------------------------------------------------------------------------------------------------- the tests
def make_script(tmp_path: Path, variant: str) -> Path:
    """The generated script (``as-written``), or one of the two that must not pass: ``no-discs`` (the materials
    and walls, then ``qt.View()``: the view opens on an empty box) and ``no-view`` (the script with its
    ``qt.View()`` taken out: the Controller window only)."""
    script = tmp_path / "scene.py"
    sets = [word for s in SETS for word in ("--set", s)]
    r = run_module("yade_scenes", "script", SCENE, "--seed", "3", *sets, "--out", script, timeout=300)
    assert r.returncode == 0, r.stderr
    text = script.read_text()
    if variant == "no-discs":
        head, sep, _ = text.partition("\nDISCS = [")
        assert sep and "utils.wall(" in head
        text = head + "\nfrom yade import qt\nqt.View()\n"
    elif variant == "no-view":
        assert text.count("qt.View()") == 1
        text = text.replace("qt.View()", "pass  # qt.View() taken out")
    script.write_text(text)
    return script


@pytest.fixture(scope="module")
def gui_here():
    why = missing_piece()
    if why is not None:
        pytest.skip(why)


@needs_yade
@pytest.mark.parametrize("variant, expected", [("as-written", True), ("no-discs", False), ("no-view", False)])
def test_yade_launcher_draws_the_discs(gui_here, tmp_path, variant, expected):
    x_files_before = [p for p in X_FILES if p.exists()]
    script = make_script(tmp_path, variant)
    out = tmp_path / "out"
    seen = watch(script, out, tmp_path, stop_when_drawn=expected)
    report = (f"{variant}: {seen['blobs']} round blobs at best, prompt after {seen['prompt_at']} s, discs drawn "
              f"after {seen['drawn_at']} s, {seen['seconds']:.1f} s in all, launcher exit {seen['exited']}; "
              f"screenshot {tmp_path / 'screenshot.png'}\n--- launcher output (tail) ---\n"
              f"{seen['log'][-3000:]}")
    print(report.split("\n---")[0])
    assert seen["exited"] is None, report          # the launcher kept its prompt (and the view) open to the end
    assert seen["prompt_at"] is not None, report
    ports, outside = seen["exposed"]
    assert len(ports) == 2 and outside == set(), report   # the prompt and XMLRPC ports exist, only inside
    assert seen["shot"] is not None, report
    assert discs_drawn(seen["shot"]) == expected, report
    if variant == "as-written":
        meta = read_meta(out)                       # the GUI branch wrote the run directory after the last step
        assert meta["status"] == "complete" and meta["steps"] == 300, meta
    if variant == "no-discs":                       # the view did open: its background fills most of the screen
        rgb = seen["shot"]
        assert (rgb != rgb[-1, -1]).any(axis=-1).mean() > 0.2, report
    # nothing outside tmp_path: no X lock or socket file; what YADE leaves in /tmp went to tmp_path/tmp
    assert [p for p in X_FILES if p.exists() and p not in x_files_before] == []
    assert list((tmp_path / "tmp").glob("yade-*")), "YADE's temporary directory was not caught in tmp_path/tmp"
