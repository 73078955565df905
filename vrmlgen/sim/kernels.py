"""Compiled loops (numba, cached on first use) for the parts of a step that are sequential by nature."""

from __future__ import annotations

import numpy as np

from ..compiled import njit


def each(x, n) -> np.ndarray:
    """`x` (a number, or one per item) as n contiguous floats, as the loops take it (cheaper than a broadcast view)."""
    x = np.asarray(x, float)
    return np.ascontiguousarray(x) if x.ndim else np.full(n, x)


@njit(cache=True)
def speculative_contacts(velocity, a, b, normal, room, share_a, wall_agent, wall_normal, wall_room, max_speed, passes):
    """Gauss-Seidel over contact constraints, in place: each pair k of agents may close along
    `normal[k]` (from a towards b) at no more than `room[k]` (its gap over the sub-step); the
    excess is taken off, `share_a[k]` of it from a and the rest from b, and an agent pushed past
    its `max_speed` is slowed back to it. Each agent `wall_agent[w]` may close on a fixed object
    along `wall_normal[w]` at no more than `wall_room[w]`, the excess all its own. With shares from
    a weight per agent (1: it moves; 0: it stands) each update is an orthogonal projection onto a
    convex set, all of which hold v = 0, so the passes converge to velocities that meet every
    constraint. Distances between convex bodies are convex in their offset, so a velocity that
    meets every linearised constraint keeps the bodies apart. Stops early once no pass finds an
    excess."""
    for _ in range(passes):
        worst = 0.0
        for k in range(len(a)):
            i, j = a[k], b[k]
            nx, ny, nz = normal[k, 0], normal[k, 1], normal[k, 2]
            closing = velocity[i, 0] * nx + velocity[i, 1] * ny + velocity[i, 2] * nz
            closing -= velocity[j, 0] * nx + velocity[j, 1] * ny + velocity[j, 2] * nz
            excess = closing - room[k]
            if excess <= 0.0:
                continue
            worst = max(worst, excess)
            on_a = excess * share_a[k]
            _take(velocity, i, nx, ny, nz, on_a, max_speed[i])
            _take(velocity, j, nx, ny, nz, -(excess - on_a), max_speed[j])
        for k in range(len(wall_agent)):
            i = wall_agent[k]
            nx, ny, nz = wall_normal[k, 0], wall_normal[k, 1], wall_normal[k, 2]
            excess = velocity[i, 0] * nx + velocity[i, 1] * ny + velocity[i, 2] * nz - wall_room[k]
            if excess <= 0.0:
                continue
            worst = max(worst, excess)
            _take(velocity, i, nx, ny, nz, excess, max_speed[i])
        if worst <= 1e-9:
            break


@njit(cache=True, inline="always")
def _take(velocity, i, nx, ny, nz, amount, limit):
    """Take `amount` along n off agent i's velocity, then cap it at `limit`."""
    velocity[i, 0] -= nx * amount
    velocity[i, 1] -= ny * amount
    velocity[i, 2] -= nz * amount
    _cap(velocity, i, limit)


@njit(cache=True, inline="always")
def _cap(velocity, i, limit):
    speed2 = velocity[i, 0] ** 2 + velocity[i, 1] ** 2 + velocity[i, 2] ** 2
    if speed2 > limit * limit:
        scale = limit / np.sqrt(speed2)
        velocity[i, 0] *= scale
        velocity[i, 1] *= scale
        velocity[i, 2] *= scale


@njit(cache=True)
def headway(way, velocity, delta, dist2, radius, i, j, time_gap, left, passed_i, passed_j, in_way, goal, cap):
    """`fields.headway` over the pairs, into `cap` (N,), in one pass: for each pair, each agent that
    waits for the other (the one with more `left` to go, ties to the higher index; not one whose
    `passed_*` flag is set) and has it in its way ahead (its line passing within `in_way[me]` of
    the two radii), not coming towards it from another `goal`, is held to `gap / time_gap`."""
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
            if goal[me] != goal[other] and velocity[other, 0] * way[me, 0] + velocity[other, 1] * way[me, 1] + velocity[other, 2] * way[me, 2] < 0.0:
                continue  # coming towards it, bound elsewhere: the two pass each other
            gap = along - np.sqrt(max(reach2 - off2, 0.0))
            cap[me] = min(cap[me], max(gap, 0.0) / time_gap)


