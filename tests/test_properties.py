"""Property tests of the engine over random scenarios (hypothesis).

1. No overlap, ever: at every recorded frame no two agents and no agent and obstacle overlap.
2. Determinism: the same scenario (and the same jitter seed) gives bit-identical trajectories.
3. Both neighbour searches (`AllPairs`, `KDTreePairs`) give bit-identical trajectories.
4. Reachable goals are reached: a lone agent past a few well-spaced convex obstacles, and agents
   swapping places across a circle in open space.
5. Ground agents never leave their height, and no step beats max_speed unless a moving obstacle
   pushed the agent (a `pushed` event).

Scenarios are drawn as the plain data of a scenario file (what `from_dict` reads), so a falsifying
example prints as a readable scenario. The overlap oracle is plain numpy written here, independent
of `vrmlgen.sim.detect`. `derandomize=True` makes every run (and CI) try the same examples.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from vrmlgen import ScenarioError, simulate
from vrmlgen.scenario.load import from_dict
from vrmlgen.sim.neighbors import AllPairs, KDTreePairs

PROPERTY = settings(max_examples=30, deadline=None, derandomize=True)
ROUNDING = 1e-9  # floating-point noise of the oracle's own formulas; a real overlap is a step deep
DYNAMIC_TOLERANCE = 1e-6  # agents are pushed out of a moving obstacle to within the engine's skin
MARGIN = 1e-3  # generated starts clear everything by this much, so validity never hinges on rounding
ARENA = 4.0  # generated starts, goals and obstacles lie in [-ARENA, ARENA] along x and z


# --- strategies: scenario data -------------------------------------------------------------------


def num(lo: float, hi: float):
    """A float in [lo, hi], rounded to millimetres so that falsifying examples read well."""
    return st.floats(lo, hi).map(lambda v: round(v, 3))


def point(y=(0.0, 1.2)):
    """A point in the arena with a height in `y`."""
    return st.tuples(num(-ARENA, ARENA), num(*y), num(-ARENA, ARENA)).map(list)


def obstacle(kind: str, **keys):
    """Obstacle data of type `kind` whose other keys are drawn from the strategies `keys`."""
    return st.fixed_dictionaries({"type": st.just(kind), **keys})


STATIC_OBSTACLES = st.one_of(
    obstacle("sphere", center=point((0.0, 1.5)), radius=num(0.3, 1.5)),
    obstacle("box", center=point((0.0, 1.5)), size=st.lists(num(0.2, 3.0), min_size=3, max_size=3), yaw=num(-180, 180)),
    obstacle("cylinder", center=point((0.0, 1.5)), radius=num(0.2, 1.2), height=num(0.5, 3.0)),
    obstacle("wall", start=point((0.0, 0.0)), end=point((0.0, 0.0)), height=num(0.5, 3.0), thickness=num(0.1, 0.5))
    .filter(lambda wall: wall["start"] != wall["end"]),
)

MOTIONS = st.fixed_dictionaries({
    "waypoints": st.lists(point(), min_size=1, max_size=3),
    "speed": num(0.1, 0.6),
    "mode": st.sampled_from(["once", "loop", "pingpong"]),
    "start_time": num(0.0, 1.0),
})


def rounded(v) -> list[float]:
    """A vector as a list of millimetre-rounded floats (scenario data)."""
    return [round(float(x), 3) for x in v]


def anchor(ob: dict) -> np.ndarray:
    """A point inside obstacle data `ob`: its centre (for a wall, the middle of its base line raised
    by half its height)."""
    if ob["type"] != "wall":
        return np.asarray(ob["center"], float)
    return (np.asarray(ob["start"], float) + ob["end"]) / 2 + (0.0, ob["height"] / 2, 0.0)


@st.composite
def moving_sphere(draw, agents: list[dict], obstacles: list[dict]):
    """A slowly moving sphere. Half the time it is aimed straight through an agent's start, and then
    half the time from the side away from the agent's nearest neighbour (an obstacle or another
    agent), so that it squeezes the agent against it."""
    ob = draw(obstacle("sphere", center=point(), radius=num(0.2, 0.8), motion=MOTIONS))
    if agents and draw(st.booleans()):
        target = draw(st.sampled_from(agents))
        at = np.asarray(target["start"], float)
        heading = math.radians(draw(num(-180, 180)))
        others = [anchor(o) for o in obstacles] + [np.asarray(a["start"], float) for a in agents if a is not target]
        if others and draw(st.booleans()):
            away = at - min(others, key=lambda q: np.linalg.norm(q - at))
            heading = math.atan2(away[2], away[0])
        distance = ob["radius"] + target["radius"] + draw(num(0.01, 1.0))
        center = at + (math.cos(heading) * distance, draw(num(-0.3, 0.3)), math.sin(heading) * distance)
        ob["center"] = rounded(center)
        ob["motion"]["waypoints"] = [rounded(2 * at - center), *ob["motion"]["waypoints"][1:]]
    return ob


@st.composite
def agent(draw, start=None):
    """Agent data without a name; a few agents set off late or never move."""
    radius = draw(num(0.15, 0.6))
    return {
        "start": draw(point()) if start is None else start,
        "goal": draw(point()),
        "radius": radius,
        "sensor_radius": round(radius + draw(num(0.0, 2.0)), 3),
        "max_speed": draw(num(0.3, 2.0)),
        "start_time": draw(st.sampled_from([0.0, 0.0, 0.0, 0.5, 100.0])),  # 100: parked all along
        "motion": draw(st.sampled_from(["ground", "ground", "free"])),
    }


def fields(draw, jitter: bool) -> dict:
    """The `field` table: repulsions on or off, with or without the sideways share and the noise."""
    return {
        "obstacle_repulsion": draw(st.sampled_from([0.0, 2.0, 10.0])),  # 0: only the hard step keeps agents out
        "agent_repulsion": draw(st.sampled_from([0.0, 1.0, 5.0])),
        "agents_repel": draw(st.booleans()),
        "tangential": draw(st.sampled_from([0.0, 1.0])),
        "jitter": draw(num(0.05, 0.5)) if jitter else 0.0,
    }


def placeable(candidate: dict, agents: list[dict], obstacles: list[dict]) -> bool:
    """Whether the agent's start clears the obstacles and the other agents, and its goal the static obstacles."""
    start, goal, r = np.array([candidate["start"]], float), np.array([candidate["goal"]], float), candidate["radius"]
    for ob in obstacles:
        if clearance(start, ob)[0] < r + MARGIN:
            return False
        if "motion" not in ob and clearance(goal, ob)[0] < r + MARGIN:
            return False
    return all(math.dist(candidate["start"], a["start"]) >= r + a["radius"] + MARGIN for a in agents)


