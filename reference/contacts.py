"""Contact detection: a Verlet neighbour list with a skin, built with a KD-tree in O(N log N) time, O(N) memory.

Candidate pairs (i < j) are those with |R_i - R_j| < a_i + a_j + skin when the list is built; the list stays
valid while no disc has moved more than skin/2 since, so no contact can appear unseen between rebuilds.
Pair histories (the shear displacement ds) are carried across rebuilds by matching pair keys i*N + j.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class NeighbourList:
    """Candidate particle pairs with a skin, rebuilt only when needed.

    Attributes: ``i``, ``j`` (M,) int arrays with i < j; ``keys`` (M,) sorted int64 pair keys.
    """

    def __init__(self, radius: np.ndarray, skin: float):
        self.radius = np.asarray(radius, float)
        self.skin = float(skin)
        self.n = len(self.radius)
        self.reach = 2 * self.radius.max() + self.skin
        self.i = self.j = self.keys = np.zeros(0, np.int64)
        self.pos_at_build = None
        self.builds = 0

    def stale(self, pos: np.ndarray, shift: np.ndarray | None = None) -> bool:
        """True when the list must be (re)built for ``pos`` (N, 2): never built, or a disc moved more than
        skin/2 since. ``shift`` (N, 2): the shift (x offset, 0) of each disc that the list was built with (None:
        none); adding 0 to y leaves each squared displacement as it is."""
        if self.pos_at_build is None:
            return True
        moved = (pos if shift is None else pos + shift) - self.pos_at_build
        squares = moved * moved
        return not (squares[:, 0] + squares[:, 1]).max() < (0.5 * self.skin) ** 2  # NaN: stale

    def build(self, pos: np.ndarray) -> None:
        # an unbalanced, non-compacted tree is built in about a third of the time; the pairs within reach are the same
        pairs = cKDTree(pos, balanced_tree=False, compact_nodes=False).query_pairs(self.reach, output_type="ndarray")
        i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
        x, y = pos[:, 0].copy(), pos[:, 1].copy()  # 1-D gathers from contiguous columns: several times faster
        dx, dy = x.take(i) - x.take(j), y.take(i) - y.take(j)
        near = dx * dx + dy * dy < (self.radius.take(i) + self.radius.take(j) + self.skin) ** 2
        keys = np.sort(i[near] * self.n + j[near], kind="stable")  # distinct keys: any sort gives this order
        self.i, self.j, self.keys = keys // self.n, keys % self.n, keys
        self.pos_at_build = pos.copy()
        self.builds += 1

    def carry(self, old_keys: np.ndarray, old_values: np.ndarray) -> np.ndarray:
        """Map per-pair values (e.g. ds) from an older list onto this one; new pairs get 0. Shape (M, ...), the
        trailing shape that of ``old_values``."""
        out = np.zeros((len(self.keys), *old_values.shape[1:]))
        if len(old_keys) and len(self.keys):
            where = np.searchsorted(old_keys, self.keys).clip(max=len(old_keys) - 1)
            found = old_keys[where] == self.keys
            out[found] = old_values[where[found]]
        return out