@njit(cache=True, inline="always")
def repulsion(d, reach, k):
    """Eq. 6, `k·(D-d)/D` for `d <= D`, else 0 (also for d = +inf: nothing near), of one distance
    (compiled on first use, not at import as a ufunc would be)."""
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


@njit(cache=True)
def field_direction(table, which, gx, gz, positions, out):
    """`navigation._Fields.direction` into `out` (A, 3), which holds the straight directions: for
    each agent k, the unit -∇T of field `which[k]` (`table` (8, F): offset, rows, columns, x0, z0,
    cell, goal x, goal z) read bilinearly from the gradients `gx`, `gz` at `positions[k]`; left
    straight within two cells of the goal or where the gradient vanishes."""
    for k in range(len(which)):
        f = which[k]
        offset, rows, cols = int(table[0, f]), int(table[1, f]), int(table[2, f])
        x0, z0, cell = table[3, f], table[4, f], table[5, f]
        r, c = (positions[k, 2] - z0) / cell, (positions[k, 0] - x0) / cell
        r0, c0 = min(max(int(np.floor(r)), 0), rows - 2), min(max(int(np.floor(c)), 0), cols - 2)
        fr, fc = min(max(r - r0, 0.0), 1.0), min(max(c - c0, 0.0), 1.0)
        at = offset + r0 * cols + c0
        x = (gx[at] * (1 - fc) + gx[at + 1] * fc) * (1 - fr) + (gx[at + cols] * (1 - fc) + gx[at + cols + 1] * fc) * fr
        z = (gz[at] * (1 - fc) + gz[at + 1] * fc) * (1 - fr) + (gz[at + cols] * (1 - fc) + gz[at + cols + 1] * fc) * fr
        norm = np.hypot(x, z)
        if norm > 1e-9 and not np.hypot(positions[k, 0] - table[6, f], positions[k, 2] - table[7, f]) < 2 * cell:
            out[k, 0], out[k, 1], out[k, 2] = -x / norm, 0.0, -z / norm


@njit(cache=True)
def obstacle_field(agent, d, normal, reach, k, direction, tangential, side, radius, alongside, force):
    """`fields.obstacle_field` over the (agent, obstacle) pairs, added into `force` (N, 3) in pair
    order; `radius` (per pair) empty: no pair is passed by."""
    for p in range(len(agent)):
        a = agent[p]
        nx, ny, nz = normal[p, 0], normal[p, 1], normal[p, 2]
        ex, ey, ez = direction[a, 0], direction[a, 1], direction[a, 2]
        facing = -(nx * ex + ny * ey + nz * ez)
        w = repulsion(d[p], reach[p], k[p])
        t = tangential[p] * side[p] * max(facing, 0.0)
        fx, fy, fz = w * (nx + t * nz), w * (ny + t * 0.0), w * (nz + t * -nx)  # normal + t·right(normal)
        if len(radius) and (facing <= 0 or d[p] * d[p] * (1 - facing * facing) >= radius[p] * radius[p]):
            against = min(fx * ex + fy * ey + fz * ez, 0.0)
            turning = min(max((facing - alongside) / (1 - alongside), 0.0), 1.0)  # a wall along the way (a corridor's) steers none
            fx, fy, fz = (fx - against * ex) * turning, (fy - against * ey) * turning, (fz - against * ez) * turning
        force[a, 0] += fx
        force[a, 1] += fy
        force[a, 2] += fz


@njit(cache=True)
def apart(push, delta, dist, radius, i, j, beside, out):
    """`fields.apart` into `out` (a copy of `push`): for each pair within `beside` of the smaller
    radius of touching, i's push loses its part towards j, then j's its part towards i (each from
    the push as given)."""
    for towards in (1.0, -1.0):
        for k in range(len(i)):
            p, q = i[k], j[k]
            if not dist[k] - radius[p] - radius[q] < beside * min(radius[p], radius[q]):
                continue
            m = max(dist[k], 1e-12)
            ux, uy, uz = delta[k, 0] / m, delta[k, 1] / m, delta[k, 2] / m  # from i towards j
            a = p if towards > 0 else q
            along = push[a, 0] * ux + push[a, 1] * uy + push[a, 2] * uz
            along = max(along, 0.0) if towards > 0 else min(along, 0.0)
            out[a, 0] -= along * ux
            out[a, 1] -= along * uy
            out[a, 2] -= along * uz
