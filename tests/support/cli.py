"""The project's command lines run as a user runs them: ``/usr/bin/python3 -m <module> ARGS``."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PYTHON = "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable


def python_m(module: str, *args) -> list[str]:
    """The argument list of ``PYTHON -m module ARGS`` (arguments turned into strings), e.g. for ``Popen``."""
    return [PYTHON, "-m", module, *map(str, args)]


def environment(env: dict | None = None) -> dict:
    """This process's environment with ``PYTHONPATH`` = the repository root, updated by ``env``."""
    return {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}


def run_module(module: str, *args, env: dict | None = None, timeout: float | None = 300, cwd=ROOT,
               **kwargs) -> subprocess.CompletedProcess:
    """Run ``PYTHON -m module ARGS`` in ``cwd`` (default the repository root) and wait for it.

    ``env``: variables added to the environment of :func:`environment`; stdout and stderr are captured as
    text; ``kwargs`` go to :func:`subprocess.run` (``input=...``)."""
    return subprocess.run(python_m(module, *args), cwd=cwd, env=environment(env), capture_output=True, text=True,
                          timeout=timeout, **kwargs)
