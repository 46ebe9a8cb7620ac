"""Who may replace an output, and who may write it now: the manifest and the writer lock.

* **Manifest.** A directory that a command writes as a whole (a ParaView export, a report's figures) gets a
  manifest, :data:`MANIFEST`, listing the entries the command wrote. ``--force`` (and any other replacement)
  removes only a directory whose every entry is in its manifest, and never a protected place
  (:func:`protected_reason`: ``/``, ``$HOME``, the working directory or a parent of it, an input or a parent of
  one). A file output (a packing) is replaced only when the caller recognises it as one of its own kind.
* **Writer lock.** :func:`writer_lock` holds an exclusive ``flock`` on a hidden file beside the output
  (``.NAME.lock``) for as long as a command writes it; a second writer of the same output is refused at once,
  naming the process that holds it. The kernel drops the lock when its process dies (a SIGKILL included), so a
  stale lock file never blocks anybody: the next writer takes it over. The lock file and any directory made
  for it are removed when the lock is released.

Errors are :class:`OutputRefused` (bad input: exit 2 in every command line). Standard library only, so that
YADE's Python imports it too.
"""
from __future__ import annotations

import fcntl
import json
import os
import shutil
import socket
import sys
import time
from contextlib import contextmanager
from pathlib import Path

MANIFEST = ".written-by.json"


class OutputRefused(ValueError):
    """An output that the tool refuses to write or replace (bad input: exit 2)."""


class OutputBusy(OutputRefused):
    """An output that another process is writing now."""


# -- what may be replaced ------------------------------------------------------------------------------------
def protected_reason(path: Path, inputs=()) -> str | None:
    """Why ``path`` may never be replaced (``/``, ``$HOME``, the working directory or one of its parents, an
    input or a directory holding one), or None."""
    target = Path(path).resolve()
    if target == Path(target.anchor):
        return "it is the root directory"
    if target == Path.home().resolve():
        return "it is your home directory"
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        return "it is the working directory or holds it"
    for given in inputs:
        source = Path(given).resolve()
        if target == source or target in source.parents:
            return f"it is or holds the input {given}"
    return None


