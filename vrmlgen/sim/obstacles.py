"""Obstacles packed as arrays by shape, with their motion: the geometry the engine queries."""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..scenario.model import (BoxObstacle, CylinderObstacle, MeshObstacle, Motion, Obstacle, PlaneObstacle, SphereObstacle,
                              WallObstacle)
from . import detect, kernels, meshes


ALL_PAIRS = 4096  # up to this many (point, obstacle) pairs of a size class, comparing them all beats a k-d tree


class Path:
    """The polyline an obstacle's centre follows: start, then the motion's waypoints."""

    def __init__(self, start, motion: Motion):
        points = np.vstack([start, motion.waypoints]).astype(float)
        if motion.mode == "loop":
            points = np.vstack([points, points[:1]])
        self.motion, self.points = motion, points
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        self._arc = self.arc.tolist()

    def at(self, times) -> np.ndarray:
        """Centre positions (len(times), 3)."""
        s = self.distance(np.asarray(times, float))
        return np.stack([np.interp(s, self.arc, self.points[:, k]) for k in range(3)], axis=-1)

    def at_time(self, t: float) -> np.ndarray:
        """The centre at one time (the engine's per-step call, without array overheads)."""
        s = float(self.distance(np.float64(t)))
        k = min(max(bisect.bisect_right(self._arc, s) - 1, 0), len(self._arc) - 2)
        length = self._arc[k + 1] - self._arc[k]
        w = 0.0 if length <= 0 else min(max((s - self._arc[k]) / length, 0.0), 1.0)
        return self.points[k] + w * (self.points[k + 1] - self.points[k])

    def distance(self, times):
        """Arc length travelled along the polyline at `times`."""
        total, motion = self.arc[-1], self.motion
        s = motion.speed * np.maximum(times - motion.start_time, 0.0)
        if total <= 0:
            s = np.zeros_like(s)
        elif motion.mode == "once":
            s = np.minimum(s, total)
        elif motion.mode == "loop":
            s = np.mod(s, total)
        else:  # pingpong
            s = total - np.abs(np.mod(s, 2 * total) - total)
        return s


def center_of(obstacle: Obstacle) -> np.ndarray:
    """The point that the obstacle's motion moves (the plane's P0)."""
    if isinstance(obstacle, WallObstacle):
        obstacle = obstacle.as_box()
    return np.asarray(obstacle.point if isinstance(obstacle, PlaneObstacle) else obstacle.center, float)


def bound_of(obstacle: Obstacle) -> float:
    """The radius of the obstacle's bounding sphere about `center_of` (inf for a plane)."""
    o = obstacle.as_box() if isinstance(obstacle, WallObstacle) else obstacle
    if isinstance(o, SphereObstacle):
        return float(o.radius)
    if isinstance(o, BoxObstacle):
        return float(np.linalg.norm(o.size)) / 2
    if isinstance(o, CylinderObstacle):
        return float(np.hypot(o.radius, o.height / 2))
    if isinstance(o, MeshObstacle):
        return float(o.scale * o.loaded_mesh.radius)
    return math.inf


@dataclass(frozen=True, eq=False)
class _Group:
    """The obstacles of one shape: `measure(points, centers, slots)` gives the distances and normals of
    points to the group's obstacles `slots` (pairwise)."""

    index: np.ndarray  # positions of this group's obstacles in scenario order
    bound: np.ndarray  # bounding-sphere radius about the centre (inf: unbounded)
    measure: Callable


