"""Shared fixtures and markers of the cross-validation suite.

Markers: ``yade`` (needs Debian's YADE), ``slow`` (minutes; run in CI, deselect with -m "not slow"),
``full`` (full-size versions of the statistical checks; not run by default, select with -m full).
"""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from reference.scenes import apply_overrides, resolve  # noqa: E402


# The tier-1 box (30 discs, a moving sidewall and a vibrating plate, contacts opening and closing), shared by
# the tier-1 and the YADE resume tests.
TIER1_BOX = """
name = "tier1-box"
description = "tier-1 box: 30 discs, right wall up at 2 cm/s, bottom plate A = 0.1 cm at 20 Hz"
[box]
width = 1.2
n = 30
[walls.right]
motion = "velocity"
velocity = [0.0, 2.0]
[walls.bottom]
motion = "sine"
amplitude = [0.0, 0.1]
frequency = 20.0
[run]
steps = 2000
sample_every = 10
snapshot_every = 100
"""


def pytest_configure(config):
    config.addinivalue_line("markers", "yade: needs Debian's YADE 2023.02a")
    config.addinivalue_line("markers", "slow: takes minutes")
    config.addinivalue_line("markers", "full: full-size statistical check, selected explicitly with -m full")


def pytest_collection_modifyitems(config, items):
    if "full" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="full-size check: select with -m full")
    for item in items:
        if "full" in item.keywords:
            item.add_marker(skip)


def explicit_scene(pos, radius, vel=None, width=3.0, **overrides):
    """A resolved scene with an explicit particle list; ``overrides`` are dotted keys (``contact.side.mu``)."""
    raw = {"name": "test", "box": {"width": width, "n": len(radius)},
           "particles": {"radii": "explicit", "pos": [list(map(float, p)) for p in pos],
                         "radius": [float(a) for a in radius], "min": min(radius), "max": max(radius),
                         "mean": float(sum(radius) / len(radius)),
                         "vel": [list(map(float, v)) for v in vel] if vel is not None else []},
           "packing": {"as_given": "a test's initial condition"}}
    return resolve(apply_overrides(raw, overrides))


@pytest.fixture
def make_scene():
    return explicit_scene


@pytest.fixture(scope="module")
def yade():
    """YADE imported as a module, or the test is skipped where YADE is not installed."""
    from yade_scenes.testing import yade_or_none
    module = yade_or_none()
    if module is None:
        pytest.skip("YADE is not installed")
    return module
