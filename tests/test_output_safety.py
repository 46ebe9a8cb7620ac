"""Nothing deleted that the tool did not write, and one writer per output (reference/ownership.py).

* ``--force`` replaces only the tool's own output: an earlier export (every entry listed in its manifest), a
  packing file, an MP4/GIF; never the working directory, ``$HOME``, ``/``, a folder holding an input, or a
  folder or file of the user's. An empty ``--out`` is bad input in every command that writes.
* The writer lock: a second writer of an output is refused at once, naming the holder; a lock whose process
  was killed (SIGKILL) does not block the next writer; the lock file and the directories made for it go when
  the lock is released. Two ``reference run --out D`` started together: one run, one refusal.

Commands run as subprocesses in a fresh working directory; "nothing lost" compares the files (names and
bytes) before and after.
"""
from __future__ import annotations

import signal
import subprocess
from functools import partial
from pathlib import Path

import pytest

from reference import ownership
from tests.support.cli import PYTHON, ROOT, environment, run_module

SMALL = ["--set", "box.n=30", "--set", "box.width=1.5", "--set", "run.sample_every=20",
         "--set", "run.snapshot_every=100", "--set", "observables.transient_steps=0"]


command = partial(run_module, timeout=180)


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (relative name → bytes) and every directory (name → b'<dir>')."""
    return {str(p.relative_to(root)): (b"<dir>" if p.is_dir() else p.read_bytes()) for p in root.rglob("*")}


def refused(result: subprocess.CompletedProcess, word: str) -> bool:
    """Exit 2 with one ``error:`` line that contains ``word``, and no traceback."""
    lines = result.stderr.strip().splitlines()
    return (result.returncode == 2 and len(lines) == 1 and lines[0].startswith("error:") and word in lines[0]
            and "Traceback" not in result.stderr)


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A complete reference run of 30 discs, 200 steps."""
    d = tmp_path_factory.mktemp("safety")
    done = command("reference", "run", "asym-shear", *SMALL, "--steps", 200, "--out", d / "run", "--quiet", cwd=d)
    assert done.returncode == 0, done.stderr
    return d / "run"


