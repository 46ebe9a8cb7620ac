"""Scenes that several test modules build: an explicit particle list, and the tier-1 box."""
from __future__ import annotations

from reference.scenes import apply_overrides, resolve

# The tier-1 box (30 discs, a moving sidewall and a vibrating plate, contacts opening and closing), shared by
# the tier-1, the YADE resume and the Lee-hook tests.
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


def explicit_scene(pos, radius, vel=None, width=3.0, **overrides):
    """A resolved scene with an explicit particle list (``particles.mean`` the discs' mean); ``overrides`` are
    dotted keys (``contact.side.mu``). The ``make_scene`` fixture of conftest.py."""
    raw = {"name": "test", "box": {"width": width, "n": len(radius)},
           "particles": {"radii": "explicit", "pos": [list(map(float, p)) for p in pos],
                         "radius": [float(a) for a in radius], "min": min(radius), "max": max(radius),
                         "mean": float(sum(radius) / len(radius)),
                         "vel": [list(map(float, v)) for v in vel] if vel is not None else []},
           "packing": {"as_given": "a test's initial condition"}}
    return resolve(apply_overrides(raw, overrides))
