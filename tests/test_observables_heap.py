"""Heap angle (compare.observables.heap), highest-disc surface, on synthetic piles of known slope, and its symmetries.

The material surface, saltating discs and the run-level estimators are tested in test_observables_surface.py.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from compare.observables import heap

W = 3.0
BIN = 0.3


def pile(surface, width=W, a=0.1, spacing=0.02, depth=4, seed=0):
    """Discs whose tops lie on y = surface(x) (dense, x every ``spacing``), with ``depth`` layers below.

    Returns pos (N, 2), radius (N,). The layers below have tops strictly under the surface.
    """
    rng = np.random.default_rng(seed)
    x = np.arange(a, width - a + 1e-12, spacing)
    radius = rng.uniform(0.6 * a, 1.4 * a, len(x))
    top = np.column_stack([x, surface(x) - radius])
    below = [np.column_stack([x, surface(x) - (2 * layer + 1) * a - a]) for layer in range(1, depth + 1)]
    pos = np.vstack([top] + below)
    return pos, np.concatenate([radius] + [np.full(len(x), a)] * depth)


def tilted_angle(pos, radius, x_left, x_right, bin_width, rising="right"):
    """θ of the highest-disc profile of one configuration, tilted fit."""
    return heap.tilted_angle_of(*heap.highest_profile(pos, radius, x_left, x_right, bin_width), rising)


def peaked_angle(pos, radius, x_left, x_right, bin_width):
    """θ of the highest-disc profile of one configuration, peaked fit."""
    x, h = heap.highest_profile(pos, radius, x_left, x_right, bin_width)
    return heap.peaked_angle_of(x, h, 0.5 * (x_left + x_right))


def tilted(deg, width=W):
    return lambda x: 2.0 + math.tan(math.radians(deg)) * x


def triangle(deg, width=W):
    return lambda x: 2.0 + math.tan(math.radians(deg)) * (0.5 * width - np.abs(x - 0.5 * width))


def scene(kind="tilted", v_left=-0.2, v_right=0.2):
    return {"observables": {"heap": kind, "bin_width": BIN, "surface": "highest", "packing_fraction": 0.82},
            "walls": {"left": {"motion": "velocity", "velocity": [0.0, v_left]},
                      "right": {"motion": "velocity", "velocity": [0.0, v_right]},
                      "bottom": {"motion": "fixed"}}}


def wall_pos(width=W):
    return np.array([[0.0, 0.0], [width, 0.0], [0.0, 0.0]])


@pytest.mark.parametrize("deg", [20.0, -20.0, 5.0])
def test_tilted_angle_recovers_known_slope(deg):
    pos, radius = pile(tilted(deg))
    assert tilted_angle(pos, radius, 0.0, W, BIN, "right") == pytest.approx(deg, abs=0.5)


def test_tilted_angle_of_polydisperse_stack_on_20_degree_line():
    rng = np.random.default_rng(3)
    x = np.sort(rng.uniform(0.1, W - 0.1, 400))
    radius = rng.uniform(0.06, 0.14, len(x))
    pos = np.column_stack([x, 1.0 + math.tan(math.radians(20)) * x - radius])
    assert tilted_angle(pos, radius, 0.0, W, BIN) == pytest.approx(20.0, abs=0.5)


def test_tilted_sign_follows_rising_wall():
    pos, radius = pile(tilted(20.0))
    assert tilted_angle(pos, radius, 0.0, W, BIN, "left") == pytest.approx(-20.0, abs=0.5)
    assert heap.heap_angle(pos, radius, wall_pos(), scene()) == pytest.approx(20.0, abs=0.5)
    flipped = scene(v_left=0.2, v_right=-0.2)
    assert heap.rising_wall(flipped) == "left"
    assert heap.heap_angle(pos, radius, wall_pos(), flipped) == pytest.approx(-20.0, abs=0.5)


@pytest.mark.parametrize("width", [3.0, 10.0])
def test_peaked_angle_of_symmetric_heap(width):
    pos, radius = pile(triangle(15.0, width), width)
    assert peaked_angle(pos, radius, 0.0, width, BIN) == pytest.approx(15.0, abs=0.5)
    assert heap.heap_angle(pos, radius, wall_pos(width), scene("peaked")) == pytest.approx(15.0, abs=0.5)


def test_peaked_angle_of_inverted_heap_is_negative():
    pos, radius = pile(triangle(-15.0))
    assert peaked_angle(pos, radius, 0.0, W, BIN) == pytest.approx(-15.0, abs=0.5)


def test_flat_pile_has_zero_angle_both_ways():
    pos, radius = pile(tilted(0.0))
    assert tilted_angle(pos, radius, 0.0, W, BIN) == pytest.approx(0.0, abs=1e-9)
    assert peaked_angle(pos, radius, 0.0, W, BIN) == pytest.approx(0.0, abs=1e-9)


def test_wall_columns_are_ignored():
    pos, radius = pile(tilted(20.0))
    tall = np.array([[0.05, 50.0], [W - 0.05, 80.0]])  # a disc stuck high on each wall
    pos2, radius2 = np.vstack([pos, tall]), np.concatenate([radius, [0.05, 0.05]])
    assert tilted_angle(pos2, radius2, 0.0, W, BIN) == pytest.approx(
        tilted_angle(pos, radius, 0.0, W, BIN), abs=1e-12)


# --- property tests --------------------------------------------------------------------------------------

def random_pile(seed, n):
    """A random pile: n discs with centres in the interior of each column (away from bin edges)."""
    rng = np.random.default_rng(seed)
    k = np.concatenate([np.arange(10), rng.integers(0, 10, n)])  # every column holds a disc
    x = BIN * (k + rng.uniform(0.02, 0.98, len(k)))
    radius = rng.uniform(0.05, 0.15, len(k))
    y = rng.uniform(0.0, 3.0, len(k)) + 0.4 * x
    return np.column_stack([x, y]), radius


piles = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 60))


@settings(max_examples=40, deadline=None)
@given(piles, st.floats(-50.0, 50.0))
def test_angles_invariant_under_vertical_translation(p, shift):
    pos, radius = random_pile(*p)
    moved = pos + np.array([0.0, shift])
    for f in (tilted_angle, peaked_angle):
        assert f(moved, radius, 0.0, W, BIN) == pytest.approx(f(pos, radius, 0.0, W, BIN), abs=1e-6)


@settings(max_examples=40, deadline=None)
@given(piles, st.integers(0, 2**31 - 1), st.integers(1, 40))
def test_angles_invariant_under_discs_added_below_surface(p, seed, n_new):
    pos, radius = random_pile(*p)
    centres, h = heap.highest_profile(pos, radius, 0.0, W, BIN)
    rng = np.random.default_rng(seed)
    col = rng.integers(0, 10, n_new)  # includes the wall columns, which are dropped anyway
    x = BIN * (col + rng.uniform(0.02, 0.98, n_new))
    a = rng.uniform(0.05, 0.15, n_new)
    surface = np.full(10, np.inf)  # wall columns: any height
    surface[np.rint(centres / BIN - 0.5).astype(int)] = h
    y = surface[col] - a - rng.uniform(0.0, 2.0, n_new)
    y = np.where(np.isfinite(y), y, 100.0)
    pos2, radius2 = np.vstack([pos, np.column_stack([x, y])]), np.concatenate([radius, a])
    for f in (tilted_angle, peaked_angle):
        assert f(pos2, radius2, 0.0, W, BIN) == pytest.approx(f(pos, radius, 0.0, W, BIN), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(piles)
def test_tilted_angle_under_mirror(p):
    pos, radius = random_pile(*p)
    mirrored = np.column_stack([W - pos[:, 0], pos[:, 1]])
    theta = tilted_angle(pos, radius, 0.0, W, BIN, "right")
    assert tilted_angle(mirrored, radius, 0.0, W, BIN, "right") == pytest.approx(-theta, abs=1e-6)
    assert tilted_angle(mirrored, radius, 0.0, W, BIN, "left") == pytest.approx(theta, abs=1e-6)
    assert peaked_angle(mirrored, radius, 0.0, W, BIN) == pytest.approx(
        peaked_angle(pos, radius, 0.0, W, BIN), abs=1e-6)
