"""Ways of one's own: the cheapest way over the navigation grid to a goal few others share, by A*
(compiled), pulled taut into a few waypoints.

A field (`navigation._Field`) gives the way to one target from everywhere, at the cost of a march
over the whole grid; an agent alone with its goal needs the way from one place only. A* searches
from there with the octile distance as its guide (admissible: no cell costs less than a cell's
length), over the grid cells the body fits in, each costing the length walked over the walking
speed the clearance allows (the fields' speed: slower near walls). Where the way is less clear
than `want` (a door, a narrow corridor) it is moved to the middle, and then pulled taut: from each
waypoint on, the farthest cell of the way in sight (every point of the straight line between at
least as clear as `want`, or as the way itself is there) is the next.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from ..compiled import njit

SQRT2 = math.sqrt(2.0)
GREED = 1.25  # the guide's weight: above 1 the search expands fewer cells for a way at most that much dearer


@njit(cache=True)
def cheapest(cost, start, goal, g, parent, stamp, generation, greed=GREED):
    """Cells (row-major indices, start first) of the cheapest 8-connected way from cell `start` to
    cell `goal` over `cost` (R, C) (the time to cross a cell; inf: the body does not fit), no
    diagonal cutting a blocked corner; empty if none. `g`, `parent`, `stamp` are scratch arrays of
    R·C, valid where `stamp` equals `generation` (so nothing is cleared between searches)."""
    rows, cols = cost.shape
    flat = cost.ravel()
    gr, gc = goal // cols, goal % cols
    if not np.isfinite(flat[goal]):
        return np.empty(0, np.int64)
    g[start], parent[start], stamp[start] = 0.0, -1, generation
    heap = [(0.0, start)]
    while heap:
        f, here = heapq.heappop(heap)
        if here == goal:
            break
        r, c = here // cols, here % cols
        if f > g[here] + greed * _octile(r, c, gr, gc) + 1e-9:  # a stale entry: a cheaper one was popped
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                    continue
                there = nr * cols + nc
                if not np.isfinite(flat[there]):
                    continue
                if dr != 0 and dc != 0:
                    if not (np.isfinite(flat[r * cols + nc]) and np.isfinite(flat[nr * cols + c])):
                        continue
                    length = SQRT2
                else:
                    length = 1.0
                step_cost = length * 0.5 * (flat[there] + (flat[here] if np.isfinite(flat[here]) else flat[there]))
                total = g[here] + step_cost
                if stamp[there] != generation or total < g[there] - 1e-12:
                    g[there], parent[there], stamp[there] = total, here, generation
                    heapq.heappush(heap, (total + greed * _octile(nr, nc, gr, gc), there))
    if stamp[goal] != generation:
        return np.empty(0, np.int64)
    count, at = 1, goal
    while at != start:
        at = parent[at]
        count += 1
    way = np.empty(count, np.int64)
    at = goal
    for k in range(count - 1, -1, -1):
        way[k] = at
        if k:
            at = parent[at]
    return way


@njit(cache=True)
def _octile(r, c, gr, gc):
    dr, dc = abs(gr - r), abs(gc - c)
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)


@njit(cache=True)
def in_sight(clearance, r0, c0, r1, c1, threshold, skip):
    """Whether every sample, half a cell apart, of the line from (r0, c0) to (r1, c1) (fractional
    cells) past its first `skip` cells lies in a cell whose clearance is at least `threshold`."""
    rows, cols = clearance.shape
    span = max(abs(r1 - r0), abs(c1 - c0))
    samples = int(math.ceil(2.0 * span))
    for k in range(samples + 1):
        w = k / samples if samples else 1.0
        if w * span < skip:
            continue
        r = int(round(r0 + w * (r1 - r0)))
        c = int(round(c0 + w * (c1 - c0)))
        if r < 0 or r >= rows or c < 0 or c >= cols or clearance[r, c] < threshold:
            return False
    return True


@njit(cache=True)
def all_in_sight(clearance, points, targets, threshold, skip):
    """`in_sight` for each (point, target) pair of fractional (row, column) rows, with a threshold and skip each."""
    out = np.empty(len(points), np.bool_)
    for k in range(len(points)):
        out[k] = in_sight(clearance, points[k, 0], points[k, 1], targets[k, 0], targets[k, 1], threshold[k], skip[k])
    return out


@njit(cache=True)
def centred(way, clearance, want, fits, farthest):
    """The way with each cell less clear than `want` moved, across the way's direction there, to
    the clearest cell of the free span it lies in, at most `farthest` cells off (`want`: where the
    middle of a passage narrower than twice that lies) and no farther than where the clearance
    falls below `fits`: through the middle of a door or a narrow corridor, where the search (guided,
    so not quite the cheapest) may have kept to one side."""
    rows, cols = clearance.shape
    out = way.copy()
    for k in range(1, len(way) - 1):
        r, c = way[k] // cols, way[k] % cols
        if clearance[r, c] >= want:
            continue
        dr = way[k + 1] // cols - way[k - 1] // cols
        dc = way[k + 1] % cols - way[k - 1] % cols
        norm = math.sqrt(dr * dr + dc * dc)
        if norm == 0.0:
            continue
        pr, pc = -dc / norm, dr / norm  # across the way
        best, best_clear = way[k], clearance[r, c]
        for side in (-1.0, 1.0):
            step = 1
            while step <= farthest:
                nr, nc = int(round(r + side * step * pr)), int(round(c + side * step * pc))
                if nr < 0 or nr >= rows or nc < 0 or nc >= cols or clearance[nr, nc] < fits:
                    break
                if clearance[nr, nc] > best_clear:
                    best, best_clear = nr * cols + nc, clearance[nr, nc]
                step += 1
        out[k] = best
    return out


@njit(cache=True)
def pulled(way, clearance, want, slack):
    """The waypoints (indices into `way`, the last cell included, the first left out) of the way
    pulled taut: from each, the farthest cell in sight, the line as clear as `want` or as the way
    between them, less `slack` (a line between cells crosses cells beside them); but from a
    waypoint in the open, where the way on is less clear than `want` (a door, a narrow corridor),
    the first cell of it that is, so that the way enters every narrow place along its middle."""
    cols = clearance.shape[1]
    kept = []
    anchor, last = 0, len(way) - 1
    while anchor < last:
        ar, ac = way[anchor] // cols, way[anchor] % cols
        lowest, narrow = want, -1
        best, best_narrow = anchor + 1, -1
        for j in range(anchor + 1, last + 1):
            r, c = way[j] // cols, way[j] % cols
            lowest = min(lowest, clearance[r, c])
            if narrow < 0 and clearance[r, c] < want:
                narrow = j
            if in_sight(clearance, ar, ac, r, c, lowest - slack, 0.0):
                best, best_narrow = j, narrow
            elif j > best + 8:  # well past the last cell in sight: the line has turned a corner
                break
        if clearance[ar, ac] >= want and anchor < best_narrow < best:
            best = best_narrow
        kept.append(best)
        anchor = best
    return np.array(kept, np.int64)
