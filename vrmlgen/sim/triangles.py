"""Compiled loops (numba, cached) of exact distances to triangles: a bounding-volume hierarchy of
them, and each point's nearest point on their surface found through it.

The closest point on one triangle follows Ericson, Real-Time Collision Detection (2005), 5.1.5: its
Voronoi regions tell whether the point is nearest to the face, an edge or a corner, which picks the
angle-weighted pseudonormal that signs the distance (Baerentzen and Aanaes, 2005).
"""

from __future__ import annotations

import numpy as np

from ..compiled import njit

LEAF = 4  # triangles per leaf at most (unless their centroids coincide)
FACE, EDGE, CORNER = 0, 1, 4  # feature codes: FACE; EDGE + k (edge k from corner k to k + 1); CORNER + k
_STACK = 128  # nodes pending in one descent: the tree's depth is log2(F / LEAF) + 1


@njit(cache=True)
def build(lo, hi, centroid):
    """The hierarchy over F >= 1 triangles with bounds `lo, hi (F, 3)` and centroids `(F, 3)`, each
    node split at the median centroid along its widest axis: `order (F,)` (the triangles in leaf
    order), and per node its box `node_lo, node_hi (K, 3)`, `first (K,)` and `count (K,)`: a leaf
    holds the triangles `order[first:first + count]`; an inner node (count 0) has the children
    `first` and `first + 1`, numbered after it."""
    f = len(lo)
    first, count = np.zeros(2 * f, np.int64), np.zeros(2 * f, np.int64)
    start, end = np.zeros(2 * f, np.int64), np.zeros(2 * f, np.int64)
    order = np.arange(f)
    end[0], nodes = f, 1
    for k in range(2 * f):  # breadth first: the nodes to split come in the order they were made
        if k == nodes:
            break
        s, e = start[k], end[k]
        axis, spread = 0, 0.0
        for a in range(3):
            low, high = np.inf, -np.inf
            for i in range(s, e):
                low, high = min(low, centroid[order[i], a]), max(high, centroid[order[i], a])
            if high - low > spread:
                axis, spread = a, high - low
        if e - s <= LEAF or spread <= 0.0:
            first[k], count[k] = s, e - s
            continue
        middle = (s + e) // 2
        _select(order, centroid[:, axis], s, e, middle)
        first[k] = nodes
        start[nodes], end[nodes], start[nodes + 1], end[nodes + 1] = s, middle, middle, e
        nodes += 2
    node_lo, node_hi = np.empty((nodes, 3)), np.empty((nodes, 3))
    for k in range(nodes - 1, -1, -1):  # children before their parents
        for a in range(3):
            if count[k]:
                low, high = np.inf, -np.inf
                for i in range(first[k], first[k] + count[k]):
                    low, high = min(low, lo[order[i], a]), max(high, hi[order[i], a])
            else:
                low, high = min(node_lo[first[k], a], node_lo[first[k] + 1, a]), max(node_hi[first[k], a], node_hi[first[k] + 1, a])
            node_lo[k, a], node_hi[k, a] = low, high
    return order, node_lo, node_hi, first[:nodes].copy(), count[:nodes].copy()