def valid(data: dict) -> dict:
    """The data, after checking that `from_dict` accepts it (hypothesis rejects the example
    otherwise); a ground agent's goal is put at its start height first."""
    for a in data["agents"]:
        if a.get("motion", "ground") == "ground":
            a["goal"] = [a["goal"][0], a["start"][1], a["goal"][2]]
    try:
        from_dict(data)
    except ScenarioError:
        assume(False)
    return data


@st.composite
def scenarios(draw, max_agents: int = 8, max_obstacles: int = 5, jitter: bool = False):
    """1..max_agents agents among 0..max_obstacles static obstacles and maybe one slowly moving sphere.

    Candidate agents whose start overlaps something or whose goal lies inside a static obstacle are
    dropped. Half the time each agent heads for the next one's start, so that paths cross; some
    agents set off late or never (parked), and the moving sphere is often aimed at an agent."""
    world = {"duration": draw(num(1.0, 4.0)), "time_step": draw(st.sampled_from([0.05, 0.075, 0.1]))}
    if jitter:
        world["seed"] = draw(st.integers(0, 2**31))
    obstacles = draw(st.lists(STATIC_OBSTACLES, max_size=max_obstacles))
    candidates = draw(st.lists(agent(), min_size=1, max_size=max_agents))
    if draw(st.booleans()):
        for k, a in enumerate(candidates):
            a["goal"] = list(candidates[(k + 1) % len(candidates)]["start"])
    agents = []
    for a in candidates:
        if placeable(a, agents, obstacles):
            agents.append(a)
    if draw(st.booleans()):
        obstacles.append(draw(moving_sphere(agents, obstacles)))
        agents = [a for a in agents if placeable(a, [], obstacles[-1:])]
    for k, ob in enumerate(obstacles):
        ob["name"] = f"O{k}"
    agents = [{"name": f"A{k}", **a} for k, a in enumerate(agents)]
    assume(agents)
    return valid({"world": world, "field": fields(draw, jitter), "agents": agents, "obstacles": obstacles})


