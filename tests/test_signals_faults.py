"""Signals and faults in every long command: Ctrl-C and SIGTERM end with one line and exit 130 (a run stays
resumable), a full disk with one line and exit 2 (nothing half-written, no temporary file left), and no child
process outlives a killed command. The parser of ``python3 -m compare`` imports no plotting, study or SciPy
module.

Each command runs as a subprocess in a fresh directory; a signal is sent once the command has shown that it
is working (its first progress line, its staging folder, its grandchild), never after a fixed sleep. A full
disk is a small tmpfs in a private mount namespace (``unshare``; as root), filled by a file.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.support.cli import PYTHON, ROOT, environment
from tests.support.processes import default_sigint

ENV = environment()
SMALL = {"box.n": 30, "box.width": 1.5, "run.sample_every": 20, "run.snapshot_every": 100,
         "observables.transient_steps": 0}
SETS = [word for key, value in SMALL.items() for word in ("--set", f"{key}={value}")]
LONG_SETTLING = ["--set", "packing.ke_per_particle=1e-30"]  # a line every 10 000 settling steps, for minutes
HIDDEN_LEFTOVERS = (".tmp", "export-", ".partial-")


# --------------------------------------------------------------------------------------------------- helpers
def start(args: list[str], cwd: Path, env: dict = ENV) -> subprocess.Popen:
    return subprocess.Popen([PYTHON, "-m", *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)


def signal_on_line(proc: subprocess.Popen, signum: int, marker: str) -> tuple[int, list[str]]:
    """Send ``signum`` once a stderr line containing ``marker`` is read; (exit status, every stderr line)."""
    lines = []
    for line in proc.stderr:
        lines.append(line.rstrip("\n"))
        if marker in line:
            proc.send_signal(signum)
            break
    lines += proc.stderr.read().splitlines()
    return proc.wait(timeout=120), lines


def final_line(lines: list[str]) -> str:
    """The one line a stopped command ends with; no traceback anywhere."""
    assert lines and not any("Traceback" in line for line in lines), "\n".join(lines[-30:])
    return lines[-1]


def leftovers(root: Path) -> list[str]:
    """Hidden temporary files and staging folders under ``root``."""
    return sorted(str(p) for p in root.rglob(".*") if any(mark in p.name for mark in HIDDEN_LEFTOVERS))


def status(run_dir: Path) -> str:
    return json.loads((run_dir / "meta.json").read_text())["status"]


def on_small_disk(script: str, tmp_path: Path, size: str = "2m") -> str:
    """Run ``script`` (sh) with a fresh tmpfs of ``size`` mounted at ``tmp_path/disk``; returns its stdout."""
    if shutil.which("unshare") is None:
        pytest.skip("unshare (util-linux) is not installed")
    disk = tmp_path / "disk"
    disk.mkdir(exist_ok=True)
    result = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size={size} tmpfs {disk} || exit 77\n"
                             + script], cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    if result.returncode == 77 or "unshare failed" in result.stderr:
        pytest.skip(f"no private tmpfs here: {result.stderr.strip()}")
    return result.stdout


def fill(disk: Path) -> str:
    """Shell text that fills the disk completely."""
    return f"dd if=/dev/zero of={disk / 'fill'} bs=64k 2>/dev/null"


def process_table() -> dict[int, tuple[int, str]]:
    """pid → (parent pid, state letter) of every process."""
    table = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2:].split()
        table[int(stat.parent.name)] = (int(fields[1]), fields[0])
    return table


def descendants(pid: int) -> dict[int, str]:
    """pid → command line of every living descendant of ``pid``."""
    table, found, todo = process_table(), {}, [pid]
    while todo:
        parent = todo.pop()
        for child, (ppid, state) in table.items():
            if ppid == parent and state != "Z" and child not in found:
                try:
                    found[child] = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode()
                except OSError:
                    continue
                todo.append(child)
    return found


def alive(pids) -> list[int]:
    """Those of ``pids`` that still run (a zombie has ended)."""
    table = process_table()
    return [p for p in pids if p in table and table[p][1] != "Z"]


@pytest.fixture(scope="module")
def packing(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("packing") / "p.npz"
    made = subprocess.run([PYTHON, "-m", "reference", "pack", "asym-shear", *SETS, "--seed", "2", "--out", str(path)],
                          env=ENV, capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    return path


@pytest.fixture(scope="module")
def snapshot_run(tmp_path_factory, packing) -> Path:
    """A complete reference run with 1001 snapshots (an export of it takes seconds)."""
    out = tmp_path_factory.mktemp("snapshots") / "run"
    made = subprocess.run([PYTHON, "-m", "reference", "run", "asym-shear", *SETS, "--set", "run.snapshot_every=20",
                           "--steps", "20000", "--packing", str(packing), "--out", str(out), "--quiet"],
                          env=ENV, capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    return out


# -------------------------------------------------------------------------------------------- the parser
def test_the_compare_parser_imports_no_plotting_study_or_scipy_module():
    code = ("import sys; from compare import cli; cli.build_parser(); print(sorted(m for m in sys.modules if "
            "m.startswith(('matplotlib', 'compare.studies', 'scipy'))))")
    result = subprocess.run([PYTHON, "-c", code], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and result.stdout.strip() == "[]", (result.stdout, result.stderr)


def test_the_light_argument_definitions_match_their_commands():
    """compare.commands repeats names that the heavy modules define: they agree."""
    from compare.bench import suite as bench
    from compare import commands, reproduce
    assert set(commands.REPORTS) == set(reproduce.REPORTS) and commands.BENCH_GROUPS == bench.GROUPS


class TestStartUp:
    """A Ctrl-C or a SIGTERM while a command is still importing its modules (sent from a ``sitecustomize`` hook
    the moment ``numpy`` is first imported): one line, exit 130."""

    HOOK = """
