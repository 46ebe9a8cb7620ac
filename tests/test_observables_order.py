"""Bond-orientational order (compare.observables.order) on lattices with known order."""
import math

import numpy as np
import pytest

from compare.observables import order

A = 0.1  # disc radius, cm


def rotate(pos, angle):
    c, s = math.cos(angle), math.sin(angle)
    return pos @ np.array([[c, s], [-s, c]])


def square(n=20, spacing=2 * A):
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    return spacing * np.column_stack([i.ravel(), j.ravel()]).astype(float)


def hexagonal(n=20, spacing=2 * A):
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    x = spacing * (i + 0.5 * (j % 2))
    y = spacing * math.sqrt(3) / 2 * j
    return np.column_stack([x.ravel(), y.ravel()])


def radii(pos):
    return np.full(len(pos), A)


@pytest.mark.parametrize("angle", [0.0, 0.37])
def test_hexagonal_lattice_has_psi6_one(angle):
    pos = rotate(hexagonal(), angle)
    assert order.bond_order(pos, radii(pos), 6) == pytest.approx(1.0, abs=1e-9)
    assert order.bond_order(pos, radii(pos), 4) < 0.3
    per_disc = order.bond_order_per_disc(pos, radii(pos), 4)
    interior = order.neighbour_counts(order.close_pairs(pos, radii(pos)), len(pos)) == 6
    assert interior.sum() > 250
    assert np.allclose(per_disc[interior], 0.0, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1.1])
def test_square_lattice_has_psi4_one_and_low_psi6(angle):
    pos = rotate(square(), angle)
    assert order.bond_order(pos, radii(pos), 4) == pytest.approx(1.0, abs=1e-9)
    assert order.bond_order(pos, radii(pos), 6) < 0.15
    per_disc6 = order.bond_order_per_disc(pos, radii(pos), 6)
    interior = order.neighbour_counts(order.close_pairs(pos, radii(pos)), len(pos)) == 4
    assert np.allclose(per_disc6[interior], 0.0, atol=1e-9)


def test_jittered_lattices_keep_their_order():
    rng = np.random.default_rng(0)
    hexa = hexagonal() + rng.normal(0, 0.01 * A, (400, 2))
    sq = square(spacing=2.02 * A) + rng.normal(0, 0.01 * A, (400, 2))
    assert order.bond_order(hexa, radii(hexa), 6) > 0.95
    assert order.bond_order(sq, radii(sq), 4) > 0.95
    assert order.bond_order(sq, radii(sq), 6) < 0.3


def test_random_gas_has_low_order():
    pos = np.random.default_rng(1).uniform(0, 4.0, (400, 2))
    psi = order.order_parameters(pos, radii(pos))
    assert psi["psi6"] < 0.7 and psi["psi4"] < 0.7


def test_neighbour_rule_uses_sum_of_radii_times_factor():
    pos = np.array([[0.0, 0.0], [0.105 * 2 * 1.0, 0.0], [10.0, 0.0], [10.0 + 1.15 * 0.25, 0.0]])
    radius = np.array([0.1, 0.1, 0.1, 0.15])
    pairs = order.close_pairs(pos, radius)
    assert [tuple(p) for p in pairs] == [(0, 1)]  # 1.05 (a+b) counts, 1.15 (a+b) does not
    assert len(order.close_pairs(pos, radius, factor=1.2)) == 2


def test_discs_with_fewer_than_two_neighbours_are_left_out():
    pos = np.array([[0.0, 0.0], [0.2, 0.0], [5.0, 5.0]])
    per_disc = order.bond_order_per_disc(pos, np.full(3, A), 6)
    assert np.all(np.isnan(per_disc))
    assert math.isnan(order.bond_order(pos, np.full(3, A), 6))
    three = np.array([[0.0, 0.0], [0.2, 0.0], [0.4, 0.0]])  # a chain: the middle disc has bonds 0 and π
    per_disc = order.bond_order_per_disc(three, np.full(3, A), 6)
    assert np.isnan(per_disc[0]) and per_disc[1] == pytest.approx(1.0) and np.isnan(per_disc[2])


def test_contact_number_of_square_lattice():
    n = 20
    pos = square(n, spacing=1.99 * A)  # slight overlap: contacts with the 4 lattice neighbours only
    assert order.contact_number(pos, radii(pos)) == pytest.approx(4.0 * (n - 1) / n)
    loose = square(n, spacing=2.01 * A)  # no overlap: neighbours for ψ, but no contacts
    assert order.contact_number(loose, radii(loose)) == 0.0
    assert order.bond_order(loose, radii(loose), 4) == pytest.approx(1.0)
