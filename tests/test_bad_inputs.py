"""Bad input never ends in a traceback: every subcommand of both CLIs, driven as a new user would, exits 2 with
one error line on stderr (its last line) and leaves nothing new on disk; Ctrl-C exits 130 and leaves a resumable run; a packing is
refused by a run it was not made for; a resume checks the files it depends on; sets of runs must be alike.

The table of bad inputs runs each command as a subprocess in a fresh working directory (outputs are relative
to it) and compares the set of paths under it before and after. The property-based test feeds random values
to random scene keys through the in-process ``reference pack`` (whose output is an existing directory, so it
always stops after validating the scene, never settling).
"""
from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from reference import cli as reference_cli
from reference import packing
from reference.scenes import load_scene
from reference.scenes.schema import SCHEMA, Field
from tests.support.cli import PYTHON, environment, run_module
from tests.support.files import paths_under
from tests.support.processes import default_sigint

SMALL = {"box.n": 30, "box.width": 1.5, "run.sample_every": 20, "run.snapshot_every": 100,
         "observables.transient_steps": 0}
SETS = [word for key, value in SMALL.items() for word in ("--set", f"{key}={value}")]
RUN_STEPS = 200
# Unreachable scheduler: nothing listens on port 1 of loopback; the connect timeout keeps the refusal short.
ENV = environment({"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"})
command = partial(run_module, env=ENV, timeout=120)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """A directory of inputs: a packing (seed 2) and its broken copies, complete runs of 200 and 400 steps,
    a run whose series.npz is corrupt, a plain file, a bad batch spec."""
    d = tmp_path_factory.mktemp("inputs")
    scene = load_scene("asym-shear", SMALL)
    packing.save_packing(d / "p.npz", packing.make_packing(scene, 2))
    data = (d / "p.npz").read_bytes()
    (d / "truncated.npz").write_bytes(data[: len(data) // 2])
    flipped = bytearray(data)
    flipped[len(flipped) // 3] ^= 0xFF  # inside an array: the zip member's CRC-32 no longer matches
    (d / "crc.npz").write_bytes(bytes(flipped))
    for name, steps in (("run", RUN_STEPS), ("run400", 2 * RUN_STEPS)):
        done = command("reference", "run", "asym-shear", *SETS, "--steps", str(steps), "--packing",
                       str(d / "p.npz"), "--out", str(d / name), "--quiet", cwd=d)
        assert done.returncode == 0, done.stderr
    shutil.copytree(d / "run", d / "corrupt-run")
    series = (d / "corrupt-run" / "series.npz").read_bytes()
    (d / "corrupt-run" / "series.npz").write_bytes(series[: len(series) // 2])
    (d / "afile").write_text("not a directory\n")
    (d / "spec.json").write_text(json.dumps({"members": [{"scene": "asym-shear"}]}))
    return d


# (id, argv with {d} for the inputs directory, a word the one line must contain)
REFERENCE_CASES = [
    ("pack-existing", "reference pack asym-shear --out {d}/p.npz", "--force"),
    ("pack-into-directory", "reference pack asym-shear --out {d}", "directory"),
    ("pack-negative-seed", "reference pack asym-shear --seed -1 --out new.npz", "seed"),
    ("pack-unwritable", "reference pack asym-shear --out /proc/x/p.npz", "/proc"),
    ("pack-under-a-file", "reference pack asym-shear --out {d}/afile/p.npz", "afile"),
    ("pack-unknown-key", "reference pack asym-shear --set box.nn=3 --out new.npz", "box.nn"),
    ("pack-bad-value", "reference pack asym-shear --set box.n=-3 --out new.npz", "box.n"),
    ("run-truncated-packing", "reference run asym-shear {sets} --packing {d}/truncated.npz --out r", "truncated"),
    ("run-crc-packing", "reference run asym-shear {sets} --packing {d}/crc.npz --out r", "CRC"),
    ("run-missing-packing", "reference run asym-shear {sets} --packing {d}/none.npz --out r", "none.npz"),
    ("run-other-width", "reference run asym-shear {sets} --set box.width=1.6 --packing {d}/p.npz --out r",
     "box.width"),
    ("run-other-radii", "reference run asym-shear {sets} --set particles.max=0.12 --packing {d}/p.npz --out r",
     "particles.max"),
    ("run-other-seed", "reference run asym-shear {sets} --seed 3 --packing {d}/p.npz --out r", "seed 2"),
    ("run-unwritable", "reference run asym-shear {sets} --packing {d}/p.npz --out /proc/x", "/proc"),
    ("run-out-is-a-file", "reference run asym-shear {sets} --packing {d}/p.npz --out {d}/afile", "afile"),
    ("run-no-scene", "reference run --out r", "SCENE"),
    ("run-unknown-scene", "reference run nosuch --out r", "nosuch"),
    ("run-resume-complete", "reference run --resume {d}/run", "complete"),
    ("run-resume-with-steps", "reference run --resume {d}/run --steps 5", "--steps"),
    ("run-resume-not-a-run", "reference run --resume {d}/afile", "meta.json"),
    ("batch-missing-spec", "reference batch {d}/none.json", "none.json"),
    ("batch-not-json", "reference batch {d}/p.npz", "batch spec"),
    ("batch-member-lacks", "reference batch {d}/spec.json", "seed"),
    ("unknown-command", "reference bogus", "bogus"),
    ("list-extra-argument", "reference list extra", "extra"),
]
COMPARE_CASES = [
    ("runs-corrupt-series", "compare runs {d}/corrupt-run {d}/run", "series.npz"),
    ("runs-missing", "compare runs {d}/none {d}/run", "none"),
    ("runs-one-only", "compare runs {d}/run", "two"),
    ("runs-mixed-set", "compare runs --a {d}/run {d}/run400 --b {d}/run {d}/run", "steps"),
    ("summary-corrupt", "compare summary {d}/corrupt-run", "series.npz"),
    ("summary-not-a-run", "compare summary {d}/afile", "afile"),
    ("export-missing", "compare export {d}/none --out vtk", "none"),
    ("movie-corrupt", "compare movie {d}/corrupt-run --out m.gif", "series.npz"),
    ("reproduce-unknown-study", "compare reproduce --only nosuch --out rq", "nosuch"),
    ("reproduce-out-is-a-file", "compare reproduce --only mono_shear --quick --out {d}/afile", "afile"),
    ("xval-out-is-a-file", "compare xval asym-shear --out {d}/afile", "afile"),
    ("xval-zero-seeds", "compare xval asym-shear --seeds 0 --out xv", "--seeds"),
    ("sweep-unknown", "compare sweep nosuch --engine reference --out sw", "nosuch"),
    ("sweep-out-is-a-file", "compare sweep sweep-mu-pw --engine reference --out {d}/afile", "afile"),
    ("sweep-no-scheduler", "compare sweep sweep-mu-pw --engine reference --executor dask=tcp://127.0.0.1:1 "
     "--out sw", "127.0.0.1:1"),
    ("unknown-command", "compare bogus", "bogus"),
]


@pytest.mark.parametrize("argv, word", [c[1:] for c in REFERENCE_CASES + COMPARE_CASES],
                         ids=[f"{c[1].split()[0]}-{c[0]}" for c in REFERENCE_CASES + COMPARE_CASES])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(inputs, tmp_path, argv, word):
    before_inputs, before_here = paths_under(inputs), paths_under(tmp_path)
    args = argv.format(d=inputs, sets=" ".join(SETS)).split()
    result = command(*args, cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    errors = [line for line in lines if line.startswith("error: ")]
    assert result.returncode == 2, result.stderr
    # one error line, the last (progress lines before it are allowed: a sweep says what it found first)
    assert "Traceback" not in result.stderr and errors == lines[-1:], result.stderr
    assert word in errors[0], errors[0]
    assert paths_under(tmp_path) == before_here and paths_under(inputs) == before_inputs


def test_mixed_sets_are_compared_only_when_allowed_and_the_differences_are_printed(inputs):
    result = command("compare", "runs", "--a", str(inputs / "run"), str(inputs / "run400"), "--b",
                     str(inputs / "run"), str(inputs / "run"), "--allow-mixed", cwd=inputs)
    assert result.returncode in (0, 1, 3), result.stderr
    assert "warning: set A mixes runs: scene: run.steps 200 vs 400; steps: 200, 400" in result.stderr


def scene_keys(schema=SCHEMA, prefix="") -> list[str]:
    """Every dotted leaf key of the scene schema."""
    out = []
    for key, spec in schema.items():
        out += [prefix + key] if isinstance(spec, Field) else scene_keys(spec, f"{prefix}{key}.")
    return sorted(out)


VALUES = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                   st.text(max_size=8), st.lists(st.floats(-5, 5), max_size=3), st.just([[0.1, 0.2]]))


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(overrides=st.dictionaries(st.sampled_from(scene_keys()), VALUES, min_size=1, max_size=3),
       scene=st.sampled_from(["asym-shear", "vibrated-bottom", "mono-shear"]))
def test_random_scene_overrides_never_raise(tmp_path, capsys, overrides, scene):
    """``reference pack`` with random overrides either refuses the scene (one line naming a key) or accepts it
    and then refuses the --out directory (it never settles): exit 2, no exception; one error line, the last
    (a note of what the overrides implied, e.g. a shortened run's transient, may come before it)."""
    sets = [word for key, value in overrides.items() for word in ("--set", f"{key}={json.dumps(value)}")]
    capsys.readouterr()
    code = reference_cli.main(["pack", scene, *sets, "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if line.startswith("error: ")]
    assert code == 2 and errors == err[-1:] and all(line.startswith(("error: ", "note: ")) for line in err), err


def test_a_note_before_the_error_is_allowed_and_the_error_stays_last(tmp_path, capsys):
    """A shortened run's note, then the error (the --out directory is a file)."""
    code = reference_cli.main(["pack", "asym-shear", "--set", "run.travel=0.2", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 2 and err[0].startswith("note: ") and err[1].startswith("error: "), err


@pytest.mark.parametrize("key", ["run.cycles", "run.travel"])
def test_a_run_length_of_zero_is_refused_naming_the_key(tmp_path, capsys, key):
    """0 is the 'not given' value of run.travel and run.cycles: as an override it would drop the scene's length
    and fall back to the default run.steps, so it is refused."""
    code = reference_cli.main(["run", "asym-shear", "--set", f"{key}=0", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"'{key}=0' gives the run no length" in err[0], err
    assert not (tmp_path / "r").exists()


def test_listing_into_a_closed_pipe_ends_quietly(tmp_path):
    proc = subprocess.Popen([PYTHON, "-m", "reference", "list"], cwd=tmp_path, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # the reader goes away before the listing is written, as `| head` does
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 0 and err == "", err


def test_packing_records_what_it_was_made_for_and_an_old_file_is_checked_by_its_arrays(inputs, tmp_path):
    made = packing.load_packing(inputs / "p.npz", load_scene("asym-shear", SMALL))
    assert made["made_for"]["box.width"] == 1.5 and made["made_for"]["particles.radii"] == "gaussian"
    old = {k: v for k, v in made.items() if k not in ("made_for", "file", "hash")}
    packing.save_packing(tmp_path / "old.npz", old)
    with pytest.raises(packing.PackingError, match="outside the scene's particles.min..max"):
        packing.load_packing(tmp_path / "old.npz", load_scene("asym-shear", {**SMALL, "particles.max": 0.12}))
    with pytest.raises(packing.PackingError, match="mono discs"):
        packing.load_packing(tmp_path / "old.npz", load_scene("asym-shear", {**SMALL, "particles.radii": "mono"}))
    # the contact law, options and wall motions may differ: the same pile is sheared in many ways
    packing.load_packing(inputs / "p.npz", load_scene("asym-shear", {**SMALL, "contact.side.mu": 3.0}))


def test_pack_replaces_a_packing_only_with_force(inputs, tmp_path):
    """--force replaces a packing file (here one of seed 2 by one of seed 3); a file that does not read as a
    packing (a truncated one) it leaves alone (tests/test_output_safety.py: nothing but the tool's own output)."""
    target = tmp_path / "p.npz"
    shutil.copyfile(inputs / "p.npz", target)
    result = command("reference", "pack", "asym-shear", *SETS, "--seed", "3", "--out", str(target), "--force",
                     cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert packing.load_packing(target)["seed"] == 3 and paths_under(tmp_path) == {"p.npz"}
    shutil.copyfile(inputs / "truncated.npz", target)
    result = command("reference", "pack", "asym-shear", *SETS, "--out", str(target), "--force", cwd=tmp_path)
    assert result.returncode == 2 and target.read_bytes() == (inputs / "truncated.npz").read_bytes()


def interrupted_run(inputs: Path, tmp_path: Path) -> Path:
    """A run from a copy of the packing, interrupted by SIGINT after its first checkpoints; asserts the one
    line and exit 130. The run is long (100 000 steps, ~13 s here) so that it cannot end before a test process
    starved by a loaded machine sends the signal."""
    shutil.copyfile(inputs / "p.npz", tmp_path / "p.npz")
    out = tmp_path / "r"
    proc = subprocess.Popen([PYTHON, "-m", "reference", "run", "asym-shear", *SETS, "--steps", "100000",
                             "--set", "run.checkpoint_every=1000", "--packing", "p.npz", "--out", "r", "--quiet"],
                            cwd=tmp_path, env=ENV, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    deadline = time.time() + 120
    while not (out / "checkpoint.npz").exists() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130 and err.strip().splitlines() == [
        f"interrupted; the run is kept; continue it with: {PYTHON} -m reference run --resume r"], err
    return out


def test_ctrl_c_leaves_a_resumable_run_that_checks_its_packing_and_records_what_ran(inputs, tmp_path):
    out = interrupted_run(inputs, tmp_path)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] != "complete" and (out / "checkpoint.npz").exists()
    assert meta["seed"] == 2  # the packing's seed, not the command line's default
    shutil.copyfile(inputs / "truncated.npz", tmp_path / "p.npz")  # the packing is replaced
    refused = command("reference", "run", "--resume", "r", cwd=tmp_path)
    assert refused.returncode == 2 and "Traceback" not in refused.stderr, refused.stderr
    shutil.copyfile(inputs / "p.npz", tmp_path / "p.npz")
    # a different file that fits: refused by its hash, not only by its shape
    packing.save_packing(tmp_path / "p.npz", {**packing.load_packing(inputs / "p.npz"), "note": "other"})
    changed = command("reference", "run", "--resume", "r", cwd=tmp_path)
    assert changed.returncode == 2 and "has changed since the run started" in changed.stderr, changed.stderr
    shutil.copyfile(inputs / "p.npz", tmp_path / "p.npz")
    done = command("reference", "run", "--resume", "r", "--quiet", cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr
    meta = json.loads((out / "meta.json").read_text())
    resumed_at = meta["resumed_from_steps"][-1]
    assert meta["status"] == "complete" and meta["seed"] == 2 and meta["packing"]["hash"] == packing.file_hash(
        inputs / "p.npz")
    assert 0 < resumed_at and meta["steps_this_process"] == meta["steps_done"] - resumed_at
    assert meta["particle_steps_per_s"] == pytest.approx(
        meta["steps_this_process"] * 30 / meta["wall_clock_s"], rel=1e-12)


def test_a_full_disk_mid_run_keeps_the_run_resumable(inputs, tmp_path):
    """The run directory on a small tmpfs (a private mount namespace: works as root, no permission tricks),
    filled once the first checkpoint is written: exit 2 with one line naming what to do, the checkpoint kept;
    with room again the run resumes to completion."""
    if shutil.which("unshare") is None:
        pytest.skip("unshare (util-linux) is not installed")
    disk = tmp_path / "disk"
    disk.mkdir()
    shutil.copyfile(inputs / "p.npz", tmp_path / "p.npz")
    run = (f"{PYTHON} -m reference run asym-shear {' '.join(SETS)} --steps 40000 --set run.checkpoint_every=2000 "
           f"--packing {tmp_path / 'p.npz'} --out {disk / 'r'} --quiet")
    # 4 MiB: room for two checkpoints (the old one and its atomic replacement), each up to 1.1 MB at 40000 steps
    # with the snapshots' contacts
    script = f"""
mount -t tmpfs -o size=4m tmpfs {disk} || exit 77
{run} 2> {tmp_path / 'err'} & pid=$!
while [ ! -e {disk / 'r' / 'checkpoint.npz'} ]; do sleep 0.1; done
dd if=/dev/zero of={disk / 'fill'} bs=64k 2>/dev/null
wait $pid; echo "rc=$?"
cat {disk / 'r' / 'meta.json'} > {tmp_path / 'meta.json'}; ls -a {disk / 'r'} > {tmp_path / 'ls'}
rm {disk / 'fill'}
{PYTHON} -m reference run --resume {disk / 'r'} --quiet > /dev/null; echo "resumed=$?"
grep -o '"status": "[a-z]*"' {disk / 'r' / 'meta.json'}
"""
    result = subprocess.run(["unshare", "-rm", "sh", "-c", script], env=ENV, capture_output=True, text=True,
                            timeout=600)
    if result.returncode == 77 or "unshare failed" in result.stderr:
        pytest.skip(f"no private tmpfs here: {result.stderr.strip()}")
    err = (tmp_path / "err").read_text().strip().splitlines()
    assert "rc=2" in result.stdout and len(err) == 1 and "No space left on device" in err[0], (result.stdout, err)
    assert f"continue it with: {PYTHON} -m reference run --resume" in err[0]
    assert "checkpoint.npz" in (tmp_path / "ls").read_text().split()
    assert json.loads((tmp_path / "meta.json").read_text())["status"] != "complete"
    assert "resumed=0" in result.stdout and '"status": "complete"' in result.stdout, result.stdout
