"""Flow observables (compare.observables.flow) on constructed convection rolls."""
import math

import numpy as np
import pytest

from compare.observables import flow

W, H = 10.0, 4.0


def grid(nx=200, ny=80):
    """Disc centres on a fine midpoint grid over the box [0, W] × [0, H], (nx·ny, 2)."""
    x = (np.arange(nx) + 0.5) * W / nx
    y = (np.arange(ny) + 0.5) * H / ny
    xx, yy = np.meshgrid(x, y)
    return np.column_stack([xx.ravel(), yy.ravel()])


def rolls(pos, sign=1.0, n_rolls=2):
    """Velocity (N, 2) of the stream function ψ = sign · sin(n π x / W) sin(π y / H).

    n_rolls = 2, sign = +1: down along both walls, up in the centre (the paper's rolls).
    """
    x, y = pos[:, 0], pos[:, 1]
    k = n_rolls * math.pi / W
    u = sign * math.pi / H * np.sin(k * x) * np.cos(math.pi * y / H)
    v = -sign * k * np.cos(k * x) * np.sin(math.pi * y / H)
    return np.column_stack([u, v])


def moved(pos, vel, elapsed):
    return pos + vel * elapsed


def test_paper_rolls_go_down_at_walls():
    pos = grid()
    result = flow.band_flow(pos, moved(pos, rolls(pos), 0.01), 0.01, 0.0, W, band=0.4)
    assert result.direction == flow.DOWN_AT_WALLS
    assert result.v_left < 0 and result.v_right < 0 and result.v_centre > 0
    # mean of v over x in [0, b], y in [0, H]: −(2/π) sin(k b) / b
    k, b = 2 * math.pi / W, 0.4
    expected = -(2 / math.pi) * math.sin(k * b) / b
    assert result.v_left == pytest.approx(expected, rel=0.01)
    assert result.v_right == pytest.approx(expected, rel=0.01)
    # centre band |x − W/2| < b/2: +(2/π) · 2 sin(k b/2) / b
    assert result.v_centre == pytest.approx((2 / math.pi) * 2 * math.sin(k * b / 2) / b, rel=0.01)
    assert result.n_centre == 8 * 80
    assert result.flux_left == pytest.approx(result.v_left * result.n_left / b)
    assert result.n_left == result.n_right == 8 * 80


def test_reversed_rolls_go_up_at_walls():
    pos = grid()
    result = flow.band_flow(pos, moved(pos, rolls(pos, -1.0), 0.01), 0.01, 0.0, W, band=0.4)
    assert result.direction == flow.UP_AT_WALLS
    assert result.flux_left > 0 and result.flux_right > 0


def test_single_roll_is_no_wall_convection():
    pos = grid()
    result = flow.band_flow(pos, moved(pos, rolls(pos, 1.0, n_rolls=1), 0.01), 0.01, 0.0, W, band=0.4)
    assert result.v_left < 0 < result.v_right
    assert result.direction == flow.NONE


def test_noise_without_drift_is_no_convection():
    pos = grid(50, 20)
    rng = np.random.default_rng(0)
    result = flow.band_flow(pos, pos + rng.normal(0, 0.01, pos.shape), 1.0, 0.0, W, band=1.0)
    assert result.direction == flow.NONE


def test_direction_rule():
    assert flow.convection_direction(-1.0, 1.0, -1.0) == flow.DOWN_AT_WALLS
    assert flow.convection_direction(1.0, -1.0, 1.0) == flow.UP_AT_WALLS
    assert flow.convection_direction(-1.0, 1.0, -1.0, 0.1, 0.1, 0.6) == flow.NONE  # right wall not significant
    assert flow.convection_direction(-1.0, 1.0, -1.0, 0.1, 0.1, 0.6, min_z=1.0) == flow.DOWN_AT_WALLS


def test_bands_are_measured_from_the_walls():
    x = np.array([0.1, 0.39, 0.41, 4.9, 5.0, 5.3, 9.59, 9.61, 9.9])
    masks = flow.band_masks(x, 0.0, W, 0.4)
    assert list(np.flatnonzero(masks["left"])) == [0, 1]
    assert list(np.flatnonzero(masks["centre"])) == [3, 4]
    assert list(np.flatnonzero(masks["right"])) == [7, 8]


def test_snapshot_flow_over_k_cycles():
    """Snapshots every cycle; discs drift with the rolls; the plate oscillation cancels over whole cycles."""
    f, dt, n_snap = 20.0, 5e-5, 17
    pos0 = grid(100, 40)
    vel = rolls(pos0)
    snap_step = np.arange(n_snap) * 1000
    elapsed = snap_step * dt
    snap_pos = np.array([moved(pos0, vel, s) for s in elapsed])
    snap_pos[:, :, 1] += 0.19 * np.sin(2 * np.pi * f * elapsed)[:, None]  # in phase with the plate: 0 each cycle
    series = {"snap_step": snap_step, "snap_pos": snap_pos, "radius": np.full(len(pos0), 0.1),
              "wall_pos": np.tile([[0.0, 0.0], [W, 0.0], [0.0, 0.0]], (5, 1, 1))}
    result = flow.snapshot_flow(series, dt, f, k_cycles=15)
    assert result.elapsed == pytest.approx(15 / f)
    assert result.band == pytest.approx(0.4)
    assert result.direction == flow.DOWN_AT_WALLS
    direct = flow.band_flow(snap_pos[1], snap_pos[16], 15 / f, 0.0, W, 0.4)
    assert result.v_left == pytest.approx(direct.v_left)
    assert flow.snapshot_pair(snap_step, 15000) == (1, 16)
    assert flow.snapshot_pair(snap_step, 3000, end=5) == (2, 5)
    with pytest.raises(ValueError):
        flow.snapshot_pair(snap_step, 17000)
    assert flow.steps_per_cycle(f, dt) == 1000
    with pytest.raises(ValueError):
        flow.steps_per_cycle(30.0, dt)


def test_displacements_are_end_minus_start():
    a = np.array([[0.0, 1.0], [2.0, 3.0]])
    b = np.array([[0.5, 0.0], [2.0, 4.0]])
    assert np.array_equal(flow.displacements(a, b), [[0.5, -1.0], [0.0, 1.0]])