def beside(ob: dict, inside: np.ndarray, direction: np.ndarray, gap: float) -> np.ndarray:
    """The point `gap` from convex obstacle `ob` along `direction` from a point inside it (bisection)."""
    lo, hi = 0.0, 20.0
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if clearance([inside + mid * direction], ob)[0] < gap else (lo, mid)
    return inside + hi * direction


@st.composite
def squeezes(draw):
    """An agent right beside a static obstacle or another agent, and a slowly moving sphere that
    drives it towards that neighbour, head-on or glancing."""
    target = draw(agent())
    heading = math.radians(draw(num(-180, 180)))
    toward = np.array([math.cos(heading), 0.0, math.sin(heading)])  # from the agent to its neighbour
    reach = target["radius"] + draw(num(0.002, 0.3))  # from the agent's centre to the neighbour's surface
    obstacles, agents = [], [target]
    if draw(st.booleans()):
        ob = draw(STATIC_OBSTACLES)
        target["start"] = rounded(beside(ob, anchor(ob), -toward, reach))
        obstacles.append(ob)
    else:
        neighbour = draw(agent())
        target["start"] = rounded(np.asarray(neighbour["start"], float) - toward * (neighbour["radius"] + reach))
        agents.append(neighbour)
    sphere = draw(obstacle("sphere", radius=num(0.2, 0.8), motion=MOTIONS))
    at, side = np.asarray(target["start"], float), np.array([-toward[2], 0.0, toward[0]])
    center = at - toward * (sphere["radius"] + target["radius"] + draw(num(0.01, 0.5))) + side * draw(num(-0.5, 0.5))
    sphere["center"] = rounded(center)
    sphere["motion"]["waypoints"] = [rounded(center + 3 * toward), *sphere["motion"]["waypoints"][1:]]
    obstacles.append(sphere)
    assume(all(placeable(a, [], obstacles) for a in agents) and placeable(agents[-1], agents[:-1], []))
    for k, ob in enumerate(obstacles):
        ob["name"] = f"O{k}"
    world = {"duration": draw(num(2.0, 5.0)), "time_step": draw(st.sampled_from([0.05, 0.075, 0.1]))}
    agents = [{"name": f"A{k}", **a} for k, a in enumerate(agents)]
    return valid({"world": world, "field": fields(draw, jitter=False), "agents": agents, "obstacles": obstacles})


