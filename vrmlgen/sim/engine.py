"""The engine: attraction plus repulsive fields, then a step that never lets bodies overlap.

Each sub-step (1) pushes agents out of dynamic obstacles that moved into them, (2) computes the
velocity `attraction + Σ repulsion` clamped to the maximum speed, (3) proposes the step, relaxes
it against obstacles and other agents (Jacobi projections; agents pushed by a moving obstacle push
on) and (4) checks it with SPD/SSD: an agent whose step would still penetrate a static obstacle or
another agent keeps its previous position, repeated until none does. Previous positions were valid,
so no such overlap can appear. Only a moving obstacle that pins an agent against something can
overlap it, and that contact is recorded.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario.model import Scenario
from . import fields, neighbors
from .obstacles import ObstacleSet

SKIN = 1e-6  # projections aim this far beyond contact, so a resolved step passes the strict check
RELAX_ITERATIONS = 16  # passes at most; a pass that pushes nothing ends the relaxation


class Simulation:
    """Step a scenario forward: `step()` advances one time step; read `positions`, `headings`, `t`."""

    def __init__(self, scenario: Scenario, search=None):
        agents, fp = scenario.agents, scenario.field
        self.field = fp
        self.dt = scenario.world.time_step
        self.n = len(agents)
        self.positions = np.array([a.start for a in agents], float).reshape(-1, 3)
        self.goals = np.array([a.goal for a in agents], float).reshape(-1, 3)
        self.radius = np.array([a.radius for a in agents], float)
        self.sensor = np.array([a.sensor_radius for a in agents], float)
        self.max_speed = np.array([a.max_speed for a in agents], float)
        self.start_time = np.array([a.start_time for a in agents], float)
        self.agent_k = np.array(
            [0.0 if not (fp.agents_repel and a.repulsive) else (fp.agent_repulsion if a.repulsion is None else a.repulsion) for a in agents]
        )
        self.obstacles = ObstacleSet(scenario.obstacles, fp.obstacle_repulsion)
        bounds = scenario.world.bounds
        self.bounds = None if bounds is None else (np.array([bounds[0], -np.inf, bounds[2]]), np.array([bounds[1], np.inf, bounds[3]]))
        self.arrived = np.zeros(self.n, bool)
        self.sides = np.zeros((self.n, len(self.obstacles)))  # the side each agent passes each obstacle on
        self.t = 0.0
        self.rng = np.random.default_rng(scenario.world.seed)
        to_goal = self.goals - self.positions
        self.headings = np.arctan2(-to_goal[:, 2], to_goal[:, 0])
        fastest = max(float(self.max_speed.max(initial=0.0)), self.obstacles.max_speed)
        # no body moves more than its radius in a sub-step, so nothing tunnels through a wall
        self.substeps = max(1, math.ceil(fastest * self.dt / float(self.radius.min(initial=1.0)) - 1e-9))
        self.h = self.dt / self.substeps
        self.cap = 2.0 * float(self.max_speed.max(initial=0.0)) * self.h  # longest move of a relaxed step
        r_max = float(self.radius.max(initial=0.0))
        self.reach = max(float(self.sensor.max(initial=0.0)) + r_max, 2 * r_max + 2 * self.cap) + SKIN
        # farther than this from an obstacle, an agent neither feels it nor can touch it this sub-step
        self.obstacle_reach = np.maximum(self.sensor, self.radius + self.cap) + SKIN
        self.search = search or neighbors.for_size(self.n)
        self._any_dynamic = bool(self.obstacles.dynamic.any())
        self._static = ~self.obstacles.dynamic

    def step(self) -> None:
        """Advance one time step (several sub-steps if the speeds demand it)."""
        for _ in range(self.substeps):
            self._substep()

    def _substep(self) -> None:
        t1 = self.t + self.h
        centers = self.obstacles.centers(t1)
        previous = pos = self.positions  # free of any overlap with static obstacles and agents
        d, normal = self.obstacles.surface(pos, centers, self.obstacle_reach)
        movable = active = (self.start_time <= self.t + 1e-12) & ~self.arrived
        if self._any_dynamic:
            depth = np.maximum(self.radius[:, None] + SKIN - d, 0.0)
            if depth.any():  # a moving obstacle ran into agents: push them out of its way
                pos = pos + np.einsum("nm,nmi->ni", depth, normal)
                movable = active | depth.any(axis=1)  # pushed agents may push on in the relaxation
                d, normal = self.obstacles.surface(pos, centers, self.obstacle_reach)
        i, j, delta, dist2 = self.search.pairs(pos, self.reach)
        velocity = self._velocity(pos, d, normal, active, i, j, delta, dist2)
        # only these agents can reach an obstacle within one relaxed step (at most `cap` long)
        near = (d < self.radius[:, None] + self.cap + SKIN).any(axis=1)
        target = self.radius[i] + self.radius[j] + SKIN
        close = np.flatnonzero(dist2 <= (target + 2 * self.cap) ** 2)
        i, j, target = i[close], j[close], target[close]
        new = self._relax(pos, pos + velocity * self.h, centers, movable, near, i, j, target)
        new = self._keep_valid(previous, new, centers, near, i, j)
        moved = new - previous
        turning = np.einsum("ij,ij->i", moved, moved) > 1e-18
        self.headings = np.where(turning, np.arctan2(-moved[:, 2], moved[:, 0]), self.headings)
        self.positions = new
        self.t = t1
        gap = self.goals - new
        self.arrived |= active & (np.einsum("ij,ij->i", gap, gap) <= self.field.arrival_tolerance**2)

    def _velocity(self, pos, d, normal, active, i, j, delta, dist2) -> np.ndarray:
        fp = self.field
        direction, velocity, approach = fields.attraction(pos, self.goals, self.max_speed, fp.slowdown_distance, self.h)
        push = np.zeros_like(pos)
        if len(self.obstacles):
            self.sides = fields.choose_sides(self.sides, d, normal, self.sensor, direction)
            if self.sides.any():
                push += fields.obstacle_field(d, normal, self.sensor, self.obstacles.repulsion, direction, fp.tangential, self.sides)
        if len(i) and self.agent_k.any():
            push += fields.pair_field(delta, np.sqrt(dist2), self.radius, self.sensor, self.agent_k, direction, i, j, fp.tangential)
        # repulsions fade over the last `slowdown_distance` so that a goal beside an object is reachable
        velocity = velocity + push * approach[:, None]
        if fp.jitter:
            velocity = velocity + self.rng.normal(0.0, fp.jitter, (self.n, 3)) * (1.0, 0.0, 1.0)
        velocity = fields.clamp(velocity, self.max_speed)
        velocity[~active] = 0.0
        return velocity

    def _relax(self, pos, new, centers, active, near, i, j, target) -> np.ndarray:
        """Jacobi projections of the proposed step against obstacles, agents and bounds, until
        nothing penetrates (or RELAX_ITERATIONS passes); only `active` agents move."""
        rows = np.flatnonzero(active & near)
        if not (len(rows) or len(i)):  # nothing within reach: the step stands (it is at most `cap` long)
            return new if self.bounds is None else np.clip(new, *self.bounds)
        if len(i):
            move_i, move_j = active[i].astype(float), active[j].astype(float)
            total = np.maximum(move_i + move_j, 1.0)
            share_i, share_j = move_i / total, move_j / total
        for _ in range(RELAX_ITERATIONS):
            pushed = False
            if len(rows):
                d, normal = self.obstacles.surface(new[rows], centers)
                depth = np.maximum(self.radius[rows, None] + SKIN - d, 0.0)
                if depth.any():
                    new[rows] += np.einsum("nm,nmi->ni", depth, normal)
                    pushed = True
            if len(i):
                delta = new[j] - new[i]
                dist = np.sqrt(np.einsum("ij,ij->i", delta, delta))
                hit = np.flatnonzero(dist < target)
                if len(hit):
                    push = delta[hit] * ((target[hit] - dist[hit]) / np.maximum(dist[hit], 1e-12))[:, None]
                    a, b = i[hit], j[hit]
                    np.subtract.at(new, a, push * share_i[hit, None])
                    np.add.at(new, b, push * share_j[hit, None])
                    pushed = True
            if not pushed:
                break
        if self.bounds is not None:
            new = np.clip(new, *self.bounds)
        step = new - pos
        length = np.sqrt(np.einsum("ij,ij->i", step, step))
        too_far = length > self.cap
        if too_far.any():
            new[too_far] = pos[too_far] + step[too_far] * (self.cap / length[too_far])[:, None]
        return new

    def _keep_valid(self, pos, new, centers, near, i, j) -> np.ndarray:
        """Undo the step of every agent that would penetrate a static obstacle or another agent,
        until none does (`pos` is free of both). A moving obstacle that pins an agent against
        something else overlaps it: the analysis records that contact."""
        if not (len(i) or near.any()):
            return new
        kept = np.zeros(self.n, bool)
        while True:
            bad = self._penetrating(pos, new, centers, near, i, j) & ~kept
            if not bad.any():
                return new
            new = np.where(bad[:, None], pos, new)
            kept |= bad

    def _penetrating(self, before, pos, centers, near, i, j) -> np.ndarray:
        """Agents to send back: those inside a static obstacle, and of each overlapping pair the one
        that moved farther (sending back one at a time lets the other go on, so that a pressed
        group does not freeze)."""
        bad = np.zeros(self.n, bool)
        rows = np.flatnonzero(near)
        if len(rows):
            d, _ = self.obstacles.surface(pos[rows], centers)
            bad[rows] = (d[:, self._static] < self.radius[rows, None]).any(axis=1)
        if len(i):
            delta = pos[j] - pos[i]
            overlap = np.flatnonzero(np.einsum("ij,ij->i", delta, delta) < (self.radius[i] + self.radius[j]) ** 2)
            if len(overlap):
                step = pos - before
                moved = np.einsum("ij,ij->i", step, step)
                a, b = i[overlap], j[overlap]
                bad[np.where(moved[a] > moved[b], a, b)] = True
        return bad