class ObstacleSet:
    """All obstacles of a scenario, queried by (point, obstacle) pairs: `within` finds the pairs
    closer than a reach through a spatial index, `pair_surface` measures given pairs."""

    def __init__(self, obstacles, default_repulsion: float):
        self.obstacles = tuple(obstacles)
        self.names = [o.name for o in self.obstacles]
        self.methods = [type(o).METHOD for o in self.obstacles]
        self.repulsion = np.array(
            [0.0 if not o.repulsive else (default_repulsion if o.repulsion is None else o.repulsion) for o in self.obstacles]
        )
        self.start = np.array([center_of(o) for o in self.obstacles]).reshape(-1, 3)
        self.dynamic = np.array([o.motion is not None for o in self.obstacles], dtype=bool)
        self.max_speed = max((o.motion.speed for o in self.obstacles if o.motion), default=0.0)
        self.paths = {m: Path(self.start[m], o.motion) for m, o in enumerate(self.obstacles) if o.motion}
        self._groups = _groups(self.obstacles)
        self.bound = np.empty(len(self.obstacles))  # bounding-sphere radius about the centre, for the broad phase
        self._index = None  # `_static_index`
        self._group_of = np.empty(len(self.obstacles), int)  # each obstacle's group, and its slot in it
        self._slot = np.empty(len(self.obstacles), int)
        for g, group in enumerate(self._groups):
            self.bound[group.index] = group.bound
            self._group_of[group.index], self._slot[group.index] = g, np.arange(len(group.index))

    def __len__(self) -> int:
        return len(self.obstacles)

    def centers(self, t) -> np.ndarray:
        """Centres at time t (M, 3)."""
        centers = self.start.copy()
        for m, path in self.paths.items():
            centers[m] = path.at_time(t)
        return centers

    def track(self, times) -> np.ndarray:
        """Centres of the dynamic obstacles over `times`: (T, M_dynamic, 3)."""
        out = np.empty((len(times), len(self.paths), 3))
        for j, path in enumerate(self.paths.values()):
            out[:, j] = path.at(times)
        return out

    def pair_surface(self, points, which, centers):
        """Distance `d (P,)` from each point to the surface of obstacle `which (P,)` standing at
        `centers[which]`, and the outward normals `n (P, 3)`."""
        points = np.asarray(points, float).reshape(-1, 3)
        d, n = np.empty(len(points)), np.empty((len(points), 3))
        groups = self._group_of[which]
        for g, group in enumerate(self._groups):
            rows = np.flatnonzero(groups == g) if len(self._groups) > 1 else slice(None)
            m = which[rows]
            d[rows], n[rows] = group.measure(points[rows], centers[m], self._slot[m])
        return d, n

    def within(self, points, centers, reach, among=None):
        """The pairs (row, obstacle) with the point's distance to the surface at most `reach` (a
        number, or one per point), sorted by (row, obstacle), with `d` and `n` as `pair_surface`
        gives them; `among` (M,) bool limits the obstacles. The broad phase compares bounding
        spheres: static obstacles sit in k-d trees of their centres (one per size class, so that a
        long wall does not widen the search for the small ones), moving ones are looked up in a
        k-d tree of the points, and unbounded ones (planes) are measured against every point."""
        from scipy.spatial import cKDTree

        points = np.asarray(points, float).reshape(-1, 3)
        reach = kernels.each(reach, len(points))
        chosen = np.ones(len(self), bool) if among is None else np.asarray(among, bool)
        rows, which = [np.empty(0, int)], [np.empty(0, int)]
        if len(points):
            widest = float(reach.max())
            point_tree = None

            def around(members, radius):  # (rows, obstacles) with the point within `radius` of the centre
                nonlocal point_tree
                if point_tree is None:
                    point_tree = cKDTree(points)
                found = point_tree.query_ball_point(centers[members], radius, return_sorted=False)
                counts = np.fromiter(map(len, found), int, len(found))
                return np.fromiter(itertools.chain.from_iterable(found), int, counts.sum()), np.repeat(members, counts)

            for members, tree, bound in self._static_index():
                if len(points) * len(members) <= ALL_PAIRS:  # a few of each: compare every pair's centres
                    found_rows, found = np.divmod(np.arange(len(points) * len(members)), len(members))
                    found = members[found]
                    offset = points[found_rows] - self.start[found]
                    near = np.flatnonzero(np.einsum("ij,ij->i", offset, offset) <= (bound + reach[found_rows]) ** 2)
                    found_rows, found = found_rows[near], found[near]
                elif len(points) > 4 * len(members):  # fewer obstacles than points: look the points up
                    found_rows, found = around(members, bound + widest)
                else:
                    found_rows, found = _nearest_within(tree, points, bound + widest)
                    found = members[found]
                rows.append(found_rows), which.append(found)
            moving = np.flatnonzero(chosen & self.dynamic & np.isfinite(self.bound))
            if len(moving):
                found_rows, found = around(moving, self.bound[moving] + widest)
                rows.append(found_rows), which.append(found)
            unbounded = np.flatnonzero(chosen & ~np.isfinite(self.bound))
            rows.append(np.repeat(np.arange(len(points)), len(unbounded)))
            which.append(np.tile(unbounded, len(points)))
        rows, which = np.concatenate(rows), np.concatenate(which)
        if among is not None:
            rows, which = rows[chosen[which]], which[chosen[which]]
        order = np.argsort(rows * len(self) + which, kind="stable")
        rows, which = rows[order], which[order]
        d, n = self.pair_surface(points[rows], which, centers)
        keep = np.flatnonzero(d <= reach[rows])
        return rows[keep], which[keep], d[keep], n[keep]

    def _static_index(self):
        """The static bounded obstacles in classes of bounding radii within a factor of two:
        (members, k-d tree of their centres, largest bound) each; built on first use."""
        if self._index is None:
            from scipy.spatial import cKDTree

            static = np.flatnonzero(~self.dynamic & np.isfinite(self.bound))
            size_class = np.ceil(np.log2(np.maximum(self.bound[static], 1e-3))).astype(int)
            self._index = []
            for c in np.unique(size_class):
                members = static[size_class == c]
                self._index.append((members, cKDTree(self.start[members]), float(self.bound[members].max())))
        return self._index

    def clearance(self, points, among, limit: float) -> np.ndarray:
        """Distance from each point to the nearest obstacle `among` standing at its start; +inf where
        none is within `limit`."""
        rows, _, d, _ = self.within(points, self.start, limit, among)
        out = np.full(len(np.asarray(points).reshape(-1, 3)), np.inf)
        np.minimum.at(out, rows, d)
        return out

    def surface_of(self, m: int, points) -> np.ndarray:
        """Distance from each point to obstacle m standing at its start position."""
        points = np.asarray(points, float).reshape(-1, 3)
        return self.pair_surface(points, np.full(len(points), m), self.start)[0]


