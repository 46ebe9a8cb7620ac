"""Is Debian's YADE here? One answer for every test, from the project's own finder
(:func:`yade_scenes.yadeimport.find_py_dir`: ``$YADE_PY_DIR``, else ``/usr/lib/*/yade*/py``)."""
from __future__ import annotations

from functools import lru_cache

import pytest

from yade_scenes.yadeimport import YadeNotFound, find_py_dir

REASON = "YADE is not installed"


@lru_cache(maxsize=None)
def py_dir() -> str | None:
    """The directory that holds YADE's ``yade`` package, or None where YADE is not installed."""
    try:
        return find_py_dir()
    except YadeNotFound:
        return None


def available() -> bool:
    return py_dir() is not None


def require() -> None:
    """Skip the calling test (or fixture) where YADE is not installed."""
    if not available():
        pytest.skip(REASON)


needs_yade = pytest.mark.skipif(not available(), reason=REASON)
