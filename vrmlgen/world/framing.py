"""Viewpoints computed from the scene: an overview and a top view that see the whole run in a window
of any shape, and a follow view behind an agent.

X3D's `fieldOfView` is the smaller of the window's two angles, so a view whose square frustum of
that angle holds the scene's bounding box shows all of it at any aspect ratio.
"""

from __future__ import annotations

import math

import numpy as np

FIELD_OF_VIEW = math.pi / 4
ELEVATIONS = np.radians([50, 60, 70, 80, 90])  # of the overview, tried from the lowest
ALONG_PENALTY = math.radians(20)  # looking along the scene's long side counts as this much higher
HIDDEN_SHARE = 0.01  # of the sampled agent positions that the overview may lose behind obstacles
SAMPLES = 600  # agent positions sampled to measure that
MARGIN = 1.05


def bounding_box(points, radii) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest corner of a box holding every ball (`points` (K, 3), `radii` (K,))."""
    points, radii = np.asarray(points, float).reshape(-1, 3), np.asarray(radii, float).ravel()
    return (points - radii[:, None]).min(axis=0), (points + radii[:, None]).max(axis=0)


def fit(low, high, back, up) -> tuple[tuple, float]:
    """(position, distance) of a camera looking at the box's centre along `-back` (unit, towards the
    camera), `up` its upward direction, near enough that every corner of the box lies inside the
    square frustum of FIELD_OF_VIEW."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    center = (low + high) / 2
    back, up = np.asarray(back, float), np.asarray(up, float)
    right = np.cross(up, back)
    rel = (np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).T.reshape(-1, 3) - 0.5) * (high - low)  # the corners from the centre
    t = math.tan(FIELD_OF_VIEW / 2)
    need = rel @ back + np.maximum(np.abs(rel @ right), np.abs(rel @ up)) / t  # per corner: the distance that shows it
    distance = max(MARGIN * float(need.max()), 1.0)
    return tuple(map(float, center + distance * back)), distance


def overview(low, high, points, boxes) -> tuple[tuple, tuple]:
    """(position, orientation) of the lowest view from above (ELEVATIONS; facing the scene's long
    side first, +Z before -Z) that loses at most HIDDEN_SHARE of the agent `points` (K, 3) behind
    the obstacles' `boxes` (M, 2, 3); the least hidden of them all when none does."""
    points = np.asarray(points, float).reshape(-1, 3)
    points = points[np.linspace(0, len(points) - 1, min(len(points), SAMPLES)).astype(int)]
    across = (0.0, math.pi) if high[0] - low[0] >= high[2] - low[2] else (math.pi / 2, 3 * math.pi / 2)  # facing the long side
    along = tuple(a + math.pi / 2 for a in across)
    views = sorted([(e, a) for e in ELEVATIONS for a in across] + [(e, a) for e in ELEVATIONS for a in along],
                   key=lambda view: view[0] + (ALONG_PENALTY if view[1] in along and view[0] < math.pi / 2 else 0.0))
    best = None
    for e, a in views:
        back = (math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e))
        up = (-math.sin(a) * math.sin(e), math.cos(e), -math.cos(a) * math.sin(e))
        position, _ = fit(low, high, back, up)
        hidden = hidden_share(position, points, boxes)
        if hidden <= HIDDEN_SHARE:
            return position, _look(a, e)
        if best is None or hidden < best[0]:
            best = (hidden, position, _look(a, e))
    return best[1], best[2]


def hidden_share(camera, points, boxes) -> float:
    """The share of `points` whose line of sight from `camera` passes through one of `boxes`
    (axis-aligned, (M, 2, 3) low and high corners). A line from a point up to the camera climbs
    past the highest box top within a horizontal reach, so each point is tested (slab test)
    against the boxes near it only (a k-d tree of the boxes' footprints)."""
    from scipy.spatial import cKDTree

    points, boxes = np.asarray(points, float).reshape(-1, 3), np.asarray(boxes, float).reshape(-1, 2, 3)
    if len(points) == 0 or len(boxes) == 0:
        return 0.0
    camera = np.asarray(camera, float)
    direction = camera - points
    rise = direction[:, 1]
    if (rise <= 0).any():  # a point at or above the camera: every box may be in the way
        reach = np.inf
    else:
        climb = np.maximum(boxes[:, 1, 1].max() - points[:, 1], 0.0)
        reach = float((climb * np.hypot(direction[:, 0], direction[:, 2]) / rise).max())
    half = np.linalg.norm((boxes[:, 1] - boxes[:, 0])[:, ::2], axis=1) / 2
    centers = (boxes[:, 0] + boxes[:, 1])[:, ::2] / 2
    near = cKDTree(centers).query_ball_point(points[:, ::2], reach + float(half.max()))
    rows = np.repeat(np.arange(len(points)), [len(n) for n in near])
    which = np.fromiter((m for n in near for m in n), int, count=len(rows))
    if len(rows) == 0:
        return 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / (points[rows] - camera)
        t1 = (boxes[which, 0] - camera) * inverse
        t2 = (boxes[which, 1] - camera) * inverse
        enter = np.nan_to_num(np.minimum(t1, t2), nan=-np.inf).max(axis=1)
        leave = np.nan_to_num(np.maximum(t1, t2), nan=np.inf).min(axis=1)
    blocked = (leave >= np.maximum(enter, 0.0)) & (enter < 1.0 - 1e-9)
    return float(np.isin(np.arange(len(points)), rows[blocked]).mean())


def _look(azimuth: float, elevation: float) -> tuple:
    """The orientation of a view turned by `azimuth` about Y and tilted down by `elevation`
    (quaternions (w, x, y, z): yaw * tilt)."""
    yaw = (math.cos(azimuth / 2), 0.0, math.sin(azimuth / 2), 0.0)
    tilt = (math.cos(-elevation / 2), math.sin(-elevation / 2), 0.0, 0.0)
    return _axis_angle(_multiply(yaw, tilt))


def top(low, high) -> tuple[tuple, tuple]:
    """(position, orientation) straight above the scene, looking down, -Z up the window."""
    position, _ = fit(low, high, (0.0, 1.0, 0.0), (0.0, 0.0, -1.0))
    return position, (1.0, 0.0, 0.0, -math.pi / 2)


def follow(radius: float) -> tuple[tuple, tuple]:
    """(position, orientation) in the frame of an agent facing +X: behind it and above, looking at it."""
    back, up = 6.0 + 8.0 * radius, 2.5 + 3.0 * radius
    return (-back, up, 0.0), _look(-math.pi / 2, math.atan2(up, back))  # the view (down -Z) turned to +X, tilted down


def _axis_angle(q) -> tuple:
    w, x, y, z = q
    angle = 2 * math.acos(max(-1.0, min(1.0, w)))
    if angle < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    axis = np.array([x, y, z]) / math.sin(angle / 2)
    return (*map(float, axis), angle)


def _multiply(a, b) -> tuple:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)
