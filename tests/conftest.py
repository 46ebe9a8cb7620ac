"""Shared fixtures and markers of the cross-validation suite (plain helpers are in ``tests/support/``).

Markers: ``yade`` (needs Debian's YADE), ``lammps`` (needs Debian's LAMMPS), ``slow`` (minutes; run in CI, deselect with -m "not slow"),
``full`` (full-size versions of the statistical checks; not run by default, select with -m full).
"""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.support import yade as support_yade  # noqa: E402
from tests.support.scenes import explicit_scene  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line("markers", "yade: needs Debian's YADE 2023.02a")
    config.addinivalue_line("markers", "lammps: needs Debian's LAMMPS (lmp); skipped with the reason without it")
    config.addinivalue_line("markers", "slow: takes minutes")
    config.addinivalue_line("markers", "full: full-size statistical check, selected explicitly with -m full")


def pytest_collection_modifyitems(config, items):
    if "full" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="full-size check: select with -m full")
    for item in items:
        if "full" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def make_scene():
    """:func:`tests.support.scenes.explicit_scene`."""
    return explicit_scene


@pytest.fixture(scope="module")
def yade():
    """YADE imported as a module, or the test is skipped where YADE is not installed."""
    support_yade.require()
    from tests.support.yade_runs import yade_or_none
    module = yade_or_none()
    if module is None:
        pytest.skip("YADE is installed but does not import")
    return module