def user_files(directory: Path) -> None:
    """Files and a folder of a user's own in ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "thesis.tex").write_text("months of work")
    (directory / "data").mkdir()
    (directory / "data" / "measurements.csv").write_text("1,2,3\n")


# -- --force and empty outputs ------------------------------------------------------------------------------
@pytest.mark.parametrize("out", [".", "", "HOME", "RUNPARENT"])
def test_export_force_never_deletes_a_protected_place(run, tmp_path, out):
    """`export RUN --out . --force` deleted the whole working directory; `--out ''` meant it too."""
    cwd, home = tmp_path / "work", tmp_path / "home"
    user_files(cwd)
    user_files(home)
    target = {"HOME": home, "RUNPARENT": run.parent}.get(out, out)
    before = {p: snapshot(p) for p in (cwd, home, run.parent)}
    caches = {k: str(tmp_path / "caches") for k in ("MPLCONFIGDIR", "XDG_CACHE_HOME", "XDG_CONFIG_HOME")}
    result = command("compare", "export", run, "--out", target, "--force", cwd=cwd, env={"HOME": str(home), **caches})
    assert refused(result, "") and ("--out" in result.stderr), result.stderr
    assert {p: snapshot(p) for p in (cwd, home, run.parent)} == before


def test_export_force_replaces_only_an_earlier_export(run, tmp_path):
    out = tmp_path / "vtk"
    user_files(out)
    before = snapshot(tmp_path)
    assert refused(command("compare", "export", run, "--out", out, "--force", cwd=tmp_path), "did not write")
    assert snapshot(tmp_path) == before
    (out / "thesis.tex").unlink()
    (out / "data" / "measurements.csv").unlink()
    (out / "data").rmdir()
    assert command("compare", "export", run, "--out", out, cwd=tmp_path).returncode == 0
    first = snapshot(out)
    assert command("compare", "export", run, "--out", out, "--force", cwd=tmp_path).returncode == 0
    assert snapshot(out).keys() == first.keys() and ownership.MANIFEST in first


def test_pack_force_replaces_a_packing_but_no_other_file(tmp_path):
    (tmp_path / "notes.npz").write_bytes(b"not a packing: a user's file with the same suffix")
    before = snapshot(tmp_path)
    assert refused(command("reference", "pack", "asym-shear", *SMALL, "--out", "notes.npz", "--force",
                           cwd=tmp_path), "not a file this command wrote")
    assert snapshot(tmp_path) == before
    assert command("reference", "pack", "asym-shear", *SMALL, "--out", "p.npz", cwd=tmp_path).returncode == 0
    again = command("reference", "pack", "asym-shear", *SMALL, "--seed", 2, "--out", "p.npz", "--force",
                    cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert sorted(snapshot(tmp_path)) == ["notes.npz", "p.npz"]


def test_movie_force_replaces_a_movie_but_no_other_file(run, tmp_path):
    (tmp_path / "talk.gif").write_bytes(b"GIF89a" + bytes(40))  # an older movie
    (tmp_path / "poster.gif").write_text("a user's text file with a movie's suffix")
    before = snapshot(tmp_path)
    assert refused(command("compare", "movie", run, "--out", "talk.gif", "--dpi", 20, cwd=tmp_path), "--force")
    assert refused(command("compare", "movie", run, "--out", "poster.gif", "--dpi", 20, "--force", cwd=tmp_path),
                   "not a file this command wrote")
    assert snapshot(tmp_path) == before
    done = command("compare", "movie", run, "--out", "talk.gif", "--dpi", 20, "--force", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "talk.gif").stat().st_size > 1000 and sorted(snapshot(tmp_path)) == ["poster.gif", "talk.gif"]


EMPTY_OUT = [
    ("reference", "run", "asym-shear", "--out", ""),
    ("reference", "run", "--resume", ""),
    ("reference", "pack", "asym-shear", "--out", ""),
    ("yade_scenes", "run", "asym-shear", "--out", ""),
    ("yade_scenes", "script", "asym-shear", "--out", ""),
    ("yade_scenes", "batch-table", "sweep-mu-pw", "--out", ""),
    ("compare", "export", "RUN", "--out", ""),
    ("compare", "movie", "RUN", "--out", ""),
    ("compare", "xval", "asym-shear", "--out", ""),
    ("compare", "xval-all", "--out", ""),
    ("compare", "xval-all", "--out", "x", "--report-dir", ""),
    ("compare", "reproduce", "--out", ""),
    ("compare", "sweep", "sweep-mu-pw", "--engine", "reference", "--out", ""),
    ("compare", "bench", "--out", ""),
    ("compare", "demo", "--out", ""),
]


@pytest.mark.parametrize("argv", EMPTY_OUT, ids=[" ".join(a[:2]) + " " + a[-2] for a in EMPTY_OUT])
def test_an_empty_output_path_is_bad_input(run, tmp_path, argv):
    user_files(tmp_path)
    before = snapshot(tmp_path)
    result = command(*[str(run) if a == "RUN" else a for a in argv], cwd=tmp_path)
    assert refused(result, "empty path"), result.stderr
    assert snapshot(tmp_path) == before


def test_protected_places_are_named():
    assert ownership.protected_reason(Path("/")) == "it is the root directory"
    assert "working directory" in ownership.protected_reason(Path.cwd())
    assert "working directory" in ownership.protected_reason(Path.cwd().parent)
    assert "home" in ownership.protected_reason(Path.home())
    assert "input" in ownership.protected_reason(ROOT / "tests", inputs=[ROOT / "tests" / "conftest.py"])
    assert ownership.protected_reason(ROOT / "tests" / "no-such-folder") is None


def test_remove_output_leaves_what_appeared_after_the_check(tmp_path):
    """A file written into an export between the check and the removal survives it."""
    out = tmp_path / "vtk"
    out.mkdir()
    (out / "a.vtm").write_text("a")
    ownership.write_manifest(out, "test")
    ownership.check_replaceable(out, "--out")
    (out / "late.txt").write_text("the user's")
    with pytest.raises(OSError):
        ownership.remove_output(out)
    assert sorted(p.name for p in out.iterdir()) == ["late.txt"]


# -- the writer lock ------------------------------------------------------------------------------------------
HOLD = """
import sys, time
from pathlib import Path
from reference.ownership import writer_lock
with writer_lock(Path(sys.argv[1])):
    print("held", flush=True)
    time.sleep(60)
