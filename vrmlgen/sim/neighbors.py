"""Neighbour search: the pairs of agents closer than a radius, and the (agent, obstacle) pairs within
reach.

Both agent searches return the pairs `i < j` sorted by (i, j), with their offsets `p_j - p_i` and squared
distances, and keep a pair when the same numpy expression says `|p_j - p_i|² <= radius²`, so the
engine gets bit-identical results from either.
"""

from __future__ import annotations

import numpy as np

ALL_PAIRS_LIMIT = 64  # up to this many points, testing every pair beats building a tree


def _keep_within(points, i, j, radius):
    delta = points[j] - points[i]
    dist2 = np.einsum("ij,ij->i", delta, delta)
    keep = np.flatnonzero(dist2 <= radius * radius)
    return i[keep], j[keep], delta[keep], dist2[keep]


class AllPairs:
    """Test every pair: O(N²), fastest for a handful of agents."""

    def __init__(self):
        self._triu: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def candidates(self, points: np.ndarray, radius: float):
        """(i, j): every pair, keys `i·N + j` ascending (the same arrays for every call at one N)."""
        n = len(points)
        if n not in self._triu:
            self._triu[n] = np.triu_indices(n, 1)
        return self._triu[n]

    def pairs(self, points: np.ndarray, radius: float):
        return _keep_within(points, *self.candidates(points, radius), radius)


class KDTreePairs:
    """SciPy's cKDTree with a Verlet skin, then the same exact test and order as AllPairs.

    The tree is queried with `radius + skin` and the candidates are reused, filtered exactly, until
    some point has moved more than `skin / 2`: until then the candidates still hold every pair."""

    def __init__(self, skin: float = 1.5):
        self.skin = skin
        self._built = None  # (points at build, radius, candidate i, candidate j)

    def candidates(self, points: np.ndarray, radius: float):
        """(i, j): pairs that hold every pair of `points` within `radius`, keys `i·N + j` ascending;
        the same arrays until the list is built again."""
        built = self._built
        if built is None or built[1] != radius or moved_beyond(points, built[0], self.skin / 2):
            built = self._built = (points.copy(), radius, *pairs_near(points, radius + self.skin))
        return built[2], built[3]

    def pairs(self, points: np.ndarray, radius: float):
        return _keep_within(points, *self.candidates(points, radius), radius)


def pairs_near(points, radius):
    """(i, j): the pairs of `points` within `radius` (a hair more, never fewer), keys `i·N + j` ascending (SciPy's cKDTree)."""
    from scipy.spatial import cKDTree

    n = len(points)
    found = cKDTree(points).query_pairs(radius * (1 + 1e-9) + 1e-12, output_type="ndarray")
    key = np.sort(np.minimum(found[:, 0], found[:, 1]) * n + np.maximum(found[:, 0], found[:, 1]))
    return key // n, key % n


def moved_beyond(points, before, limit, *others) -> bool:
    """Whether the points have moved farther than `limit` since `before` (added to the farthest of
    the `others`' displacements)."""
    if points.shape != before.shape:
        return True
    for shift in others:
        limit -= np.sqrt(np.einsum("ij,ij->i", shift, shift).max(initial=0.0))
    step = points - before
    return bool(limit < 0 or np.einsum("ij,ij->i", step, step).max(initial=0.0) > limit * limit)


class NearObstacles:
    """The (agent, obstacle) pairs within each agent's `reach` of the surface, from a Verlet list:
    the pairs within `reach + skin` are found through the obstacles' spatial index and reused until
    the agents and the moving obstacles have between them moved more than `skin` (a surface's
    distance changes no faster than the point or the obstacle moves), then found afresh."""

    def __init__(self, obstacles, reach, skin: float = 1.0):
        self.obstacles, self.reach, self.skin = obstacles, np.asarray(reach, float), skin
        self._built = None  # (points, centres, candidate agents, candidate obstacles)

    def pairs(self, points: np.ndarray, centers: np.ndarray):
        """`(agent, obstacle, d, n)` of every pair with `d <= reach[agent]`, sorted by (agent, obstacle)."""
        built = self._built
        if built is None or moved_beyond(points, built[0], self.skin, centers - built[1]):
            a, m, d, n = self.obstacles.within(points, centers, self.reach + self.skin)
            self._built = (points.copy(), centers.copy(), a, m)
        else:
            a, m = built[2], built[3]
            d, n = self.obstacles.pair_surface(points[a], m, centers)
        keep = np.flatnonzero(d <= self.reach[a])
        return a[keep], m[keep], d[keep], n[keep]


def lookup(table: np.ndarray, keys: np.ndarray):
    """Where each of `keys` stands in the sorted `table` of pair keys, and whether it is there:
    (at, found); `at` means something only where `found`."""
    if not len(table):
        return np.zeros(len(keys), int), np.zeros(len(keys), bool)
    at = np.minimum(np.searchsorted(table, keys), len(table) - 1)
    return at, table[at] == keys


def for_size(n: int):
    """The search that suits n points."""
    return AllPairs() if n <= ALL_PAIRS_LIMIT else KDTreePairs()