import os, sys
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            sys.meta_path.remove(self)
            os.kill(os.getpid(), int(os.environ["STARTUP_SIGNAL"]))
        return None
sys.meta_path.insert(0, Interrupt())
"""

    @pytest.mark.parametrize("command", [["compare", "summary", "run"], ["reference", "list"],
                                         ["yade_scenes", "run", "asym-shear", "--out", "r"]])
    @pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
    def test_a_signal_while_starting_is_one_line(self, tmp_path, command, signum):
        (tmp_path / "hook").mkdir()
        (tmp_path / "hook" / "sitecustomize.py").write_text(self.HOOK)
        env = dict(ENV, PYTHONPATH=f"{tmp_path / 'hook'}{os.pathsep}{ROOT}", STARTUP_SIGNAL=str(int(signum)))
        result = subprocess.run([PYTHON, "-m", *command], cwd=tmp_path, env=env, capture_output=True, text=True,
                                timeout=120, preexec_fn=default_sigint)
        lines = result.stderr.splitlines()
        assert result.returncode == 130 and final_line(lines) == "interrupted" and len(lines) == 1, result.stderr
        assert sorted(p.name for p in tmp_path.iterdir()) == ["hook"]


# ------------------------------------------------------------------------------------- reference commands
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_pack_writes_nothing(tmp_path, signum):
    proc = start(["reference", "pack", "asym-shear", *SETS, *LONG_SETTLING, "--out", "sub/p.npz"], tmp_path)
    rc, lines = signal_on_line(proc, signum, "settling asym-shear")
    assert rc == 130 and final_line(lines) == "interrupted", lines
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_batch_resumes(tmp_path, packing, signum):
    spec = {"checkpoint": str(tmp_path / "batch.ckpt.npz"),
            "members": [{"scene": "asym-shear", "overrides": {**SMALL, "run.steps": 20000, "run.checkpoint_every": 1000},
                         "seed": 2, "packing": str(packing), "out": "r"}]}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    rc, lines = signal_on_line(start(["reference", "batch", "spec.json"], tmp_path), signum, "% (")
    assert rc == 130 and final_line(lines) == ("interrupted; run the same command again: finished members are kept, "
                                               "the batch resumes from its checkpoint"), lines
    assert status(tmp_path / "r") != "complete" and (tmp_path / "batch.ckpt.npz").exists()
    assert leftovers(tmp_path) == []
    again = subprocess.run([PYTHON, "-m", "reference", "batch", "spec.json", "--quiet"], cwd=tmp_path, env=ENV,
                           capture_output=True, text=True, timeout=300)
    meta = json.loads((tmp_path / "r" / "meta.json").read_text())
    assert again.returncode == 0 and meta["status"] == "complete" and meta["resumed_from_steps"][-1] > 0, again.stderr


@pytest.mark.parametrize("engine, steps, line", [
    ("reference", "40000", f"interrupted; the run is kept; continue it with: {PYTHON} -m reference run --resume r"),
    pytest.param("yade_scenes", "400000", f"interrupted: r stays resumable ({PYTHON} -m yade_scenes run --resume r)",
                 marks=pytest.mark.yade),
], ids=["reference", "yade"])
def test_sigterm_keeps_a_run_resumable(tmp_path, packing, engine, steps, line):
    proc = start([engine, "run", "asym-shear", *SETS, "--steps", steps, "--set", "run.checkpoint_every=1000",
                  "--packing", str(packing), "--out", "r"], tmp_path)
    rc, lines = signal_on_line(proc, signal.SIGTERM, "% (")
    assert rc == 130 and final_line(lines) == line, lines
    assert status(tmp_path / "r") != "complete" and leftovers(tmp_path) == []  # resumable: either mark


def test_a_full_disk_in_pack_and_batch_is_one_line(tmp_path, packing):
    """pack onto a full disk (fails when it saves the settled packing); a batch whose disk fills after its
    first checkpoint: exit 2, one line, no file of either left half-written; with room again the batch
    resumes."""
    disk = tmp_path / "disk"
    spec = {"checkpoint": str(disk / "batch.ckpt.npz"),
            "members": [{"scene": "asym-shear", "overrides": {**SMALL, "run.steps": 20000, "run.checkpoint_every": 1000},
                         "seed": 2, "packing": str(packing), "out": str(disk / "r")}]}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    script = f"""
{fill(disk)}
{PYTHON} -m reference pack asym-shear {' '.join(SETS)} --out {disk / 'p.npz'} 2> pack.err; echo "pack=$?"
ls -A {disk} > pack.ls
rm {disk / 'fill'}
{PYTHON} -m reference batch spec.json --quiet 2> batch.err & pid=$!
while [ ! -e {disk / 'batch.ckpt.npz'} ]; do sleep 0.05; done
{fill(disk)}
wait $pid; echo "batch=$?"
ls -A {disk} {disk / 'r'} > batch.ls; grep -o '"status": "[a-z]*"' {disk / 'r' / 'meta.json'}
rm {disk / 'fill'}
{PYTHON} -m reference batch spec.json --quiet > /dev/null 2> again.err; echo "again=$?"
grep -o '"status": "[a-z]*"' {disk / 'r' / 'meta.json'}
"""
    out = on_small_disk(script, tmp_path)
    pack_err = (tmp_path / "pack.err").read_text().splitlines()
    assert "pack=2" in out and len(pack_err) == 1 and "No space left on device" in final_line(pack_err), (out, pack_err)
    assert (tmp_path / "pack.ls").read_text().split() == ["fill"]
    batch_err = (tmp_path / "batch.err").read_text().splitlines()
    assert "batch=2" in out and len(batch_err) == 1 and "No space left on device" in final_line(batch_err), \
        (out, batch_err)
    assert "run the same command again" in batch_err[0]
    assert not any(mark in (tmp_path / "batch.ls").read_text() for mark in HIDDEN_LEFTOVERS)
    assert "again=0" in out and out.strip().endswith('"status": "complete"'), (out, (tmp_path / "again.err").read_text())


# --------------------------------------------------------------------------------------- compare commands
def test_sigterm_of_an_export_leaves_no_staging_folder(tmp_path, snapshot_run):
    proc = start(["compare", "export", str(snapshot_run), "--out", "vtk"], tmp_path)
    deadline = time.time() + 120
    while time.time() < deadline and not any(tmp_path.glob(".vtk.export-*/snapshot_*.vtm")):
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    rc, lines = proc.wait(timeout=120), proc.stderr.read().splitlines()
    assert rc == 130 and final_line(lines) == "interrupted", lines
    assert list(tmp_path.iterdir()) == []


def test_an_export_and_a_movie_onto_a_full_disk_are_one_line_each(tmp_path, snapshot_run):
    disk = tmp_path / "disk"
    script = f"""
{fill(disk)}
{PYTHON} -m compare export {snapshot_run} --out {disk / 'vtk'} 2> export.err; echo "export=$?"
{PYTHON} -m compare movie {snapshot_run} --every 100 --out {disk / 'm.mp4'} 2> movie.err; echo "movie=$?"
ls -A {disk} > disk.ls
"""
    out = on_small_disk(script, tmp_path)
    for name in ("export", "movie"):
        err = (tmp_path / f"{name}.err").read_text().splitlines()
        assert f"{name}=2" in out and len(err) == 1 and final_line(err).startswith("error:"), (out, err[:5])
        assert "No space left on device" in err[0]
    assert (tmp_path / "disk.ls").read_text().split() == ["fill"]


@pytest.mark.yade
@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_xval_takes_its_children_and_grandchildren(tmp_path, signum):
    """xval runs `reference batch` and `yade_scenes run` children, the latter its YADE worker: once the
    worker runs, xval is killed (SIGKILL: nothing of it runs any more) or terminated (SIGTERM: one line, exit
    130); either way every process it started ends within seconds."""
    proc = start(["compare", "xval", "asym-shear", "--law", "hertz-mindlin", "--seeds", "1", "--steps", "400000",
                  *SETS, "--out", "x"], tmp_path)
    found: dict = {}
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not any("yade_scenes.worker" in c for c in found.values()):
            found.update(descendants(proc.pid))
            time.sleep(0.1)
        found.update(descendants(proc.pid))
        assert any("yade_scenes.worker" in c for c in found.values()), found
        proc.send_signal(signum)
        rc, lines = proc.wait(timeout=120), proc.stderr.read().splitlines()
        deadline = time.time() + 20
        while alive(found) and time.time() < deadline:
            time.sleep(0.1)
        assert alive(found) == [], {p: found[p] for p in alive(found)}
        if signum == signal.SIGTERM:
            assert rc == 130 and final_line(lines).startswith("interrupted"), lines[-5:]
    finally:
        for pid in alive(found):  # today's orphans: do not leave them running
            os.kill(pid, signal.SIGKILL)
        proc.kill()
        proc.wait()


# ------------------------------------------------------------------------------------------ YADE commands

@pytest.mark.yade
def test_a_yade_run_onto_a_full_disk_is_one_line_and_resumes(tmp_path, packing):
    """The disk fills after the first checkpoint, but for 100 kB: the next checkpoint cannot be written. Exit
    2 and one line; no temporary checkpoint left; the run marked failed (the space of the unfinished
    checkpoint is given back first); with room again it resumes to completion."""
    disk = tmp_path / "disk"
    run = disk / "r"
    script = f"""
{PYTHON} -m yade_scenes run asym-shear {' '.join(SETS)} --steps 40000 --set run.checkpoint_every=2000 \
  --packing {packing} --out {run} --quiet 2> run.err & pid=$!
while [ ! -e {run / 'checkpoint.npz'} ]; do sleep 0.05; done
{fill(disk)}; truncate -s -100K {disk / 'fill'}
wait $pid; echo "run=$?"
ls -A {run} > run.ls; cp {run / 'meta.json'} meta.json
rm {disk / 'fill'}
{PYTHON} -m yade_scenes run --resume {run} --quiet > /dev/null 2> again.err; echo "again=$?"
grep -o '"status": "[a-z]*"' {run / 'meta.json'}
"""
    out = on_small_disk(script, tmp_path, "4m")
    err = (tmp_path / "run.err").read_text().splitlines()
    assert "run=2" in out and len(err) == 1 and "No space left on device" in final_line(err), (out, err[-10:])
    assert f"python3 -m yade_scenes run --resume {run}" in err[0]
    assert not any(mark in (tmp_path / "run.ls").read_text() for mark in HIDDEN_LEFTOVERS), (tmp_path / "run.ls").read_text()
    assert json.loads((tmp_path / "meta.json").read_text())["status"] == "failed"
    assert "again=0" in out and out.strip().endswith('"status": "complete"'), (out, (tmp_path / "again.err").read_text())
