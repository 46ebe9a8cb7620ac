"""The discipline of every command line of the project (``reference``, ``yade_scenes``, ``compare``).

* Errors: :class:`BadInput`, :class:`OneLineParser` and :func:`guarded` — bad input, an unwritable output or a
  full disk is one line on stderr (:func:`one_line`: a line break in an input's text cannot split it) and exit
  2; Ctrl-C is one line and exit 130.
* Signals: :func:`interrupt_on_sigterm` — SIGTERM (``kill``, a batch system's stop) takes the path of a
  Ctrl-C, so that the same cleanup runs (temporary files and staging folders removed, a run left resumable)
  and the command ends with the same line and exit status.
* Faults: :func:`writer_failure` — the OSError of a library's writer that fails without saying why (VTK,
  ffmpeg, YADE's ``O.save``): a full disk is named as such.
* Children: :func:`die_with_parent` / :func:`child_dies_with_us` — Linux signals a child when its parent
  ends (``PR_SET_PDEATHSIG``), so that no child outlives a killed command; each child does the same for its
  own children, so a whole tree goes.

Light to import (standard library and the scene schema): a command's parser and its start-up need nothing
heavier, and YADE's worker process imports it too.
"""
from __future__ import annotations

import argparse
import ctypes
import errno
import os
import signal
import sys
from pathlib import Path

from .scenes import SceneError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
PR_SET_PDEATHSIG = 1  # linux/prctl.h
LOW_ROOM = 1 << 20  # bytes: a file system with less room left than this is full for a writer that gave up


def hint(module: str, *args) -> str:
    """A command line to suggest to the user, with the interpreter that runs this one (Debian's
    ``/usr/bin/python3``: a bare ``python3`` may lack numpy): ``hint("compare", "summary", out)``."""
    return " ".join([sys.executable or "/usr/bin/python3", "-m", module, *map(str, args)])


class BadInput(ValueError):
    """Input that a command refuses before it writes anything: one line, exit status 2."""


def escape(c: str) -> str:
    """The escape sequence of one character, as in a Python string literal (``\\n``, ``\\x00``, ``\\u2028``)."""
    return c.encode("unicode_escape").decode("ascii")


def one_line(text: str) -> str:
    """``text`` with every line break and other unprintable character written as its escape sequence."""
    return "".join(c if c.isprintable() else escape(c) for c in text)


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (the usage is in ``--help``), exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"error: {self.prog}: {message} (see --help)\n")


def guarded(command, args, bad_input: tuple, what_now=lambda: "") -> int:
    """``command(args)`` with the one error discipline: an exception of ``bad_input`` or an OSError (an
    unreadable input, an unwritable output, a full disk) is one line and exit 2; Ctrl-C (and SIGTERM, see
    :func:`interrupt_on_sigterm`) is one line and exit 130; both lines end with ``what_now()`` when it says how
    to continue. A listing whose reader went away (``| head``) ends quietly with exit 0."""
    try:
        return command(args)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing more to flush at exit
        return EXIT_OK
    except bad_input as err:
        print(f"error: {one_line(str(err))}", file=sys.stderr)
    except OSError as err:
        where = f"{err.filename}: " if err.filename else ""
        print(one_line(f"error: {where}{err.strerror or err}; ") + (what_now() or "choose a readable input and a "
                                                                   "writable output"), file=sys.stderr)
    except KeyboardInterrupt:
        print(f"interrupted{'; ' + what_now() if what_now() else ''}", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_BAD_INPUT


def writable(directory: Path, what: str) -> None:
    """Create ``directory`` and write a probe file in it, before any long work; raises SceneError naming
    ``what`` when it cannot be written (the caller removes what was created)."""
    probe = directory / f".probe.{os.getpid()}"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise SceneError(f"{what}: cannot write in {directory} ({err.strerror}); choose a writable place") from None


def writer_failure(path: Path, what: str) -> OSError:
    """The error of ``what`` (a library's writer) that failed to write ``path`` without saying why: 'No space
    left on device' when the file system there has (almost) no room left, else an input/output error."""
    try:
        stats = os.statvfs(next(p for p in [Path(path), *Path(path).absolute().parents] if p.exists()))
        full = stats.f_bavail * stats.f_frsize < LOW_ROOM
    except OSError:
        full = False
    code = errno.ENOSPC if full else errno.EIO
    return OSError(code, os.strerror(code) if full else f"{what} failed ({os.strerror(code)})", str(path))


def interrupt_on_sigterm() -> None:
    """From now on SIGTERM raises KeyboardInterrupt, as SIGINT does (the first thing a ``main`` does)."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)


def _prctl():
    """libc's prctl, or None where there is none (not Linux)."""
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


PRCTL = _prctl()  # looked up here, not in a forked child, where another thread may hold the loader's lock


def die_with_parent(signum: int = signal.SIGTERM, parent: int | None = None) -> None:
    """Have Linux send ``signum`` to this process when its parent ends; end at once when the parent (pid
    ``parent``) has already gone before the request took effect. Without prctl (not Linux) nothing is asked."""
    if PRCTL is None:
        return
    PRCTL(PR_SET_PDEATHSIG, int(signum))
    if parent is not None and os.getppid() != parent:
        os._exit(EXIT_FAILED)


def child_dies_with_us(signum: int = signal.SIGTERM):
    """``preexec_fn`` of subprocess.Popen / run: the child gets ``signum`` when this process ends. SIGTERM by
    default, so that a child command cleans up as on a Ctrl-C and ends its own children.

    Linux ties the request to the thread that starts the child: start children from a thread that lives as
    long as they do (a pool thread that waits for its child does)."""
    parent = os.getpid()
    return lambda: die_with_parent(signum, parent)
