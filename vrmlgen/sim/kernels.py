"""Compiled loops (numba, cached on first use) for the parts of a step that are sequential by nature."""

from __future__ import annotations

import numpy as np
from numba import njit, vectorize


@njit(cache=True)
def speculative_contacts(velocity, a, b, normal, room, share_a, max_speed, passes):
    """Gauss-Seidel over contact constraints, in place: each pair k may close along `normal[k]`
    (from a towards b) at no more than `room[k]` (its gap over the sub-step); the excess is taken
    off, `share_a[k]` of it from a and the rest from b (b < 0: a fixed object, all from a), and
    an agent pushed past its `max_speed` is slowed back to it. With shares from a weight per agent
    (1: it moves; 0: it stands) each update is an orthogonal projection onto a convex set, all of
    which hold v = 0, so the passes converge to velocities that meet every constraint. Distances
    between convex bodies are convex in their offset, so a velocity that meets every linearised
    constraint keeps the bodies apart. Stops early once no pass finds an excess."""
    for _ in range(passes):
        worst = 0.0
        for k in range(len(a)):
            i, j = a[k], b[k]
            nx, ny, nz = normal[k, 0], normal[k, 1], normal[k, 2]
            closing = velocity[i, 0] * nx + velocity[i, 1] * ny + velocity[i, 2] * nz
            if j >= 0:
                closing -= velocity[j, 0] * nx + velocity[j, 1] * ny + velocity[j, 2] * nz
            excess = closing - room[k]
            if excess <= 0.0:
                continue
            worst = max(worst, excess)
            on_a = excess * share_a[k]
            velocity[i, 0] -= nx * on_a
            velocity[i, 1] -= ny * on_a
            velocity[i, 2] -= nz * on_a
            _cap(velocity, i, max_speed[i])
            if j >= 0:
                on_b = excess - on_a
                velocity[j, 0] += nx * on_b
                velocity[j, 1] += ny * on_b
                velocity[j, 2] += nz * on_b
                _cap(velocity, j, max_speed[j])
        if worst <= 1e-9:
            break


@njit(cache=True, inline="always")
def _cap(velocity, i, limit):
    speed2 = velocity[i, 0] ** 2 + velocity[i, 1] ** 2 + velocity[i, 2] ** 2
    if speed2 > limit * limit:
        scale = limit / np.sqrt(speed2)
        velocity[i, 0] *= scale
        velocity[i, 1] *= scale
        velocity[i, 2] *= scale


@njit(cache=True)
def headway(way, velocity, delta, dist2, radius, i, j, time_gap, left, passed_i, passed_j, in_way, cap):
    """`fields.headway` over the pairs, into `cap` (N,), in one pass: for each pair, each agent that
    waits for the other (the one with more `left` to go, ties to the higher index; not one whose
    `passed_*` flag is set) and has it in its way ahead (its line passing within `in_way[me]` of
    the two radii), not coming towards it, is held to `gap / time_gap`."""
    for k in range(len(i)):
        p, q = i[k], j[k]
        reach2 = (radius[p] + radius[q]) ** 2
        p_first = left[p] < left[q] or (left[p] == left[q] and p < q)
        for me, other, sign, waits in ((p, q, 1.0, not p_first and not passed_i[k]), (q, p, -1.0, p_first and not passed_j[k])):
            if not waits:
                continue
            along = sign * (delta[k, 0] * way[me, 0] + delta[k, 1] * way[me, 1] + delta[k, 2] * way[me, 2])
            if along <= 0.0:
                continue
            off2 = dist2[k] - along * along
            if off2 >= in_way[me] * in_way[me] * reach2:
                continue
            if velocity[other, 0] * way[me, 0] + velocity[other, 1] * way[me, 1] + velocity[other, 2] * way[me, 2] < 0.0:
                continue  # coming towards it
            gap = along - np.sqrt(max(reach2 - off2, 0.0))
            cap[me] = min(cap[me], max(gap, 0.0) / time_gap)


@vectorize(["float64(float64, float64, float64)"], cache=True)
def repulsion(d, reach, k):
    """Eq. 6, `k·(D-d)/D` for `d <= D`, else 0, as a ufunc: element-wise over arrays, and a scalar
    function inside the compiled loops."""
    return k * max(reach - d, 0.0) / reach


@njit(cache=True)
def pair_field(delta, dist, radius, reach, k, direction, i, j, tangential, force):
    """`fields.pair_field` over the pairs, added into `force` (N, 3)."""
    for p in range(len(i)):
        a, b = i[p], j[p]
        inv = 1.0 / max(dist[p], 1e-12)
        ux, uy, uz = delta[p, 0] * inv, delta[p, 1] * inv, delta[p, 2] * inv  # from a towards b
        w_a = repulsion(dist[p] - radius[b], reach[a], k[b])
        w_b = repulsion(dist[p] - radius[a], reach[b], k[a])
        side_a = tangential[p] * w_a * max(ux * direction[a, 0] + uy * direction[a, 1] + uz * direction[a, 2], 0.0)
        side_b = tangential[p] * w_b * max(-(ux * direction[b, 0] + uy * direction[b, 1] + uz * direction[b, 2]), 0.0)
        # on a: -w_a·u - side_a·right(u); on b: +w_b·u + side_b·right(u); right(u) = (u_z, 0, -u_x)
        force[a, 0] -= w_a * ux + side_a * uz
        force[a, 1] -= w_a * uy
        force[a, 2] -= w_a * uz - side_a * ux
        force[b, 0] += w_b * ux + side_b * uz
        force[b, 1] += w_b * uy
        force[b, 2] += w_b * uz - side_b * ux


@njit(cache=True)
def box_distance(points, centers, half, yaw, d, n):
    """`detect.box_distance` for P (point, box) pairs, into `d` (P,) and `n` (P, 3)."""
    for p in range(len(points)):
        cos, sin = np.cos(yaw[p]), np.sin(yaw[p])
        vx, vy, vz = points[p, 0] - centers[p, 0], points[p, 1] - centers[p, 1], points[p, 2] - centers[p, 2]
        local = (cos * vx - sin * vz, vy, sin * vx + cos * vz)
        out2, deepest, face = 0.0, -np.inf, 0
        q = np.empty(3)
        for axis in range(3):
            q[axis] = abs(local[axis]) - half[p, axis]
            if q[axis] > 0.0:
                out2 += q[axis] * q[axis]
            if q[axis] > deepest:
                deepest, face = q[axis], axis
        out_len = np.sqrt(out2)
        d[p] = out_len + min(deepest, 0.0)
        m = np.zeros(3)
        for axis in range(3):
            sign = 1.0 if local[axis] >= 0.0 else -1.0
            if out_len > 1e-12:
                m[axis] = max(q[axis], 0.0) * sign / out_len
            elif axis == face:
                m[axis] = sign
        n[p, 0] = cos * m[0] + sin * m[2]
        n[p, 1] = m[1]
        n[p, 2] = -sin * m[0] + cos * m[2]
