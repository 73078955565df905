"""The engine: attraction along the way (straight, or routed round walls), bent by the repulsive
fields and held to the gap ahead, then a step that never lets bodies overlap or outrun their speed.

Ground agents move in the x-z plane at their start height; free agents in 3D. Each sub-step
(1) pushes agents out of dynamic obstacles that moved into them, (2) computes the velocity: the
attraction bent by the repulsions (which never hold an agent still; other people only steer),
clamped to the maximum speed and to the headway (`gap / time_gap` to the body in the way), then
made collision-free by speculative contact constraints (`kernels.speculative_contacts`), (3)
proposes the step and relaxes it against obstacles and other agents (Jacobi projections, each pass
ending with the speed limit; agents pushed by a moving obstacle push on) and (4) checks it with
SPD/SSD: an agent whose step would still penetrate a static obstacle or another agent takes half of
it, then less, and at last none, until none does. Previous positions were valid, so no such overlap
can appear. Only a moving obstacle that pins an agent against something can overlap it, and that
contact is recorded. Each step ends with the arrivals, the departures and, now and then, the routes
brought up to date.

An agent sent to an exit walks at full speed to the exit's point (no slowing near it) and leaves
once its body reaches the exit (`exits.Exits`): from then on it is `gone`, inactive, left out of
every agent pair and agent-obstacle pair, and parked for the neighbour searches at a spot of its own
far away (`PARK`), while `positions` keeps where it left and `exit_step` the step it left after.
Someone who may leave by any of several exits heads for the one `choice.ExitChoice` picks, picked
again every `choice.EVERY` seconds.

A person released by a source is `waiting` until its release time has come and no body (nor
moving obstacle) stands on its spot: out of the simulation as the gone are, at its spot in
`positions`; `enter_step` is the step it entered after. Those due at once are looked up in one
neighbour query, then let in in the order of release, none onto another let in before it.

Someone on a journey heads for its stage (`journeys.Journeys`): it walks through a waypoint's
point, or an area's, as through an exit's, and stands at its spot in a waiting area as at a goal;
each step ends with the journeys moved on, a changed stage a changed goal (and route). Only once
its journey is done does it head for its goal or exit, and only then may it leave or choose.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario.model import Scenario
from . import choice, fields, kernels, neighbors
from .exits import Exits
from .journeys import Journeys
from .navigation import Navigation
from .obstacles import ObstacleSet

SKIN = 1e-6  # projections aim this far beyond contact, so a resolved step passes the strict check
RELAX_ITERATIONS = 16  # passes at most; a pass that pushes nothing ends the relaxation
CONTACT_PASSES = 500  # Gauss-Seidel passes over the contact constraints at most (most sub-steps converge in a few)
REFRESH = 0.25  # s: how often each agent's way is looked at again
STANDING = 0.1  # m/s: slower than this over a step, an agent stands
REST = 2.0  # s: standing this long in the crowd at a shared goal, an agent stops pressing on it
GATHER = 0.5  # a gap below this share of the smaller radius: two people stand together
NO_PAIRS = (np.empty(0, int), np.empty(0, int), np.empty(0), np.empty((0, 3)))  # (agent, obstacle, d, n) without obstacles
SHORTEST = 1 / 8  # a step that still penetrates is halved down to this share of it, then undone
PARK = 1e7  # m: gone agents wait out the run for the neighbour searches at x = PARK + k·spacing, z = PARK, out of everyone's reach
PINNED_ROOM = 0.4  # a static obstacle within this share of the radius of an agent's side leaves it no room to step aside
SIDE = 0.7  # |cos| between an obstacle's normal and the way below which it stands at the agent's side (not straight ahead or behind)
MIN_SLOPE = 0.04  # a ground agent pushed out along a surface this steep (|n_xz|² below it) moves at most 25 x the depth


class Simulation:
    """Step a scenario forward: `step()` advances one time step; read `positions`, `headings`, `t`."""

    def __init__(self, scenario: Scenario, search=None):
        agents, fp = scenario.agents, scenario.field
        self.field = fp
        self.dt = scenario.world.time_step
        self.n = len(agents)
        self.positions = np.array([a.start for a in agents], float).reshape(-1, 3)
        self.goals = np.array([a.goal for a in agents], float).reshape(-1, 3)
        self._final_goals = self.goals.copy()  # (N, 3) the goals past the journeys
        self.radius = np.array([a.radius for a in agents], float)
        self.sensor = np.array([a.sensor_radius for a in agents], float)
        self.max_speed = np.array([a.max_speed for a in agents], float)
        self.start_time = np.array([a.start_time for a in agents], float)
        self.agent_k = np.array(
            [0.0 if not (fp.agents_repel and a.repulsive) else (fp.agent_repulsion if a.repulsion is None else a.repulsion) for a in agents]
        )
        self.ground = np.array([(a.motion or scenario.world.motion) == "ground" for a in agents], bool)
        self.axes = np.where(self.ground[:, None], (1.0, 0.0, 1.0), 1.0)  # the directions each agent may move in
        # every agent walks at one height: no pair of agents is offset in y, nor pushes along it
        self._level = bool(self.ground.all() and (self.positions[:, 1] == self.positions[:1, 1]).all())
        self.obstacles = ObstacleSet(scenario.obstacles, fp.obstacle_repulsion)
        bounds = scenario.world.bounds
        self.bounds = None if bounds is None else (np.array([bounds[0], -np.inf, bounds[2]]), np.array([bounds[1], np.inf, bounds[3]]))
        self.t = 0.0
        self.rng = np.random.default_rng(scenario.world.seed)
        to_goal = self.goals - self.positions
        self.headings = np.arctan2(-to_goal[:, 2], to_goal[:, 0])
        fastest = max(float(self.max_speed.max(initial=0.0)), self.obstacles.max_speed)
        # no body moves more than its radius in a sub-step, so nothing tunnels through a wall
        self.substeps = max(1, math.ceil(fastest * self.dt / float(self.radius.min(initial=1.0)) - 1e-9))
        self.h = self.dt / self.substeps
        self.step_cap = self.max_speed * self.h  # the speed limit holds for the resolved step too
        self.cap = float(self.step_cap.max(initial=0.0))
        r_max = float(self.radius.max(initial=0.0))
        self.reach = max(float(self.sensor.max(initial=0.0)) + r_max, 2 * r_max + 2 * self.cap) + SKIN
        # farther than this from an obstacle, an agent neither feels it nor can touch it this sub-step
        self.obstacle_reach = np.maximum(self.sensor, self.radius + self.cap) + SKIN
        self.near_obstacles = neighbors.NearObstacles(self.obstacles, self.obstacle_reach)
        self._sides = (np.empty(0, np.int64), np.empty(0))  # the side each agent passes each obstacle in range on: keys a·M + m, sides
        self.goal_radius = np.array([a.goal_radius or fp.arrival_tolerance for a in agents], float)
        self._final_radius = self.goal_radius.copy()  # (N,) the goal regions past the journeys
        self.exits = Exits(scenario)
        self.journeys = None
        if any(a.journey for a in agents):
            self.journeys = Journeys(scenario, self.positions, self.obstacles)
            on = np.flatnonzero(self.journeys.current() >= 0)
            self.goals[on] = self.journeys.goals(on)
            self.goal_radius[on] = fp.arrival_tolerance
            to_goal = self.goals[on] - self.positions[on]  # facing the first stage
            self.headings[on] = np.arctan2(-to_goal[:, 2], to_goal[:, 0])
        self._journeying = np.zeros(self.n, bool) if self.journeys is None else self.journeys.current() >= 0  # (N,) its journey not done
        self._leaving = (self.exits.of >= 0) & ~self._journeying  # (N,) heads for an exit: walks through its point, never gathers at it
        self._through = self._leaving if self.journeys is None else self._leaving | self.journeys.through()  # (N,) walks through its goal point
        self.gone = np.zeros(self.n, bool)  # (N,) has left by its exit: out of the simulation
        self.exit_step = np.full(self.n, -1)  # (N,) the step after which it left (0: at the start), -1 while in
        self.waiting = np.array([a.source is not None for a in agents], bool).reshape(-1)  # (N,) released by a source, not in yet
        self.enter_step = np.zeros(self.n, int)  # (N,) the step after which it entered (0: in from the start)
        self._out = self.gone | self.waiting  # (N,) out of the simulation: left, or not in yet
        self._steps = 0
        self._regoal()
        gap = self.goals - self.positions
        self.arrived = np.einsum("ij,ij->i", gap, gap) <= self.goal_radius**2  # in the goal region, or standing in the crowd gathered at a shared goal
        self._at_rest = np.zeros(self.n, bool)  # (N,) arrived and standing in the crowd at a shared goal for REST: stands until something moves it
        self._still = np.zeros(self.n)  # (N,) s: how long each agent has stood
        self.time_gap = fp.time_gap
        self.search = search or neighbors.for_size(self.n)
        self._any_dynamic = bool(self.obstacles.dynamic.any())
        self._static = ~self.obstacles.dynamic
        # the route goes round what the field is meant to avoid: static obstacles that are repulsive
        walls = self._static & np.array([o.repulsive for o in scenario.obstacles], bool)
        self.navigation = self._navigation(scenario, walls) if fp.navigation and walls.any() and self.ground.any() else None
        self._route = None if self.navigation is None else self.navigation.directions
        self._refresh_every = max(1, round(REFRESH / self.dt))
        # the sidestep round obstacles unlocks a pure field's dead-locks; with navigation a ground
        # agent has none among the static obstacles (its way is clear or routed round them), and the
        # sidestep could only push it at a wall: it is kept for the moving obstacles the route ignores
        self._routed_past = self.ground & fp.navigation
        spacing = 2 * self.reach + 4 * max(1.0, getattr(self.search, "skin", 0.0))  # beyond any search's reach and skin
        self._parking = np.column_stack([PARK + spacing * np.arange(self.n), self.positions[:, 1], np.full(self.n, PARK)])
        self.choice = None
        if self.exits.choosing.any():
            nearest = np.array([a.exit_choice == "nearest" for a in agents], bool)
            self.choice = choice.ExitChoice(self.exits, self.radius, self.sensor, self.max_speed, self.ground, nearest, self.navigation)
        self._choose_every = max(1, round(choice.EVERY / self.dt))
        self._enter()
        if self.journeys is not None:
            self._journey()
        self._leave()
        self._choose(np.arange(self.n))

    @property
    def at_goal(self) -> np.ndarray:
        """(N,) arrived, its journey (if any) done: `arrived` less those still on a stage."""
        return self.arrived & ~self._journeying

    def _regoal(self) -> None:
        """The goals' ids (one per goal point) and who gathers with others at its goal, after goals changed."""
        self.goal_id = np.unique(self.goals, axis=0, return_inverse=True)[1].reshape(-1)
        self._shared = (np.bincount(self.goal_id, minlength=self.n)[self.goal_id] > 1) & ~self._through  # (N,) gathers with others at its goal
        self._shared_goals = bool(self._shared.any())

    def _navigation(self, scenario, static):
        # the grid covers every exit's point where people choose among exits
        targets = self.exits.points if self.exits.choosing.any() or self.journeys is not None else np.empty((0, 2))
        if self.journeys is not None:  # and every stage's point and spot, and the exits people head for after them
            targets = np.vstack([targets, self.journeys.targets()])
        targets = np.insert(targets, 1, self.positions[0, 1], axis=1) if len(targets) else None
        return Navigation.among(self.obstacles, static, self.positions, self.goals, self.radius, self.sensor, self.ground, scenario.world.bounds, targets)

    def step(self) -> None:
        """Advance one time step (several sub-steps if the speeds demand it); then bring the routes up
        to date with where the agents stand."""
        before = self.positions
        for _ in range(self.substeps):
            self._substep()
        self._steps += 1
        self._arrive(before)
        self._leave()
        entered = self._enter()
        if self.journeys is not None:
            entered = np.concatenate([entered, self._journey()])
        if self._steps % self._choose_every == 0 or self.exits.choosing[entered].any():
            self._choose(entered)
        if self.navigation is not None:
            self.navigation.refresh(self.positions, self._refresh_every)

    def _journey(self) -> np.ndarray:
        """Move the journeys on (`journeys.Journeys.update`) and send whoever's stage changed to its
        new goal: a stage's point, its spot in a waiting area, or after the last stage its goal or exit
        (whose choice it then makes afresh); the indices of those now on their way out by an exit."""
        changed, done = self.journeys.update(self.t, self.positions, ~self._out, self._after_journey)
        if not len(changed):
            return done
        on = changed[self._journeying[changed] & (self.journeys.current()[changed] >= 0)]
        self.goals[on] = self.journeys.goals(on)
        self._journeying[done] = False
        leaving = done[self.exits.of[done] >= 0]
        self.goals[leaving, 0], self.goals[leaving, 2] = self.exits.points[self.exits.of[leaving]].T
        rest = done[self.exits.of[done] < 0]
        self.goals[rest] = self._final_goals[rest]
        self.goal_radius[done] = self._final_radius[done]
        self._leaving[leaving] = True
        self._through = self._leaving | self.journeys.through()
        self._regoal()
        gap = self.goals[changed] - self.positions[changed]
        self.arrived[changed] = np.einsum("ij,ij->i", gap, gap) <= self.goal_radius[changed] ** 2
        self._at_rest[changed], self._still[changed] = False, 0.0
        if self.navigation is not None:
            self.navigation.retarget(changed, self.positions)
        return leaving

    def _after_journey(self, agents) -> np.ndarray:
        """(A, 2) the x, z each of `agents` heads for after its journey: its exit's point, or its goal."""
        leaving = self.exits.of[agents] >= 0
        return np.where(leaving[:, None], self.exits.points[np.maximum(self.exits.of[agents], 0)] if len(self.exits.points) else 0.0,
                        self._final_goals[agents][:, [0, 2]])

    def _leave(self) -> None:
        """Take out of the simulation the agents whose bodies reach their exits now."""
        if not self.exits.any:
            return
        leaving = np.flatnonzero(self._leaving & ~self._out)
        if not len(leaving):  # nobody on the way out (all gone, or none in yet)
            return
        left = self.exits.reached(self.positions, self.radius, leaving)
        self.gone[left], self._out[left], self.exit_step[left] = True, True, self._steps
        if self.navigation is not None:
            self.navigation.forget(left)

    def _enter(self) -> np.ndarray:
        """Let in, in the order of release, the released people whose spot is free: no body within
        `contact_tolerance` of theirs, nor a moving obstacle; the indices let in."""
        due = np.flatnonzero(self.waiting & (self.start_time <= self.t + 1e-12))
        if not len(due):
            return due
        tol = self.field.contact_tolerance
        if self._any_dynamic:  # a moving obstacle on the spot keeps it taken
            rows, _, d, _ = self.obstacles.within(self.positions[due], self.obstacles.centers(self.t), self.radius[due] + tol, self.obstacles.dynamic)
            due = np.delete(due, rows[d < self.radius[due[rows]] + tol])
        entered = self._free(due, tol)
        self.waiting[entered], self._out[entered], self.enter_step[entered] = False, False, self._steps
        return entered

    def _free(self, due, tol) -> np.ndarray:
        """Those of `due` (in order of release) whose spot no body in the world stands on (within
        `tol` of theirs), nor one of `due` let in before them: one neighbour query for all of them,
        then, among those whose spots clash with each other, the earlier first."""
        from scipy.spatial import cKDTree

        inside = np.flatnonzero(~self._out)
        spots, reach = self.positions[due], self.radius[due] + tol
        if len(inside):
            pairs = cKDTree(self.positions[inside]).sparse_distance_matrix(cKDTree(spots), float(reach.max() + self.radius[inside].max()), output_type="ndarray")
            taken = pairs["v"] - self.radius[inside][pairs["i"]] < reach[pairs["j"]]
            due, spots, reach = (x[np.setdiff1d(np.arange(len(due)), pairs["j"][taken])] for x in (due, spots, reach))
        if len(due) < 2:
            return due
        pairs = cKDTree(spots).query_pairs(float(2 * reach.max()), output_type="ndarray")  # (P, 2), i < j: i released first
        clash = pairs[np.linalg.norm(spots[pairs[:, 0]] - spots[pairs[:, 1]], axis=1) < reach[pairs[:, 0]] + reach[pairs[:, 1]] - tol]
        if not len(clash):
            return due
        keep = np.ones(len(due), bool)
        for k in np.unique(clash.ravel()):  # only the few whose spots clash, in order of release
            if keep[k]:
                keep[clash[:, 1][clash[:, 0] == k]] = False
        return due[keep]

    def _choose(self, fresh) -> None:
        """Send everyone in who chooses among exits to the one `choice` picks; those `fresh`
        (indices: just in) choose anew, the others keep to their exit unless another gains `choice.SWITCH`."""
        if self.choice is None:
            return
        who = np.flatnonzero(self._leaving & ~self._out)
        picked = self.choice.decide(who, self.positions, np.where(np.isin(who, fresh), 0.0, choice.SWITCH))
        changed = np.flatnonzero(picked != self.exits.of[who])
        if not len(changed):
            return
        agents = who[changed]
        self.exits.of[agents] = picked[changed]
        self.goals[agents, 0], self.goals[agents, 2] = self.exits.points[picked[changed]].T
        self._regoal()
        if self.navigation is not None:
            self.navigation.retarget(agents, self.positions)

    def _in_play(self) -> np.ndarray:
        """`positions` with every agent out (gone, or not in yet) at its parking spot (what the neighbour searches see)."""
        return np.where(self._out[:, None], self._parking, self.positions) if self._out.any() else self.positions

    def _present(self, pairs, *columns):
        """`pairs` (a tuple of arrays) without those where an agent of the `columns` (indices into it) is out."""
        if not self._out.any():
            return pairs
        keep = np.flatnonzero(~np.logical_or.reduce([self._out[pairs[c]] for c in columns]))
        return tuple(array[keep] for array in pairs)

    def _substep(self) -> None:
        t1 = self.t + self.h
        if self._out.all():  # nobody in the world (all gone, or not in yet): only time passes
            self.t = t1
            return
        centers = self.obstacles.centers(t1)
        start = self.positions
        previous = pos = self._in_play()  # free of any overlap with static obstacles and agents
        near = self._present(self.near_obstacles.pairs(pos, centers), 0) if len(self.obstacles) else NO_PAIRS  # (agent, obstacle, d, n) within the obstacle reach
        gap = self.goals - pos
        settled = (np.einsum("ij,ij->i", gap, gap) <= self.field.arrival_tolerance**2) | self._at_rest  # at the goal: stands
        active = (self.start_time <= self.t + 1e-12) & ~self._out
        movable = active & ~settled
        if self._any_dynamic:
            a, _, d, normal = near
            depth = np.maximum(self.radius[a] + SKIN - d, 0.0)
            if depth.any():  # a moving obstacle ran into agents: push them out of its way
                pos = pos.copy()
                self._push_out(pos, a, depth, normal)
                movable = movable.copy()
                movable[a[depth > 0]] = True  # pushed agents may push on in the relaxation
                near = self._present(self.near_obstacles.pairs(pos, centers), 0)
        i, j, delta, dist2 = self._present(self.search.pairs(pos, self.reach), 0, 1)
        velocity = self._velocity(pos, near, movable, i, j, delta, dist2)
        # only these pairs can touch within one relaxed step (at most `cap` long)
        a, m, d, _ = near
        touch = np.flatnonzero(d < self.radius[a] + self.cap + SKIN)
        touch = a[touch], m[touch]
        target = self.radius[i] + self.radius[j] + SKIN
        close = np.flatnonzero(dist2 <= (target + 2 * self.cap) ** 2)
        i, j, target = i[close], j[close], target[close]
        new = self._relax(pos, pos + velocity * self.h, centers, movable, touch, i, j, target)
        static = self._static[touch[1]]
        new = self._keep_valid(previous, new, centers, (touch[0][static], touch[1][static]), i, j)
        new[self._out] = start[self._out]  # back from the parking spots (which a bound may have clipped)
        moved = new - start
        turning = np.einsum("ij,ij->i", moved, moved) > 1e-18
        self.headings = np.where(turning, np.arctan2(-moved[:, 2], moved[:, 0]), self.headings)
        self.positions = new
        self.t = t1

    def _push_out(self, pos, a, depth, normal) -> None:
        """Take agents `a` out of obstacles by `depth` (per pair) along the outward normals, in
        `pos`; a ground agent moves along the ground only, as far as that takes."""
        hit = np.flatnonzero(depth > 0)
        a, depth, flat = a[hit], depth[hit], normal[hit] * self.axes[a[hit]]
        rise = np.einsum("pi,pi->p", flat, flat)  # 1 for free agents; |n_xz|² for ground agents
        rows, owner = np.unique(a, return_inverse=True)
        move = np.zeros((len(rows), 3))
        np.add.at(move, owner, (depth / np.maximum(rise, MIN_SLOPE))[:, None] * flat)
        pos[rows] += move

    def _sides_of(self, a, m, d, normal, direction) -> np.ndarray:
        """The side each pair (a, m) passes on (`fields.choose_sides`), remembered for the next sub-step."""
        keys = a.astype(np.int64) * len(self.obstacles) + m
        known, sides = self._sides
        at, found = neighbors.lookup(known, keys)
        kept = np.zeros(len(keys))
        kept[found] = sides[at[found]]
        side = fields.choose_sides(kept, d, normal, self.sensor[a], direction[a])
        on = np.flatnonzero(side)
        self._sides = (keys[on], side[on])
        return side

    def _velocity(self, pos, near, active, i, j, delta, dist2) -> np.ndarray:
        """Where each agent heads and how fast: the attraction along its way, bent by the repulsive
        fields (eq. 6; other people only steer), no faster than the gap ahead allows within the
        time gap (`fields.headway`), then no faster towards any body than keeps it apart (`_contacts`)."""
        fp = self.field
        dist = np.sqrt(dist2)
        direction, velocity, approach = fields.attraction(pos, self.goals, self.max_speed, fp.slowdown_distance, self.h, self._route, self._through)
        push = np.zeros_like(pos)
        a, m, d, normal = near
        if len(a):
            side = self._sides_of(a, m, d, normal, direction)
            if side.any():
                tangential = np.where(self._routed_past[a] & self._static[m], 0.0, fp.tangential)
                push += fields.obstacle_field(a, d, normal, self.sensor[a], self.obstacles.repulsion[m], direction, tangential, side, self.radius[a])
                # the fields bend and slow an agent but never stop it or turn it back: only bodies block
                push = fields.keep_progress(push, velocity)
                if len(i):  # nor press it into a body beside it
                    push = fields.apart(push, delta, dist, self.radius, i, j)
        cap = self._headway(pos, direction, velocity, i, j, delta, dist2, self._pinned(near, direction)) if len(i) else None
        if len(i) and self.agent_k.any():
            # no sidestep round a crowd gathered at one's own goal: one joins it instead of circling it
            joining = (self.goal_id[i] == self.goal_id[j]) & (self.arrived[i] | self.arrived[j])
            crowd = fields.pair_field(delta, dist, self.radius, self.sensor, self.agent_k, direction, i, j,
                                      np.where(joining, 0.0, fp.tangential))
            # other people steer an agent, no faster sideways than the headway lets it walk on (one
            # held in a queue keeps its place in it); how fast it may go is the headway's to say
            crowd = crowd - np.einsum("ij,ij->i", crowd, direction)[:, None] * direction
            if len(a):  # nor into a wall beside it: one pressed there by others stays off the door post
                beside = np.flatnonzero(self._static[m] & (d < 1.5 * self.radius[a]))
                into = np.minimum(np.einsum("ij,ij->i", crowd[a[beside]], normal[beside]), 0.0)
                np.subtract.at(crowd, a[beside], into[:, None] * normal[beside])
            push += fields.keep_progress(crowd, fields.clamp(velocity, cap))
        # repulsions fade over the last `slowdown_distance` so that a goal beside an object is reachable
        velocity = (velocity + push * approach[:, None]) * self.axes
        if fp.jitter:
            velocity = velocity + self.rng.normal(0.0, fp.jitter, (self.n, 3)) * (1.0, 0.0, 1.0)
        velocity = fields.clamp(velocity, self.max_speed)
        velocity[~active] = 0.0
        if cap is not None:
            velocity = fields.clamp(velocity, cap)
        walls = np.flatnonzero((d < self.radius[a] + 2 * self.cap + SKIN) & self._static[m] & active[a]) if len(a) else np.empty(0, int)
        velocity = self._contacts(velocity, delta, dist, i, j, active, (a[walls], d[walls], normal[walls]))
        velocity[~active] = 0.0
        return velocity

    def _pinned(self, near, direction) -> np.ndarray:
        """(N,) whose side a static obstacle stands at (beside or ahead-beside, within
        `PINNED_ROOM` of the radius from its body), leaving it no room to step aside."""
        a, m, d, normal = near
        pinned = np.zeros(self.n, bool)
        beside = self._static[m] & (d < (1 + PINNED_ROOM) * self.radius[a]) & (np.abs(np.einsum("ij,ij->i", normal, direction[a])) < SIDE)
        pinned[a[beside]] = True
        return pinned

    def _headway(self, pos, direction, velocity, i, j, delta, dist2, pinned) -> np.ndarray:
        """Each agent's speed limit (N,): its maximum speed, or less where the body in its way
        (`fields.headway`) is nearer than the time gap lets it walk at that speed."""
        left = np.einsum("ij,ij->i", pos - self.goals, pos - self.goals)  # who goes first: the one nearer its goal (then the lower index)
        # nobody waits behind someone who has arrived: they walk round (or join the crowd at a shared goal)
        passed = (self.arrived[j], self.arrived[i])
        cap = fields.headway(direction, velocity, delta, dist2, self.radius, i, j, self.time_gap, left, passed, pinned, self.goal_id)
        return np.minimum(self.max_speed, cap)

    def _relax(self, pos, new, centers, active, touch, i, j, target) -> np.ndarray:
        """Jacobi projections of the proposed step against obstacles (the pairs `touch`), agents and
        bounds, each pass ending with the speed limit, until nothing penetrates (or RELAX_ITERATIONS
        passes); only `active` agents move."""
        mine = active[touch[0]]
        rows, which = touch[0][mine], touch[1][mine]
        if not (len(rows) or len(i)):  # nothing within reach: the step stands (it is at most `cap` long)
            return new if self.bounds is None else np.clip(new, *self.bounds)
        if len(i):
            share_i, share_j = self._shares(active, i, j)
            # two ground agents keep their heights: they part along the ground, as far as their heights ask
            level = self._level
            if not level:
                planar = self.ground[i] & self.ground[j]
                rise = np.where(planar, pos[j, 1] - pos[i, 1], 0.0)
                target = np.sqrt(np.maximum(target**2 - rise**2, 0.0))
                flat = np.where(planar[:, None], (1.0, 0.0, 1.0), 1.0)
        moving = np.zeros(self.n, bool)  # only these can be pushed past the speed limit
        moving[rows] = moving[i] = moving[j] = True
        moving = np.flatnonzero(moving)
        for _ in range(RELAX_ITERATIONS):
            pushed = False
            if len(rows):
                d, normal = self.obstacles.pair_surface(new[rows], which, centers)
                depth = np.maximum(self.radius[rows] + SKIN - d, 0.0)
                if depth.any():
                    self._push_out(new, rows, depth, normal)
                    pushed = True
            if len(i):
                delta = new[j] - new[i] if level else (new[j] - new[i]) * flat
                dist = np.sqrt(np.einsum("ij,ij->i", delta, delta))
                hit = np.flatnonzero(dist < target)
                if len(hit):
                    push = delta[hit] * ((target[hit] - dist[hit]) / np.maximum(dist[hit], 1e-12))[:, None]
                    a, b = i[hit], j[hit]
                    push_a, push_b = push * share_i[hit, None], push * share_j[hit, None]
                    if not level:
                        push_a, push_b = push_a * self.axes[a], push_b * self.axes[b]
                    np.subtract.at(new, a, push_a)
                    np.add.at(new, b, push_b)
                    pushed = True
            if not pushed:
                break
            self._within_speed(pos, new, moving)
        if self.bounds is not None:  # clipping only shortens a step
            new = np.clip(new, *self.bounds)
        return new

    def _within_speed(self, pos, new, rows) -> None:
        """Shorten in place every step of agents `rows` longer than the agent's `max_speed · h`."""
        step = new[rows] - pos[rows]
        length = np.sqrt(np.einsum("ij,ij->i", step, step))
        too_far = length > self.step_cap[rows]
        if too_far.any():
            k = rows[too_far]
            new[k] = pos[k] + step[too_far] * (self.step_cap[k] / length[too_far])[:, None]

    def _contacts(self, velocity, delta, dist, i, j, movable, walls) -> np.ndarray:
        """Bodies that could touch within the sub-step close in on each other (and on static
        obstacles, the pairs `walls`: agent, d, normal) no faster than their gap allows: the excess
        is taken off, shared between two agents that may move, so that bodies in contact slide past
        each other and follow instead of jamming (`kernels.speculative_contacts`)."""
        gap = dist - self.radius[i] - self.radius[j]
        near = np.flatnonzero(gap <= 2 * self.cap + self.field.contact_tolerance)
        w_agent, w_d, w_normal = walls
        if not (len(near) or len(w_agent)):
            return velocity
        a, b = i[near], j[near]
        u = delta[near] / np.maximum(dist[near], 1e-12)[:, None]  # from a towards b
        share = self._shares(movable, a, b)[0]
        out = velocity.copy()
        kernels.speculative_contacts(out, a.astype(np.int64), b.astype(np.int64), np.ascontiguousarray(u), np.maximum(gap[near] - 2 * SKIN, 0.0) / self.h, share,
                                     w_agent.astype(np.int64), np.ascontiguousarray(-w_normal * self.axes[w_agent]),
                                     np.maximum(w_d - self.radius[w_agent] - 2 * SKIN, 0.0) / self.h, self.max_speed, CONTACT_PASSES)
        return out if self._level else out * self.axes

    def _shares(self, active, i, j):
        """How much of a pair's separation each agent takes: none for one that may not move, nor for
        one that has arrived against one still coming (the newcomer walks round it, so that a crowd
        gathered at its goal grows at its edge and does not churn)."""
        move_i, move_j = active[i].astype(float), active[j].astype(float)
        arrived_i, arrived_j = self.arrived[i], self.arrived[j]
        move_i[arrived_i & ~arrived_j & active[j]] = 0.0
        move_j[arrived_j & ~arrived_i & active[i]] = 0.0
        total = np.maximum(move_i + move_j, 1.0)
        return move_i / total, move_j / total

    def _arrive(self, before) -> None:
        """Bring `arrived` up to date: in its goal region, or standing in the crowd gathered at a
        shared goal (touching, through others of that goal, someone in the region), so that people
        sent to one point count as arrived once they stand in the crowd round it."""
        gap = self.goals - self.positions
        left2 = np.einsum("ij,ij->i", gap, gap)
        region = left2 <= self.goal_radius**2
        if not self._shared_goals:
            self.arrived = region
            return
        moved = self.positions - before
        standing = np.einsum("ij,ij->i", moved, moved) <= (STANDING * self.dt) ** 2
        self._still = np.where(standing, self._still + self.dt, 0.0)
        # of a shared goal, one on the goal point or beside it (the point within GATHER of its
        # radius from its body: a ring of people round it that nobody can enter) is at it too
        region |= self._shared & (left2 <= ((1 + GATHER) * self.radius + self.field.arrival_tolerance) ** 2)
        if not region.any():
            self.arrived, self._at_rest = region, region
            return
        may = region | self.arrived | standing  # who may count as arrived through a neighbour
        i, j, _, dist2 = self.search.pairs(self._in_play(), self.reach)
        gathered = (self.goal_id[i] == self.goal_id[j]) & may[i] & may[j]
        gathered &= np.sqrt(dist2) - self.radius[i] - self.radius[j] <= GATHER * np.minimum(self.radius[i], self.radius[j])
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        graph = coo_matrix((np.ones(int(gathered.sum())), (i[gathered], j[gathered])), shape=(self.n, self.n))
        _, label = connected_components(graph, directed=False)
        self.arrived = np.isin(label, label[region]) & may
        # the gathered crowd, once it has settled, stands still instead of pressing on its goal
        # (which costs contacts and moves no one)
        self._at_rest = self.arrived & self._shared & (self._still >= REST)

    def _keep_valid(self, pos, new, centers, walls, i, j) -> np.ndarray:
        """Undo the step of every agent that would penetrate a static obstacle (of the pairs `walls`)
        or another agent, until none does (`pos` is free of both). A moving obstacle that pins an
        agent against something else overlaps it: the analysis records that contact."""
        if not (len(i) or len(walls[0])):
            return new
        share = np.ones(self.n)  # of each agent's step that it takes
        step = new - pos
        while True:
            bad = self._penetrating(pos, new, centers, walls, i, j) & (share > 0)
            if not bad.any():
                return new
            share[bad] = np.where(share[bad] > SHORTEST, share[bad] / 2, 0.0)
            new = pos + share[:, None] * step

    def _penetrating(self, before, pos, centers, walls, i, j) -> np.ndarray:
        """Agents to send back: those inside a static obstacle, and of each overlapping pair the one
        that moved farther (sending back one at a time lets the other go on, so that a pressed
        group does not freeze)."""
        bad = np.zeros(self.n, bool)
        rows, which = walls
        if len(rows):
            d, _ = self.obstacles.pair_surface(pos[rows], which, centers)
            bad[rows[d < self.radius[rows]]] = True
        if len(i):
            delta = pos[j] - pos[i]
            overlap = np.flatnonzero(np.einsum("ij,ij->i", delta, delta) < (self.radius[i] + self.radius[j]) ** 2)
            if len(overlap):
                step = pos - before
                moved = np.einsum("ij,ij->i", step, step)
                a, b = i[overlap], j[overlap]
                bad[np.where(moved[a] > moved[b], a, b)] = True
        return bad
