"""Avoidance: attraction to the goal and the paper's repulsive field (eq. 6), over numpy state arrays.

Each repulsion points away from the object ("180 degrees", along the outward normal at the nearest
point) with magnitude `k·(D-d)/D` inside the range D and zero outside. When the object lies ahead,
a share `tangential` of the same magnitude is added sideways, which unlocks the dead-locks pure
potential fields stall in (a symmetric head-on meeting, an obstacle straight in front of the goal):
- from another agent, always to the agent's right (about +Y): both sidestep the same way, and a
  crowd crossing itself turns into a roundabout instead of a jam;
- from an obstacle, round its nearer side (away from its centre), to the right when it stands
  within `BIAS` of dead ahead; the side is chosen when the obstacle comes within range and kept
  until it leaves it.
"""

from __future__ import annotations

import numpy as np

from . import kernels

BIAS = 0.2  # |lateral share of the normal| below which an obstacle counts as dead ahead
HOLD = 0.75  # the largest share of the attraction's speed that repulsions may take back
ALONGSIDE = 0.1  # an object the way passes by steers by the share of its repulsion the way turns towards it, beyond this cos (6 degrees)
IN_WAY = 0.8  # a body stands in an agent's way when its line passes closer than this share of their two radii (people walk staggered)
PINNED = 1.05  # the share for an agent with a wall at its side: it cannot step aside, so a body beside it ahead is in its way
BESIDE = 0.5  # a body within this share of the smaller radius of touching stands beside an agent: nothing presses the two together


def right_of(normal):
    """`+Y × n`: the horizontal direction to the right of an agent facing along `-n`."""
    right = np.zeros_like(normal)
    right[..., 0] = normal[..., 2]
    right[..., 2] = -normal[..., 0]
    return right


def attraction(positions, goals, max_speed, slowdown_distance, step, route=None, through=None):
    """Unit direction to the goal (or along the way `route(positions, straight)` gives), the
    attraction velocity (full speed, slowing inside `slowdown_distance`, never overshooting the goal
    within one step) and the approach factor `min(1, distance / slowdown_distance)` that scales the
    repulsions near the goal. The agents `through` (N,) bool head for an exit: they keep full speed
    and the full repulsions up to it (they leave on reaching it, before its point)."""
    to_goal = goals - positions
    dist = np.sqrt(np.einsum("ij,ij->i", to_goal, to_goal))
    direction = to_goal / np.maximum(dist, 1e-12)[:, None]
    if route is not None:
        direction = route(positions, direction)
    approach = np.minimum(dist / slowdown_distance, 1.0)
    speed = np.minimum(max_speed * approach, dist / step)
    if through is not None:
        approach = np.where(through, 1.0, approach)
        speed = np.where(through, max_speed, speed)
    return direction, direction * speed[:, None], approach


def choose_sides(side, d, normal, reach, direction):
    """The side each agent passes an obstacle on, per (agent, obstacle) pair: +1 right, -1 left, 0
    out of range; `side` is the pair's side so far (0: none), `reach` and `direction` the agent's.
    Chosen when the obstacle comes within range and kept until it leaves it, so an agent sliding
    along a face never dithers between the two."""
    in_range = d <= reach
    lateral = np.einsum("pi,pi->p", normal, right_of(-direction))  # > 0: the obstacle lies to the left
    fresh = in_range & (side == 0)
    return np.where(fresh, np.where(lateral >= -BIAS, 1.0, -1.0), np.where(in_range, side, 0.0))


def obstacle_field(agent, d, normal, reach, k, direction, tangential, side, radius=None):
    """Summed repulsion (N, 3) on N agents (N = len(direction)) from the (agent, obstacle) pairs
    `agent`, at distances `d` with normals `normal`, the agent's range `reach` and the obstacle's
    value `k` (all per pair), sidestepping on the chosen `side` by the share `tangential`. With the
    body's `radius` (per pair), an object that the way ahead passes by (its nearest point farther
    than the radius from the line of the way) steers the agent but does not brake it: the part of
    its repulsion against the way is left out, and the rest counts as far as the way turns towards
    the object, so a door's posts centre an agent without slowing it and a corridor's walls, which
    the way runs along, do not push it to the middle."""
    force = np.zeros((len(direction), 3))
    n = len(agent)
    kernels.obstacle_field(np.asarray(agent, np.int64), np.asarray(d, float), np.ascontiguousarray(normal, float), kernels.each(reach, n), kernels.each(k, n),
                           np.ascontiguousarray(direction, float), kernels.each(tangential, n), kernels.each(side, n),
                           np.empty(0) if radius is None else np.asarray(radius, float), ALONGSIDE, force)
    return force


