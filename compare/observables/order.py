"""Packing order of a configuration: bond-orientational ψ4, ψ6 and the contact number.

Neighbours are the pairs of discs with centre distance |r_ij| < factor (a_i + a_j), factor = 1.1 (touching
discs and near-contacts; walls are not neighbours). For disc i with n_i neighbours at bond angles θ_ij,
ψ_k(i) = |(1/n_i) Σ_j exp(i k θ_ij)|; the global ψ_k is the mean of ψ_k(i) over the discs with at least
``min_neighbours`` = 2 neighbours. ψ6 = 1 for a hexagonal packing, ψ4 = 1 for a square one (and ψ6 = 0 in the
bulk of a square one). The contact number is the mean number of particle–particle contacts (overlap > 0)
per disc, 2 × contacts / N, as in the ``coordination`` series. Uses scipy.spatial.cKDTree (O(N) pairs).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

NEIGHBOUR_FACTOR = 1.1


def close_pairs(pos: np.ndarray, radius: np.ndarray, factor: float = NEIGHBOUR_FACTOR) -> np.ndarray:
    """Pairs (P, 2) of disc indices i < j with |r_i − r_j| < factor (a_i + a_j); pos (N, 2), radius (N,) cm."""
    pos, radius = np.asarray(pos, float), np.asarray(radius, float)
    if len(pos) < 2:
        return np.zeros((0, 2), np.int64)
    pairs = cKDTree(pos).query_pairs(2.0 * factor * float(radius.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), np.int64)
    dist = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    return pairs[dist < factor * (radius[pairs[:, 0]] + radius[pairs[:, 1]])]


def neighbour_counts(pairs: np.ndarray, n: int) -> np.ndarray:
    """Number of neighbours (N,) of each of n discs, for pairs (P, 2)."""
    return np.bincount(pairs.ravel(), minlength=n)


def bond_order_per_disc(pos: np.ndarray, radius: np.ndarray, k: int, factor: float = NEIGHBOUR_FACTOR,
                        min_neighbours: int = 2) -> np.ndarray:
    """ψ_k(i) (N,) in [0, 1] of each disc; NaN for discs with fewer than ``min_neighbours`` neighbours."""
    pos = np.asarray(pos, float)
    n = len(pos)
    pairs = close_pairs(pos, radius, factor)
    bond = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    phasor = np.exp(1j * k * np.arctan2(bond[:, 1], bond[:, 0]))  # angle of j seen from i
    total = np.zeros(n, complex)
    np.add.at(total, pairs[:, 0], phasor)
    np.add.at(total, pairs[:, 1], phasor * (-1) ** k)  # the bond seen from j is rotated by π
    count = neighbour_counts(pairs, n)
    out = np.full(n, np.nan)
    ok = count >= min_neighbours
    out[ok] = np.abs(total[ok]) / count[ok]
    return out


def bond_order(pos: np.ndarray, radius: np.ndarray, k: int, factor: float = NEIGHBOUR_FACTOR,
               min_neighbours: int = 2) -> float:
    """Global ψ_k in [0, 1]: mean of ψ_k(i) over the discs with at least ``min_neighbours`` neighbours."""
    per_disc = bond_order_per_disc(pos, radius, k, factor, min_neighbours)
    ok = np.isfinite(per_disc)
    return float(per_disc[ok].mean()) if ok.any() else math.nan


def contact_number(pos: np.ndarray, radius: np.ndarray) -> float:
    """Mean particle–particle contacts per disc, 2 × (pairs with overlap > 0) / N."""
    return 2.0 * len(close_pairs(pos, radius, 1.0)) / len(pos)


def order_parameters(pos: np.ndarray, radius: np.ndarray, factor: float = NEIGHBOUR_FACTOR) -> dict:
    """{'psi4', 'psi6', 'contact_number'} of one configuration, pos (N, 2), radius (N,) cm."""
    return {"psi4": bond_order(pos, radius, 4, factor), "psi6": bond_order(pos, radius, 6, factor),
            "contact_number": contact_number(pos, radius)}
