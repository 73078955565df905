"""Compiled loops (numba, cached on first use) for the parts of a step that are sequential by nature."""

from __future__ import annotations

import numpy as np
from numba import njit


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
