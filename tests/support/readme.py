"""The README's shell commands, read and run in order (``tests/test_readme.py``).

:func:`shell_commands` reads every ```` ```sh ```` block of a markdown text into :class:`Command` s, one per shell
command (a line, with the lines its trailing backslashes continue), each with the README line it starts on.
Comment lines are not commands. A command is not run when its lines carry the marker :data:`MARKER` followed by
the reason (``# ...; not run by tests/test_readme.py: REASON``), and no command of a block is run when the
marker is the block's first line; a marker anywhere else (a comment line inside a block) is an error, so that
no marker is ever read as meaning something it does not say.

:func:`run_commands` runs them one after the other, each in a new ``bash`` in one directory, and returns the
first that failed (:class:`Failure`, which names the file and line) or None. A command fails when it exits with
a status other than 0, except that the verdict commands (:data:`VERDICT`: ``compare runs|xval|xval-all|demo``
and ``make demo``, whose exit status the README gives as 0 agree, 1 disagree, 3 inconclusive) may also exit 3,
or 1 when their output says DISAGREE (a verdict, not a failed run); or when it runs past its timeout.
"""
from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

MARKER = "not run by tests/test_readme.py:"
VERDICT = re.compile(r"(-m compare (runs|xval|xval-all|demo)\b|^make demo\b)")
FENCE = re.compile(r"^```(\S*)\s*$")


class ReadmeError(ValueError):
    """A README that cannot be read as commands (a misplaced marker, a block left open)."""


@dataclass(frozen=True)
class Command:
    line: int          # 1-based line of the README where the command starts
    text: str          # as written, continuation lines included
    skip: str | None   # the marker's reason, or None: the command is run
    marker: int | None = None  # the line of that marker (the command's own, or its block's first line)

    def where(self, name: str = "README.md") -> str:
        return f"{name}:{self.line}"


@dataclass(frozen=True)
class Failure:
    command: Command
    name: str
    rc: int | None     # None: timed out
    output: str
    seconds: float

    def __str__(self) -> str:
        what = "timed out" if self.rc is None else f"exited {self.rc}"
        tail = "\n".join(self.output.strip().splitlines()[-25:])
        return (f"{self.command.where(self.name)}: `{self.command.text}` {what} after {self.seconds:.0f} s\n"
                f"--- last lines of its output ---\n{tail}")


def reason(line: str) -> str | None:
    """The reason after :data:`MARKER` in ``line`` (None without the marker); an empty reason is an error."""
    if MARKER not in line:
        return None
    text = line.split(MARKER, 1)[1].strip()
    if not text:
        raise ReadmeError(f"'{MARKER}' needs a reason after it: {line.strip()!r}")
    return text


def shell_commands(text: str) -> list[Command]:
    """The commands of every ```sh block of markdown ``text``, in order (see the module's docstring)."""
    commands, lines = [], text.splitlines()
    k = 0
    while k < len(lines):
        fence = FENCE.match(lines[k])
        k += 1
        if not fence:
            continue
        if fence.group(1) != "sh":  # another block (toml, text): skip to its end
            while k < len(lines) and not FENCE.match(lines[k]):
                k += 1
            k += 1
            continue
        opened, block_skip, block_marker, first, pending = k, None, None, True, None
        while True:
            if k >= len(lines):
                raise ReadmeError(f"the ```sh block of line {opened} is not closed")
            line, number = lines[k], k + 1
            k += 1
            if FENCE.match(line):
                if pending is not None:
                    raise ReadmeError(f"line {pending[0]}: the command's last line ends in a backslash")
                break
            if pending is None and line.strip().startswith("#"):
                why = reason(line)
                if why is not None and not first:
                    raise ReadmeError(f"line {number}: '{MARKER}' on a comment line inside a block; put it on "
                                      "the block's first line (the whole block) or on the command's own line")
                if first and why is not None:
                    block_skip, block_marker = why, number
                first = False
                continue
            first = False
            if not line.strip() and pending is None:
                continue
            start, parts = pending if pending is not None else (number, [])
            parts.append(line)
            if line.rstrip().endswith("\\"):
                pending = (start, parts)
                continue
            pending = None
            whole = "\n".join(parts)
            own = next(((start + j, r) for j, r in enumerate(map(reason, parts)) if r is not None), (None, None))
            if block_skip is not None:
                commands.append(Command(start, whole, block_skip, block_marker))
            else:
                commands.append(Command(start, whole, own[1], own[0]))
    return commands


def allowed(command: Command, rc: int, output: str) -> bool:
    """Whether exit status ``rc`` means that ``command`` ran as the README says it does."""
    if rc == 0:
        return True
    if VERDICT.search(command.text.strip()):
        return rc == 3 or (rc == 1 and "DISAGREE" in output)
    return False


def children_cpu() -> float:
    """CPU seconds (user + system) of this process's children that have ended and been waited for."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_one(command: Command, cwd: Path, env: dict, timeout: float) -> tuple[int | None, str, float]:
    """(exit status or None when timed out, stdout and stderr, seconds) of one command in a new ``bash`` (its
    own process group: a timeout ends everything it started)."""
    started = time.perf_counter()
    proc = subprocess.Popen(["bash", "-c", command.text], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True, errors="replace",
                            start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=timeout)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                output, _ = proc.communicate(timeout=20)
                break
            except subprocess.TimeoutExpired:
                continue
        else:
            output = ""
        rc = None
    return rc, output or "", time.perf_counter() - started


def run_commands(commands: list[Command], cwd: Path, env: dict, timeout: float, name: str = "README.md",
                 log=None) -> Failure | None:
    """Run the commands not marked, in order, until one fails: returns that :class:`Failure`, or None.
    ``log(text)``, when given, is told of each command and how long it took."""
    for command in commands:
        if command.skip is not None:
            if log:
                log(f"{command.where(name)}: not run ({command.skip}): {command.text.splitlines()[0]}")
            continue
        cpu = children_cpu()
        rc, output, seconds = run_one(command, cwd, env, timeout)
        if log:
            log(f"{command.where(name)}: exit {rc} in {seconds:.1f} s ({children_cpu() - cpu:.1f} CPU-s): "
                f"{command.text.splitlines()[0]}")
        if rc is None or not allowed(command, rc, output):
            return Failure(command, name, rc, output, seconds)
    return None