@st.composite
def crowds(draw):
    """5..40 agents on a jittered grid of 1-3 m (never overlapping) crossing each other in open
    space: to shuffled starts, to random points, or each to the mirror point through the middle."""
    n = draw(st.integers(5, 40))
    columns, spacing = math.ceil(math.sqrt(n)), draw(num(1.0, 3.0))
    offset = st.tuples(num(-0.09, 0.09), num(0.0, 0.3), num(-0.09, 0.09))
    starts = []
    for k in range(n):
        dx, y, dz = draw(offset)
        starts.append([round(k % columns * spacing + dx, 3), y, round(k // columns * spacing + dz, 3)])
    middle = np.mean(starts, axis=0) * (1.0, 0.0, 1.0)
    mirrored = [rounded(2 * middle - np.array(p) * (1.0, -1.0, 1.0)) for p in starts]
    goals = draw(st.one_of(st.permutations(starts), st.lists(point(), min_size=n, max_size=n), st.just(mirrored)))
    agents = []
    for k, (start, goal) in enumerate(zip(starts, goals)):
        a = draw(agent(start=start))
        agents.append({"name": f"A{k}", **a, "radius": min(a["radius"], 0.4), "goal": list(goal)})
    world = {"duration": draw(num(1.0, 4.0)), "time_step": draw(st.sampled_from([0.05, 0.1])), "seed": draw(st.integers(0, 1000))}
    return valid({"world": world, "field": fields(draw, jitter=draw(st.booleans())), "agents": agents})


def ground(heading: float, distance: float) -> np.ndarray:
    """The point `distance` metres from the origin along `heading` (radians) on the ground plane."""
    return np.array([math.cos(heading), 0.0, math.sin(heading)]) * distance


@st.composite
def open_courses(draw):
    """One agent on a straight 3-8 m course with 0-3 convex obstacles across or beside it.

    Obstacles whose bounding circle comes within sensor range of the start or the goal, or within
    2.5 agent diameters of another obstacle, are dropped: the agent always has a wide way round."""
    radius, speed, length = draw(num(0.2, 0.5)), draw(num(0.8, 1.5)), draw(num(3.0, 8.0))
    sensor = round(radius + draw(num(0.5, 1.5)), 3)
    heading = math.radians(draw(num(-180, 180)))
    start, goal = ground(heading, -length / 2), ground(heading, length / 2)
    obstacles, circles = [], []
    for _ in range(draw(st.integers(0, 3))):
        along, aside = draw(num(-0.3, 0.3)) * length, draw(num(-1.5, 1.5))
        center = ground(heading, along) + ground(heading + math.pi / 2, aside)
        if draw(st.booleans()):
            bound = draw(num(0.3, 1.0))
            ob = {"type": "sphere", "radius": bound}
        else:
            sx, sz = draw(num(0.4, 2.0)), draw(num(0.4, 2.0))
            bound = math.hypot(sx, sz) / 2
            ob = {"type": "box", "size": [sx, 2.0, sz], "yaw": draw(num(-180, 180))}
        far_from_ends = min(np.linalg.norm(center - start), np.linalg.norm(center - goal)) - bound >= sensor
        apart = all(np.linalg.norm(center - c) - bound - b > 2.5 * 2 * radius for c, b in circles)
        if far_from_ends and apart:
            circles.append((center, bound))
            obstacles.append({"name": f"O{len(obstacles)}", "center": rounded(center), **ob})
    data = {
        "world": {"duration": round(4 * length / speed + 20, 1), "time_step": draw(st.sampled_from([0.05, 0.1]))},
        "agents": [{"name": "A0", "start": rounded(start), "goal": rounded(goal),
                    "radius": radius, "sensor_radius": sensor, "max_speed": speed}],
        "obstacles": obstacles,
    }
    return valid(data)


@st.composite
def swaps(draw):
    """2-8 agents evenly spaced on a circle, each heading for the antipodal point, in open space,
    with room to pass: a ring of at least 3 m and 1 m between neighbours (denser swaps, such as 7
    bodies of 1 m on a 2 m ring, can jam in the middle: a known limit of the field)."""
    n = draw(st.integers(2, 8))
    radii = draw(st.lists(num(0.2, 0.5), min_size=n, max_size=n))
    speeds = draw(st.lists(num(0.8, 1.5), min_size=n, max_size=n))
    ring = max(3.0, (2 * max(radii) + 1.0) / (2 * math.sin(math.pi / n))) + draw(num(0.0, 2.0))
    phase = math.radians(draw(num(0.0, 360.0)))
    agents = []
    for k, (radius, speed) in enumerate(zip(radii, speeds)):
        start = rounded(ground(phase + 2 * math.pi * k / n, ring))
        agents.append({"name": f"A{k}", "start": start, "goal": [-start[0], 0.0, -start[2]], "radius": radius,
                       "sensor_radius": round(radius + draw(num(0.5, 1.5)), 3), "max_speed": speed})
    world = {"duration": round(4 * 2 * ring / min(speeds) + 20, 1), "time_step": draw(st.sampled_from([0.05, 0.1]))}
    return valid({"world": world, "agents": agents})


# --- the overlap oracle: plain numpy, independent of vrmlgen.sim.detect ------------------------------


def rotation_y(yaw_degrees: float) -> np.ndarray:
    """Rotation about +Y (VRML's `0 1 0 angle`); its columns are the box's axes in the world."""
    c, s = math.cos(math.radians(yaw_degrees)), math.sin(math.radians(yaw_degrees))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def gap_to_box(points, center, half, axes) -> np.ndarray:
    """Distance from each point to the nearest point of a box (0 inside it)."""
    local = (points - center) @ axes
    return np.linalg.norm(local - np.clip(local, -half, half), axis=-1)


def clearance(points, ob: dict, center=None) -> np.ndarray:
    """Distance from each point (N, 3) to obstacle `ob` (its file data), at most 0 inside it."""
    points = np.asarray(points, float)
    if ob["type"] == "wall":
        start, end = np.array(ob["start"], float), np.array(ob["end"], float)
        along = (end - start) * (1.0, 0.0, 1.0)
        length = np.linalg.norm(along)
        u = along / length
        axes = np.column_stack([u, (0.0, 1.0, 0.0), np.cross(u, (0.0, 1.0, 0.0))])
        middle = (start + end) / 2 + (0.0, ob["height"] / 2, 0.0)
        return gap_to_box(points, middle, np.array([length, ob["height"], ob["thickness"]]) / 2, axes)
    v = points - np.asarray(ob["center"] if center is None else center, float)
    if ob["type"] == "sphere":
        return np.linalg.norm(v, axis=-1) - ob["radius"]
    if ob["type"] == "box":
        return gap_to_box(v, 0.0, np.array(ob["size"], float) / 2, rotation_y(ob.get("yaw", 0.0)))
    if ob["type"] == "cylinder":
        radial = np.maximum(np.hypot(v[:, 0], v[:, 2]) - ob["radius"], 0.0)
        vertical = np.maximum(np.abs(v[:, 1]) - ob["height"] / 2, 0.0)
        return np.hypot(radial, vertical)
    raise AssertionError(f"no oracle for {ob['type']}")


def path_point(ob: dict, t: float) -> np.ndarray:
    """Centre of a moving obstacle at time t: along centre, waypoints (and back to the centre for
    `loop`) at `speed` from `start_time`; `once` stops at the end, `pingpong` turns back."""
    motion = ob["motion"]
    points = np.array([ob["center"], *motion["waypoints"]], float)
    if motion["mode"] == "loop":
        points = np.vstack([points, points[:1]])
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    total = lengths.sum()
    if total == 0:
        return points[0]
    s = motion["speed"] * max(t - motion["start_time"], 0.0)
    if motion["mode"] == "once":
        s = min(s, total)
    elif motion["mode"] == "loop":
        s = s % total
    else:
        s = s % (2 * total)
        s = 2 * total - s if s > total else s
    for k, length in enumerate(lengths):
        if length > 0 and s <= length:
            return points[k] + (points[k + 1] - points[k]) * (s / length)
        s -= length
    return points[-1]


def assert_no_overlap(data: dict, result) -> None:
    """Every frame: agent centres >= r_i + r_j apart, agent centres >= r_i from every obstacle."""
    positions, times = result.positions, result.times
    assert np.isfinite(positions).all(), "positions are not finite"
    frames, n = positions.shape[:2]
    radius = np.array([a["radius"] for a in data["agents"]])
    i, j = np.triu_indices(n, 1)
    depth = radius[i] + radius[j] - np.linalg.norm(positions[:, j] - positions[:, i], axis=-1)
    if depth.size and depth.max() > ROUNDING:
        f, p = np.unravel_index(depth.argmax(), depth.shape)
        raise AssertionError(f"t={times[f]:g}: agents A{i[p]} and A{j[p]} overlap by {depth[f, p]:.3g} m")
    for ob in data["obstacles"]:
        if "motion" in ob:
            gap = np.array([clearance(positions[f], ob, path_point(ob, times[f])) for f in range(frames)])
            tolerance = DYNAMIC_TOLERANCE
        else:
            gap = clearance(positions.reshape(-1, 3), ob).reshape(frames, n)
            tolerance = ROUNDING
        depth = radius - gap
        if "motion" in ob:  # a moving obstacle may pin an agent against something: never unreported
            depth[in_contact(result, ob["name"], n)] = 0.0
        if depth.max() > tolerance:
            f, a = np.unravel_index(depth.argmax(), depth.shape)
            raise AssertionError(f"t={times[f]:g}: agent A{a} overlaps obstacle {ob['name']} by {depth[f, a]:.3g} m")


def in_contact(result, obstacle: str, n: int) -> np.ndarray:
    """(T, N): the frames at which the result's events say agent a touches `obstacle`."""
    state = np.zeros((len(result.times), n), bool)
    for event in result.events:
        if event.other == obstacle and event.kind in ("contact_start", "contact_end"):
            state[result.times >= event.time - 1e-9, int(event.agent[1:])] = event.kind == "contact_start"
    return state


# --- the properties ------------------------------------------------------------------------------


@settings(PROPERTY, max_examples=150)
@given(scenarios())
def test_bodies_never_overlap(data):
    """No overlap ever: whatever the field does, the engine's hard step keeps every agent out of
    every other agent and every static obstacle at every recorded frame, and pushes agents out of a
    moving obstacle (to within 1e-6 m) unless that would push them into something else: then the
    overlap is a recorded contact."""
    assert_no_overlap(data, simulate(from_dict(data)))


def assert_on_the_ground_and_within_speed(data, result):
    """Ground agents keep their start height exactly; no step beats `max_speed · dt` unless a
    `pushed` event marks the frame where that stretch begins."""
    for a, spec in enumerate(data["agents"]):
        if spec.get("motion", "ground") == "ground":
            assert (result.positions[:, a, 1] == spec["start"][1]).all(), f"{spec['name']} left the ground"
    dt = np.diff(result.times)[:, None]
    speeds = np.array([a["max_speed"] for a in data["agents"]])
    fast = np.linalg.norm(np.diff(result.positions, axis=0), axis=2) > speeds * dt * (1 + 1e-9) + 1e-12
    pushed = {(round(e.time, 6), e.agent) for e in result.events if e.kind == "pushed"}
    before = np.vstack([np.zeros_like(fast[:1]), fast[:-1]])
    for f, a in zip(*np.nonzero(fast & ~before)):
        assert (round(float(result.times[f + 1]), 6), data["agents"][a]["name"]) in pushed, "faster than max_speed, not pushed"


@settings(PROPERTY, max_examples=60)
@given(scenarios())
def test_ground_agents_stay_on_the_ground_and_nobody_outruns_max_speed(data):
    """Never below (or above) the ground, never faster than max_speed: over random scenes with
    obstacles at every height, free agents among ground ones and moving spheres aimed at agents."""
    assert_on_the_ground_and_within_speed(data, simulate(from_dict(data)))


@settings(PROPERTY, max_examples=60)
@given(squeezes())
def test_moving_sphere_never_squeezes_an_agent_into_another_body(data):
    """No overlap ever, where it is hardest: a moving sphere pushes an agent towards a static
    obstacle or another agent right beside it; the agent may be pushed aside, never into either
    (and faster than its max_speed only with a `pushed` event)."""
    result = simulate(from_dict(data))
    assert_no_overlap(data, result)
    assert_on_the_ground_and_within_speed(data, result)


@PROPERTY
@given(scenarios(max_agents=5, max_obstacles=3))
def test_simulation_is_deterministic(data):
    """Determinism: loading and simulating the same scenario twice gives bit-identical positions."""
    first = simulate(from_dict(data)).positions
    assert np.array_equal(first, simulate(from_dict(data)).positions)


@PROPERTY
@given(scenarios(max_agents=5, max_obstacles=3, jitter=True))
def test_jitter_follows_the_seed(data):
    """Seeded noise: with field.jitter > 0 the same world.seed gives bit-identical positions, and
    another seed another trajectory (given an agent that sets off at once, away from its goal)."""
    assume(any(a["start_time"] == 0 and math.dist(a["start"], a["goal"]) > 0.5 for a in data["agents"]))

    def positions(seed):
        return simulate(from_dict({**data, "world": {**data["world"], "seed": seed}})).positions

    seed = data["world"]["seed"]
    first = positions(seed)
    assert np.array_equal(first, positions(seed))
    assert not np.array_equal(first, positions(seed + 1))


@settings(PROPERTY, max_examples=40)
@given(crowds(), st.sampled_from([3.0, 1.5, 0.3, 0.05]))
def test_neighbour_searches_agree(data, skin):
    """Both neighbour searches find the same pairs in the same order, so the brute-force search and
    the k-d tree (whatever its Verlet skin, i.e. however often it is rebuilt) give bit-identical
    trajectories."""
    scenario = from_dict(data)
    brute = simulate(scenario, search=AllPairs()).positions
    assert np.array_equal(brute, simulate(scenario, search=KDTreePairs(skin=skin)).positions)


@PROPERTY
@given(open_courses())
def test_lone_agent_reaches_goal_past_convex_obstacles(data):
    """Reachable goals are reached: a lone agent gets round a few well-spaced convex obstacles on
    or beside its course (no enclosure, no narrow gap) within 4x the straight-line time + 20 s."""
    assert simulate(from_dict(data)).metrics[0].reached


@PROPERTY
@given(swaps())
def test_agents_swapping_across_a_circle_all_arrive(data):
    """Reachable goals are reached: agents crossing a circle to the antipodal points, all meeting
    in the middle, get past each other and all arrive (within 4x the straight-line time + 20 s)."""
    metrics = simulate(from_dict(data)).metrics
    assert [m.name for m in metrics if not m.reached] == []