"""


def holder(path: Path) -> subprocess.Popen:
    """A process that holds the writer lock of ``path`` (for up to a minute), once it has printed 'held'."""
    proc = subprocess.Popen([PYTHON, "-c", HOLD, str(path)], stdout=subprocess.PIPE, text=True,
                            env=environment())
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_writer_is_refused_naming_the_first(tmp_path):
    out = tmp_path / "made" / "for" / "run"
    proc = holder(out)
    try:
        with pytest.raises(ownership.OutputBusy, match=f"process {proc.pid} on"):
            with ownership.writer_lock(out):
                pass
    finally:
        proc.terminate()
        proc.wait()


def test_a_killed_writer_does_not_block_the_next(tmp_path):
    out = tmp_path / "run"
    proc = holder(out)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ownership.lock_path(out).exists()  # it died holding the lock: the file stays, the flock went with it
    with ownership.writer_lock(out) as lock:
        assert lock == ownership.lock_path(out)
    assert list(tmp_path.iterdir()) == []


def test_the_lock_leaves_nothing_behind(tmp_path):
    out = tmp_path / "a" / "b" / "run"
    with ownership.writer_lock(out):
        assert ownership.lock_path(out).exists()
    assert list(tmp_path.iterdir()) == []  # the lock file and the directories made for it are gone
    with pytest.raises(RuntimeError):
        with ownership.writer_lock(out):
            raise RuntimeError("the body failed")
    assert list(tmp_path.iterdir()) == []


def test_two_runs_into_one_directory_give_one_run_and_one_refusal(tmp_path):
    """Started together (before, both exited 0 and one run was lost): one completes, the other is refused
    (busy, or the directory already holds a run), and the run left is complete and whole."""
    argv = [PYTHON, "-m", "reference", "run", "asym-shear", *SMALL, "--steps", "3000", "--out", "D", "--quiet"]
    env = environment()
    procs = [subprocess.Popen(argv, cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = sorted((p.wait(timeout=300), p.stderr.read()) for p in procs)
    assert [rc for rc, _ in results] == [0, 2], results
    assert "being written by" in results[1][1] or "already holds a run" in results[1][1]
    done = command("compare", "summary", "D", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]


def test_a_busy_export_is_refused(run, tmp_path):
    out = tmp_path / "vtk"
    proc = holder(out)
    try:
        result = command("compare", "export", run, "--out", out, cwd=tmp_path)
        assert refused(result, "being written by"), result.stderr
    finally:
        proc.terminate()
        proc.wait()
    assert not out.exists()


@pytest.mark.parametrize("argv, suffix", [
    (("yade_scenes", "script", "asym-shear", "--set", "box.n=5", "--set", "box.width=1.0"), ".py"),
    (("yade_scenes", "batch-table", "sweep-mu-pw"), ".table"),
], ids=["script", "batch-table"])
def test_script_and_table_replace_only_their_own_files(tmp_path, argv, suffix):
    """Both wrote over any existing file: a user's own analysis.py was lost to a script of the same name."""
    mine, out = tmp_path / f"mine{suffix}", tmp_path / f"made{suffix}"
    mine.write_text("print('a user's own file')\n")
    assert command(*argv, "--out", out, cwd=tmp_path).returncode == 0
    made = out.read_bytes()
    before = snapshot(tmp_path)
    assert refused(command(*argv, "--out", out, cwd=tmp_path), "--force")
    assert refused(command(*argv, "--out", mine, "--force", cwd=tmp_path), "not a file this command wrote")
    assert snapshot(tmp_path) == before
    again = command(*argv, "--out", out, "--force", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert out.read_bytes().replace(b" --force", b"") == made  # the same output (its header names the command)
