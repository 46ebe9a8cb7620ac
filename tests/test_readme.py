"""A README that cannot rot: every command of README.md's ```sh blocks runs as written, in order.

The commands run in a scratch copy of the repository (its parts: the packages, the tests and the build files;
never the checkout's own outputs, so that ``--out p3.npz`` or ``--report-dir compare/reproduction`` write into
the copy), each in a new ``bash`` with a timeout, with every run capped by ``LEE1993_MAX_STEPS`` (the README's
shortening switch, :func:`reference.scenes.capped`). The README's output paths are relative, so they land in
the copy. A command that cannot run here carries the visible marker ``not run by tests/test_readme.py: REASON``
(on its line, or as the first line of its block); every other one must succeed, and the test fails naming the
README line of the first that does not (:mod:`tests.support.readme`). Afterwards, no run in the copy may be
longer than the cap. The runner is checked first on planted markdown that must fail at a known line.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest

from tests.support import yade as support_yade
from tests.support.readme import MARKER, Command, ReadmeError, allowed, run_commands, shell_commands

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CAP = 2000          # steps: every run of every README command is cut to this (LEE1993_MAX_STEPS)
TIMEOUT = 900       # seconds, per command
MAX_MARKERS = 12    # the README's exclusions stay few (each marker says why, where it stands)
# What the scratch copy holds: the four parts and the build files (the top level holds nothing else).
PARTS = ("reference", "yade_scenes", "compare", "tests", "Makefile", "pyproject.toml", "pytest.ini", "README.md",
         "LICENSE", "CITATION.cff")
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", ".hypothesis", ".pytest_cache")


def scratch_copy(dest: Path) -> Path:
    """A copy of the repository's parts (:data:`PARTS`) in ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in PARTS:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, dest / name, ignore=IGNORED)
        else:
            shutil.copy2(source, dest / name)
    return dest


def command_env(tmp: Path, cap: int = CAP) -> dict:
    """The environment of the README's commands: this one's, capped, without a PYTHONPATH that could point at
    the checkout instead of the copy, without a display (nothing opens a window), and with temporary files
    (``compare demo``'s default output) under ``tmp``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DISPLAY", "WAYLAND_DISPLAY")}
    tmp.mkdir(parents=True, exist_ok=True)
    return {**env, "LEE1993_MAX_STEPS": str(cap), "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1",
            "TMPDIR": str(tmp)}


def say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


# -- the runner, on planted markdown ------------------------------------------------------------------------------
PLANTED = """# planted

```sh
echo first > first.txt
/usr/bin/python3 -m reference run no-such-scene --out runs/x     # the planted failure: no such preset
echo never > never.txt
```
"""


def test_a_planted_broken_command_fails_naming_its_line(tmp_path):
    commands = shell_commands(PLANTED)
    assert [c.line for c in commands] == [4, 5, 6]
    failure = run_commands(commands, scratch_copy(tmp_path / "repo"), command_env(tmp_path / "tmp"), 120,
                           name="PLANTED.md")
    assert failure is not None and failure.command.line == 5 and failure.rc == 2
    assert str(failure).startswith("PLANTED.md:5: `/usr/bin/python3 -m reference run no-such-scene")
    assert "unknown scene 'no-such-scene'" in str(failure)
    assert (tmp_path / "repo" / "first.txt").exists() and not (tmp_path / "repo" / "never.txt").exists()


def test_markers_continuations_and_blocks():
    text = "\n".join([
        "text", "```sh", "# a comment", "echo a   # says a", "echo b \\", "  --flag", "",
        f"echo c    # not the reason; {MARKER} needs a display", "```",
        "```toml", "x = 1", "```",
        "```sh", f"# {MARKER} another host", "echo d", "echo e", "```"])
    commands = shell_commands(text)
    assert [(c.line, c.text, c.skip, c.marker) for c in commands] == [
        (4, "echo a   # says a", None, None), (5, "echo b \\\n  --flag", None, None),
        (8, f"echo c    # not the reason; {MARKER} needs a display", "needs a display", 8),
        (15, "echo d", "another host", 14), (16, "echo e", "another host", 14)]
    with pytest.raises(ReadmeError, match="line 3: .* inside a block"):
        shell_commands(f"```sh\necho a\n# {MARKER} x\necho b\n```")
    with pytest.raises(ReadmeError, match="needs a reason"):
        shell_commands(f"```sh\necho a  # {MARKER}\n```")
    with pytest.raises(ReadmeError, match="block of line 2 is not closed"):
        shell_commands("text\n```sh\necho a\n")


def test_exit_statuses():
    """0 passes; the verdict commands may also say 'inconclusive' (3) or 'disagree' (1 with DISAGREE in their
    output); a failed run or bad input (1, 2) fails every command."""
    verdict, other = Command(1, "/usr/bin/python3 -m compare runs A B", None), Command(1, "make test", None)
    assert allowed(verdict, 0, "") and allowed(verdict, 3, "") and allowed(verdict, 1, "overall: DISAGREE in x")
    assert not allowed(verdict, 1, "error: run failed") and not allowed(verdict, 2, "")
    assert allowed(Command(1, "make demo   # decides", None), 3, "")
    assert not allowed(other, 3, "") and not allowed(other, 1, "DISAGREE")


def test_a_command_past_its_timeout_fails(tmp_path):
    failure = run_commands([Command(7, "sleep 30", None)], tmp_path, command_env(tmp_path / "tmp"), 1,
                           name="PLANTED.md")
    assert failure is not None and failure.rc is None and str(failure).startswith("PLANTED.md:7: `sleep 30` timed out")


# -- the README itself ------------------------------------------------------------------------------------------
def test_the_readme_marks_few_commands_and_says_why():
    commands = shell_commands(README.read_text())
    markers = {c.marker: c.skip for c in commands if c.skip}
    listing = "\n".join(f"README.md:{line}: {why}" for line, why in markers.items())
    assert len(commands) > 40 and len(markers) <= MAX_MARKERS, listing
    assert all(len(why.split()) >= 3 for why in markers.values()), f"every exclusion says why:\n{listing}"


@pytest.mark.slow
@pytest.mark.yade
@support_yade.needs_yade
def test_every_readme_command_runs(tmp_path):
    """All of README.md, in order, capped: 9.5 minutes (13.6 CPU-minutes) on a 2-core machine at load < 2, hence
    ``slow``; it stays in ``make test``."""
    repo = scratch_copy(tmp_path / "repo")
    failure = run_commands(shell_commands(README.read_text()), repo, command_env(tmp_path / "tmp"), TIMEOUT,
                           log=say)
    assert failure is None, str(failure)
    longer = []
    for path in repo.rglob("meta.json"):
        meta = json.loads(path.read_text())
        if meta.get("status") == "complete" and meta.get("steps_done", 0) > CAP:
            longer.append(f"{path.parent.relative_to(repo)}: {meta['steps_done']} steps")
    assert not longer, f"runs longer than LEE1993_MAX_STEPS={CAP}: {longer}"