@njit(cache=True)
def _select(order, key, s, e, m):
    """Reorders `order[s:e]` in place so that `order[m]` is the one of rank m by `key`, none after it
    smaller and none before it larger (Hoare's selection)."""
    e -= 1
    while s < e:
        pivot = key[order[(s + e) // 2]]
        i, j = s, e
        while i <= j:
            while key[order[i]] < pivot:
                i += 1
            while key[order[j]] > pivot:
                j -= 1
            if i <= j:
                order[i], order[j] = order[j], order[i]
                i, j = i + 1, j - 1
        if m <= j:
            e = j
        elif m >= i:
            s = i
        else:
            return


@njit(cache=True)
def nearest(points, corners, node_lo, node_hi, first, count, feature_normal, solid):
    """Distance `d (P,)` from each point to the triangles `corners (F, 3, 3)` (in leaf order),
    negative inside when `solid`, and the unit outward normal `n (P, 3)`: from the nearest surface
    point to the point (the face's normal where the point lies on it). `feature_normal (F, 7, 3)`:
    each triangle's pseudonormals, by feature code."""
    out_d, out_n = np.empty(len(points)), np.empty((len(points), 3))
    pending = np.empty(_STACK, np.int64)
    closest = np.empty(3)
    for q in range(len(points)):
        px, py, pz = points[q, 0], points[q, 1], points[q, 2]
        best, triangle, feature = np.inf, -1, 0
        cx = cy = cz = 0.0
        pending[0], top = 0, 1
        while top:
            top -= 1
            k = pending[top]
            if _box_squared(px, py, pz, node_lo, node_hi, k) >= best:
                continue
            if count[k]:
                for t in range(first[k], first[k] + count[k]):
                    code = _closest_on_triangle(px, py, pz, corners[t], closest)
                    dx, dy, dz = px - closest[0], py - closest[1], pz - closest[2]
                    squared = dx * dx + dy * dy + dz * dz
                    if squared < best:
                        best, triangle, feature = squared, t, code
                        cx, cy, cz = closest[0], closest[1], closest[2]
                continue
            near, far = first[k], first[k] + 1
            d_near, d_far = _box_squared(px, py, pz, node_lo, node_hi, near), _box_squared(px, py, pz, node_lo, node_hi, far)
            if d_far < d_near:
                near, far, d_near, d_far = far, near, d_far, d_near
            if d_far < best:
                pending[top], top = far, top + 1
            if d_near < best:
                pending[top], top = near, top + 1
        distance = np.sqrt(best)
        dx, dy, dz = px - cx, py - cy, pz - cz
        pn = feature_normal[triangle, feature]
        sign = -1.0 if solid and dx * pn[0] + dy * pn[1] + dz * pn[2] < 0.0 else 1.0
        out_d[q] = sign * distance
        if distance > 1e-12:
            out_n[q, 0], out_n[q, 1], out_n[q, 2] = sign * dx / distance, sign * dy / distance, sign * dz / distance
        else:
            out_n[q, :] = feature_normal[triangle, FACE]
    return out_d, out_n


@njit(cache=True, inline="always")
def _box_squared(px, py, pz, lo, hi, k):
    dx = max(lo[k, 0] - px, 0.0, px - hi[k, 0])
    dy = max(lo[k, 1] - py, 0.0, py - hi[k, 1])
    dz = max(lo[k, 2] - pz, 0.0, pz - hi[k, 2])
    return dx * dx + dy * dy + dz * dz


@njit(cache=True)
def _closest_on_triangle(px, py, pz, abc, out):
    """The point of triangle `abc (3, 3)` nearest to p, written to `out`; its feature code."""
    ax, ay, az = abc[0, 0], abc[0, 1], abc[0, 2]
    abx, aby, abz = abc[1, 0] - ax, abc[1, 1] - ay, abc[1, 2] - az
    acx, acy, acz = abc[2, 0] - ax, abc[2, 1] - ay, abc[2, 2] - az
    d1, d2 = _along_edges(px, py, pz, abc, 0, abx, aby, abz, acx, acy, acz)
    if d1 <= 0.0 and d2 <= 0.0:
        return _put(out, ax, ay, az, 0.0, abx, aby, abz, 0.0, acx, acy, acz, CORNER)
    d3, d4 = _along_edges(px, py, pz, abc, 1, abx, aby, abz, acx, acy, acz)
    if d3 >= 0.0 and d4 <= d3:
        return _put(out, ax, ay, az, 1.0, abx, aby, abz, 0.0, acx, acy, acz, CORNER + 1)
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return _put(out, ax, ay, az, d1 / (d1 - d3), abx, aby, abz, 0.0, acx, acy, acz, EDGE)
    d5, d6 = _along_edges(px, py, pz, abc, 2, abx, aby, abz, acx, acy, acz)
    if d6 >= 0.0 and d5 <= d6:
        return _put(out, ax, ay, az, 0.0, abx, aby, abz, 1.0, acx, acy, acz, CORNER + 2)
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return _put(out, ax, ay, az, 0.0, abx, aby, abz, d2 / (d2 - d6), acx, acy, acz, EDGE + 2)
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return _put(out, ax, ay, az, 1.0 - w, abx, aby, abz, w, acx, acy, acz, EDGE + 1)
    scale = 1.0 / (va + vb + vc)
    return _put(out, ax, ay, az, vb * scale, abx, aby, abz, vc * scale, acx, acy, acz, FACE)


@njit(cache=True, inline="always")
def _along_edges(px, py, pz, abc, k, abx, aby, abz, acx, acy, acz):
    """`(ab·(p - corner k), ac·(p - corner k))`."""
    x, y, z = px - abc[k, 0], py - abc[k, 1], pz - abc[k, 2]
    return abx * x + aby * y + abz * z, acx * x + acy * y + acz * z


@njit(cache=True, inline="always")
def _put(out, ax, ay, az, v, abx, aby, abz, w, acx, acy, acz, code):
    """`out = a + v·ab + w·ac`; the code passed through."""
    out[0] = ax + v * abx + w * acx
    out[1] = ay + v * aby + w * acy
    out[2] = az + v * abz + w * acz
    return code
