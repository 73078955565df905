"""Crowd measures from trajectories, the same code for every peer: plan positions `xy (T, N, 2)`,
NaN where a person is not in the simulation, at `times (T,)`."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

FLOW_SHARE = 0.1  # the specific flow leaves out the first and the last tenth of the crossings


def left_at(times, xy) -> np.ndarray:
    """When each person left the simulation (its last frame), +inf if it is still in at the end."""
    present = ~np.isnan(xy[..., 0])
    last = len(times) - 1 - np.argmax(present[::-1], axis=0)
    return np.where(present[-1], np.inf, times[np.minimum(last, len(times) - 1)])


def crossings(times, xy, line) -> np.ndarray:
    """The first time each person crosses the segment `line` ((x0, y0), (x1, y1)) from its left to
    its right (a segment drawn northwards is crossed walking east); NaN if never."""
    (x0, y0), (x1, y1) = line
    d = np.array([x1 - x0, y1 - y0])
    rel = xy - (x0, y0)
    side = rel[..., 0] * d[1] - rel[..., 1] * d[0]  # > 0: right of the line
    along = (rel @ d) / (d @ d)
    crossed = (side[:-1] < 0) & (side[1:] >= 0) & (along[1:] >= 0) & (along[1:] <= 1)
    first = np.argmax(crossed, axis=0)
    return np.where(crossed.any(axis=0), times[first + 1], np.nan)


def specific_flow(crossed, width):
    """Specific flow (persons/(m·s)) through a door `width` wide from the crossing times: the
    crossings between the first and last tenth over the time between them; and the longest
    time between two crossings (s)."""
    t = np.sort(crossed[~np.isnan(crossed)])
    if len(t) < 10:
        return np.nan, np.nan
    lo, hi = int(FLOW_SHARE * len(t)), int(np.ceil((1 - FLOW_SHARE) * len(t))) - 1
    return (hi - lo) / max(t[hi] - t[lo], 1e-9) / width, float(np.diff(t).max())


def largest_overlap(xy, radius, every=1) -> float:
    """The deepest overlap of two bodies over the run (m; 0 when none touch), every `every`-th frame."""
    worst = 0.0
    reach = 2 * float(radius.max())
    for frame in xy[::every]:
        inside = np.flatnonzero(~np.isnan(frame[:, 0]))
        if len(inside) < 2:
            continue
        pairs = cKDTree(frame[inside]).query_pairs(reach, output_type="ndarray")
        if len(pairs):
            a, b = inside[pairs[:, 0]], inside[pairs[:, 1]]
            depth = radius[a] + radius[b] - np.linalg.norm(frame[a] - frame[b], axis=1)
            worst = max(worst, float(depth.max()))
    return worst


def deepest_in_wall(walkable, xy, radius, every=1) -> float:
    """How far any body reached into a wall over the run (m; 0 when none): radius less the distance
    from its centre to the walkable area's edge, a centre outside counting its distance in full."""
    import shapely

    frames = xy[::every]
    owner = np.broadcast_to(np.arange(xy.shape[1]), frames.shape[:2])
    keep = ~np.isnan(frames[..., 0])
    points = shapely.points(frames[keep])
    edge = shapely.distance(walkable.boundary, points)
    outside = ~shapely.contains(walkable, points)
    depth = np.where(outside, radius[owner[keep]] + edge, radius[owner[keep]] - edge)
    return float(max(depth.max(initial=0.0), 0.0))


def speeds_in(times, xy, area, window):
    """Density (persons/m²) and mean speed (m/s) in the rectangle `area` ((x0, y0), (x1, y1)), the
    means over the frames of `window` (t0, t1) that have someone in it."""
    (x0, y0), (x1, y1) = area
    frames = np.flatnonzero((times >= window[0]) & (times <= window[1]))
    dt = times[1] - times[0]
    velocity = np.gradient(xy, dt, axis=0)
    density, speed = [], []
    for f in frames:
        p = xy[f]
        inside = (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)
        if inside.any():
            density.append(inside.sum() / ((x1 - x0) * (y1 - y0)))
            speed.append(np.linalg.norm(velocity[f, inside], axis=1).mean())
    return (float(np.mean(density)), float(np.mean(speed))) if density else (np.nan, np.nan)


def lane_order(times, xy, group, area, lane=2 * 0.2, reach=3.0, seed=0):
    """How far a bidirectional flow has formed lanes, as Rex and Löwen (2007) measure it: for each
    person in the corridor `area` ((x0, y0), (x1, y1), along x) with others in its lane (within
    `lane` across the corridor and `reach` along it), `((same - opposite) / (same + opposite))²` of
    their walking directions (`group`), the mean over people and frames with both directions in the
    corridor; 1 is perfect lanes. Beside it the same with the directions shuffled among the same
    positions: what no lanes at all give."""
    (x0, y0), (x1, y1) = area
    rng = np.random.default_rng(seed)
    group = np.asarray(group)
    ordered, mixed = [], []
    for p in xy[::10]:
        inside = np.flatnonzero((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1))
        g = group[inside]
        if len(np.unique(g)) < 2:
            continue
        q = p[inside]
        near = (np.abs(q[:, None, 1] - q[None, :, 1]) < lane) & (np.abs(q[:, None, 0] - q[None, :, 0]) < reach)
        np.fill_diagonal(near, False)
        for labels, out in ((g, ordered), (rng.permutation(g), mixed)):
            same = (near & (labels[:, None] == labels[None, :])).sum(axis=1)
            total = near.sum(axis=1)
            has = total > 0
            out.extend((((2 * same - total)[has] / total[has]) ** 2).tolist())
    return (float(np.mean(ordered)), float(np.mean(mixed))) if ordered else (np.nan, np.nan)


def stalled(times, xy, arrived_at, still=0.05, longest=10.0) -> int:
    """How many people stood (moved less than `still` m) for longer than `longest` s before they left."""
    step = max(1, int(round(longest / (times[1] - times[0]))))
    count = 0
    for k in range(xy.shape[1]):
        track = xy[:, k][~np.isnan(xy[:, k, 0]) & (times < arrived_at[k])]
        if len(track) > step and (np.linalg.norm(track[step:] - track[:-step], axis=1) < still).any():
            count += 1
    return count