def pair_field(delta, dist, radius, reach, k, direction, i, j, tangential):
    """Summed repulsion (N, 3) between agents over the pairs (i, j) with offsets `delta = p_j - p_i`:
    each agent feels the other's body (eq. 6 with d the gap to its surface), and sidesteps to its
    right by the share `tangential` (one number, or one per pair) where the other lies ahead. The
    hot loop of crowds: compiled (`kernels.pair_field`)."""
    force = np.zeros_like(direction, dtype=float)
    kernels.pair_field(np.ascontiguousarray(delta, float), np.asarray(dist, float), radius, reach, np.asarray(k, float), direction,
                       np.asarray(i, np.int64), np.asarray(j, np.int64), kernels.each(tangential, len(i)), force)
    return force


def keep_progress(push, attraction, share=HOLD):
    """The repulsion `push`, scaled down where it exceeds `share` (default `HOLD`) of the
    attraction's speed: the field bends and slows an agent but never holds it still or turns it
    back (scaling keeps the push's own direction, so a strong push adds no sideways swing)."""
    speed = np.sqrt(np.einsum("ij,ij->i", attraction, attraction))
    size = np.sqrt(np.einsum("ij,ij->i", push, push))
    scale = np.minimum(1.0, share * speed / np.maximum(size, 1e-12))
    return push * scale[:, None]


def clamp(velocity, max_speed):
    """Scale each velocity down to at most its agent's maximum speed."""
    speed = np.sqrt(np.einsum("ij,ij->i", velocity, velocity))
    return velocity * np.minimum(1.0, max_speed / np.maximum(speed, 1e-12))[:, None]


def apart(push, delta, dist, radius, i, j) -> np.ndarray:
    """The pushes (N, 3) without their parts towards a body beside the agent (the pairs (i, j),
    offsets `delta = p_j - p_i`, within `BESIDE` of touching): the walls' fields centre people in a
    door, and would press two side by side in it into each other, an arch that holds."""
    out = np.array(push, float)
    kernels.apart(np.ascontiguousarray(push, float), np.ascontiguousarray(delta, float), np.asarray(dist, float), radius, np.asarray(i, np.int64),
                  np.asarray(j, np.int64), BESIDE, out)
    return out


def headway(way, velocity, delta, dist2, radius, i, j, time_gap, left, passed=None, pinned=None, goal=None):
    """Per agent, the speed (N,) at which it closes the gap to the body in its way ahead (along its
    unit direction `way` (N, 3) to the goal) within `time_gap` (+inf where nothing is in its way):
    the collision-free speed model's `gap / T`. A body counts as in the way when the line passes
    it closer than `IN_WAY` of the two radii: one offset by more is passed with a slight sidestep
    that the contacts let slide, so that a crowd walks staggered (the zipper of a bottleneck)
    rather than in single file; for an agent `pinned` (N,) by a wall at its side, which has no room
    to sidestep, closer than `PINNED` of them (two side by side at a door just as wide as they are
    go one after the other). An agent waits only for those with less `left`
    (N,) to go than itself (ties: the lower index first): a total order, so that no ring of agents
    each waiting for the next forms; one in the way of an agent that goes first is pushed aside by
    the contacts. Nobody waits for one coming towards it (its `velocity` against the way) bound
    for another `goal` (N, ids; default: each its own): the two pass each other or the contacts
    sort them out. Two bound for one goal whose ways meet (at a door's mouth, where the routes
    turn to its middle) go one after the other instead of pressing into each other. Where
    `passed` (per pair) is true for the pair's first or second agent, it does not wait for the
    other: that one has arrived, and the agent walks round it (or, bound for the same goal, joins
    the crowd there)."""
    cap = np.full(len(way), np.inf)
    no = np.zeros(len(i), bool)
    passed_i, passed_j = (no, no) if passed is None else (np.asarray(passed[0], bool), np.asarray(passed[1], bool))
    kernels.headway(way, velocity, np.ascontiguousarray(delta, float), dist2, radius, np.asarray(i, np.int64), np.asarray(j, np.int64),
                    float(time_gap), left, passed_i, passed_j, np.where(pinned, PINNED, IN_WAY) if pinned is not None else np.full(len(way), IN_WAY),
                    np.arange(len(way)) if goal is None else np.asarray(goal, np.int64), cap)
    return cap