def _nearest_within(tree, points, radius, k: int = 8):
    """(rows, tree indices) of the tree's points within `radius` of each point: k nearest at a
    time (arrays, not lists), k grown until no point has k within reach."""
    while True:
        k = min(k, tree.n)
        distance, index = tree.query(points, k=k, distance_upper_bound=radius)
        distance, index = distance.reshape(len(points), k), index.reshape(len(points), k)
        if k == tree.n or not np.isfinite(distance[:, -1]).any():
            rows, column = np.nonzero(np.isfinite(distance))
            return rows, index[rows, column]
        k *= 4


def _groups(obstacles) -> list[_Group]:
    by_shape: dict[str, list[tuple[int, Obstacle]]] = {}
    for m, o in enumerate(obstacles):
        o = o.as_box() if isinstance(o, WallObstacle) else o
        by_shape.setdefault(o.KIND, []).append((m, o))
    groups = []
    for shape, members in by_shape.items():
        index = np.array([m for m, _ in members])
        items = [o for _, o in members]
        bound = np.array([bound_of(o) for o in items])
        if shape == "sphere":
            radius = np.array([o.radius for o in items])
            groups.append(_Group(index, bound, lambda p, c, s, r=radius: detect.sphere_distance(p, c, r[s])))
        elif shape == "box":
            half, yaw = np.array([o.size for o in items]) / 2, np.array([o.yaw for o in items])
            groups.append(_Group(index, bound, lambda p, c, s, h=half, y=yaw: detect.box_distance(p, c, h[s], y[s])))
        elif shape == "mesh":
            surfaces = tuple(meshes.surface_of(o.loaded_mesh) for o in items)
            scale, yaw = np.array([o.scale for o in items]), np.array([o.yaw for o in items])
            groups.append(_Group(index, bound, partial(_mesh_pairs, surfaces, scale, yaw)))
        elif shape == "cylinder":
            radius, half = np.array([o.radius for o in items]), np.array([o.height for o in items]) / 2
            groups.append(_Group(index, bound, lambda p, c, s, r=radius, h=half: detect.cylinder_distance(p, c, r[s], h[s])))
        else:
            normal = np.array([o.normal for o in items], float)
            groups.append(_Group(index, bound, lambda p, c, s, u=normal: detect.plane_distance(p, c, u[s])))
    return groups


def _mesh_pairs(surfaces, scale, yaw, points, centers, slots):
    d, n = np.empty(len(points)), np.empty((len(points), 3))
    for k in np.unique(slots):
        rows = np.flatnonzero(slots == k)
        d[rows], n[rows] = meshes.mesh_distance(points[rows], centers[rows], surfaces[k], scale[k], yaw[k])
    return d, n
