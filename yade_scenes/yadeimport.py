"""Import YADE as a plain Python module (no launcher, no network servers).

Debian's ``yade`` launcher always opens a TCP Python prompt and an XMLRPC server on 0.0.0.0; importing the
``yade`` package from ``/usr/bin/python3`` does not. The package lives outside ``sys.path``
(``/usr/lib/<triplet>/yade-double/py``; the dist-packages symlink is dangling), and OpenMP takes every core
unless ``OMP_NUM_THREADS`` is set *before* the import, so both are handled here. At import YADE also makes a
``yade-XXXXXX`` folder in the temporary directory and never removes it; here it goes into a folder of this
process's own, removed at exit.
"""
from __future__ import annotations

import atexit
import glob
import os
import shutil
import sys
import tempfile
from contextlib import contextmanager

DEFAULT_PY_DIRS = ("/usr/lib/x86_64-linux-gnu/yade-double/py",)


class YadeNotFound(ImportError):
    """YADE's Python package could not be located or imported."""


def find_py_dir() -> str:
    """Directory holding YADE's ``yade`` package: ``$YADE_PY_DIR``, Debian's double build, or any
    ``/usr/lib/*/yade*/py``."""
    candidates = [os.environ.get("YADE_PY_DIR", "")] + list(DEFAULT_PY_DIRS)
    candidates += sorted(glob.glob("/usr/lib/*/yade-double/py")) + sorted(glob.glob("/usr/lib/*/yade*/py"))
    for path in candidates:
        if path and os.path.isfile(os.path.join(path, "yade", "__init__.py")):
            return path
    raise YadeNotFound("YADE's Python package was not found (install Debian's 'yade' package, "
                       "or set YADE_PY_DIR to the directory that holds yade/__init__.py)")


def import_yade(threads: int = 1):
    """Import and return the ``yade`` package in module mode with ``threads`` OpenMP threads.

    Must run before anything else imports yade in this process; the thread count is fixed at import.
    """
    if "yade" in sys.modules:
        return sys.modules["yade"]
    os.environ["OMP_NUM_THREADS"] = str(int(threads))
    path = find_py_dir()
    if path not in sys.path:
        sys.path.insert(0, path)
    import warnings
    with warnings.catch_warnings(), yade_temporary_folder():
        # YADE 2023.02a's own modules have invalid escape sequences in docstrings
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", SyntaxWarning)
        import yade  # noqa: E402  (the path is only known now)
        import yade.utils  # noqa: F401
    return yade


@contextmanager
def yade_temporary_folder():
    """While YADE is imported, ``TMPDIR`` names a new folder that is removed when this process exits: YADE's
    Omega makes its ``yade-XXXXXX`` folder there at import (and would leave it in /tmp for every run)."""
    before = os.environ.get("TMPDIR")
    own = tempfile.mkdtemp(prefix="yade-scenes-")
    atexit.register(shutil.rmtree, own, True)
    os.environ["TMPDIR"] = own
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = before


def yade_version(yade_module) -> str:
    """``yade.config.version``, e.g. '2023.02a'."""
    import yade.config
    return str(yade.config.version)


def vector3(yade_module):
    """YADE's Vector3 class (``yade.minieigenHP.Vector3``)."""
    import yade.minieigenHP
    return yade.minieigenHP.Vector3