def write_manifest(directory: Path, command: str) -> None:
    """Record every entry now in ``directory`` as written by ``command`` (call it when the command has written
    them all)."""
    directory = Path(directory)
    entries = sorted(p.name for p in directory.iterdir() if p.name != MANIFEST)
    text = json.dumps({"written_by": command, "written_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                       "entries": entries}, indent=1)
    (directory / MANIFEST).write_text(text + "\n")


def foreign_entries(directory: Path) -> list[str]:
    """The entries of ``directory`` that no manifest of the tool lists (all of them without a manifest)."""
    directory = Path(directory)
    names = sorted(p.name for p in directory.iterdir())
    try:
        listed = set(json.loads((directory / MANIFEST).read_text())["entries"])
    except (OSError, ValueError, KeyError, TypeError):
        return names
    return [name for name in names if name != MANIFEST and name not in listed]


def check_replaceable(path: Path, what: str, inputs=(), own_file=None) -> None:
    """Raise :class:`OutputRefused` unless replacing ``path`` would delete only what the tool wrote: ``path``
    is absent, an empty directory, a directory whose every entry its manifest lists, or a file that
    ``own_file(path)`` recognises; and it is not protected (:func:`protected_reason`). ``what`` names the
    option (``--out``) in the message."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return
    reason = protected_reason(path, inputs)
    if reason:
        raise OutputRefused(f"{what} {path}: will not replace it, {reason}; choose a new directory")
    if path.is_symlink():
        raise OutputRefused(f"{what} {path} is a symbolic link; give the path itself")
    if path.is_dir():
        foreign = foreign_entries(path)
        if foreign:
            raise OutputRefused(f"{what} {path} holds {len(foreign)} entr{'y' if len(foreign) == 1 else 'ies'} "
                                f"this tool did not write (e.g. {foreign[0]!r}); it replaces only its own output: "
                                "choose another directory or empty this one yourself")
    elif own_file is None or not own_file(path):
        raise OutputRefused(f"{what} {path} exists and is not a file this command wrote; it replaces only its "
                            "own files: choose another name or remove it yourself")


def check_file_output(path: Path, force: bool, own_file, what: str = "--out") -> None:
    """An output file that exists is refused without ``force``, and with it unless ``own_file(path)`` says it
    is one of the command's own (:func:`check_replaceable`). Raises :class:`OutputRefused`."""
    path = Path(path)
    if path.exists() and not force:
        raise OutputRefused(f"{what} {path} exists; choose another name or give --force to replace it")
    check_replaceable(path, what, own_file=own_file)


def starts_with(path: Path, prefix: bytes) -> bool:
    """Whether the file at ``path`` begins with ``prefix`` (a recogniser for :func:`check_file_output`)."""
    with open(path, "rb") as fh:
        return fh.read(len(prefix)) == prefix


def remove_output(path: Path) -> None:
    """Delete an output that :func:`check_replaceable` accepted: the entries its manifest lists and the
    manifest, then the directory when nothing else is left (a file: the file). Nothing unlisted is touched."""
    path = Path(path)
    if not path.is_dir():
        path.unlink(missing_ok=True)
        return
    try:
        listed = json.loads((path / MANIFEST).read_text())["entries"]
    except (OSError, ValueError, KeyError, TypeError):
        listed = []
    for name in listed:
        entry = path / Path(name).name  # a name, never a path that leaves the directory
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        elif entry.exists() or entry.is_symlink():
            entry.unlink()
    (path / MANIFEST).unlink(missing_ok=True)
    path.rmdir()  # OSError when something unlisted appeared meanwhile: it stays


# -- one writer per output ---------------------------------------------------------------------------------------
def lock_path(path: Path) -> Path:
    """The lock file of output ``path``: ``.NAME.lock`` beside it (``path`` made absolute first)."""
    target = Path(os.path.abspath(path))
    return target.with_name(f".{target.name}.lock")


def missing_directories(directory: Path) -> list[Path]:
    """The ancestors of ``directory`` (itself included) that do not exist yet, deepest first."""
    missing = []
    for d in [directory, *directory.parents]:
        if d.exists():
            break
        missing.append(d)
    return missing


def holder(lock: Path) -> str:
    """Who holds ``lock``, as its file says ('process 123 on host, started ...'), or 'another process'."""
    try:
        info = json.loads(lock.read_text())
        return f"process {info['pid']} on {info['host']} ({info['command']}, since {info['since']})"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


def try_lock(lock: Path) -> int | None:
    """An open descriptor of ``lock`` holding its exclusive flock, or None when another process holds it.
    A lock file removed and made anew between open and flock is opened again (the flock must be on the file
    that is there now)."""
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        try:
            if os.fstat(fd).st_ino == os.stat(lock).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


@contextmanager
def writer_lock(path: Path, what: str = "--out"):
    """Hold the one writer lock of output ``path`` for the block; raises :class:`OutputBusy` at once when
    another process holds it. Directories made for the lock file are removed again with it when empty."""
    lock = lock_path(path)
    made = missing_directories(lock.parent)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        fd = try_lock(lock)
    except OSError as err:
        remove_empty(made)
        raise OutputRefused(f"{what} {path}: cannot write in {lock.parent} ({err.strerror or err}); choose a "
                            "writable place") from None
    if fd is None:
        remove_empty(made)
        raise OutputBusy(f"{what} {path} is being written by {holder(lock)}; wait for it to finish or choose "
                         f"another {what}")
    try:
        os.write(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                 "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])[:200],
                                 "since": time.strftime("%Y-%m-%d %H:%M:%S")}).encode())
    except OSError:
        pass  # a full disk: the lock holds without its note
    try:
        yield lock
    finally:
        lock.unlink(missing_ok=True)  # while still held: nobody can take the old file meanwhile
        os.close(fd)
        remove_empty(made)


def remove_empty(directories: list[Path]) -> None:
    """Remove each of ``directories`` (deepest first) that is empty; stop at the first that is not."""
    for d in directories:
        try:
            d.rmdir()
        except OSError:
            return
