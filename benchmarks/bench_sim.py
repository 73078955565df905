"""Benchmark: the tiled circle swap or a city's streets, vrmlgen against ORCA (pyrvo, the RVO2 C++ library), side by side.

Circle: a cell is 100 agents on a ring of radius 16 m, each walking to the antipodal point of its ring;
cells sit on a square lattice of pitch 40 m, so the work per agent is the same at every N. For each
N and peer this prints the median time of a step (after warm-up, including reading every position
back into a numpy array), the minimum centre distance over the run (overlap below 2 radii) and the
share of agents within 0.5 m of their goal.

City: M buildings 6 x 4 x 6 m on a square 12 m grid, with 6 m streets between them and round them;
N pedestrians start on the streets (a seeded sample of a 1 m lattice at least 0.8 m clear of the
buildings: 4 lanes a street) and walk to the mirror image of their start along their street, so the
straight way is clear; a city whose streets cannot hold N starts is skipped, saying so. Per
(N, M) and peer it also prints the time to build the peer and the least distance of an agent centre
to a building's footprint (checked every 10 steps; inside below the radius).

Crossing: the city's streets, but each pedestrian walks to a street point of its own, drawn at
random over the whole city (no two goals alike), so that few straight ways are clear and every goal is
another; the build time is the set-up of navigation for them.

    python benchmarks/bench_sim.py                                  # N = 100 ... 20000, 1000 steps
    python benchmarks/bench_sim.py --agents 1000 --steps 300 --peers vrmlgen --json
    python benchmarks/bench_sim.py --scene city                     # N = 1000 ... 20000, M = 100 ... 10000
    python benchmarks/bench_sim.py --scene city --agents 1000 --buildings 1600 --steps 300 --peers orca
    python benchmarks/bench_sim.py --scene crossing --agents 500 --agents 1000 --agents 5000 --buildings 100 --steps 30
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

from vrmlgen.scenario import from_dict
from vrmlgen.sim import Simulation

CELL, RING, PITCH, JITTER = 100, 16.0, 40.0, 0.1  # agents per cell, ring radius, lattice pitch, share of the spacing
RADIUS, SENSOR, SPEED, DT = 0.3, 2.0, 1.3, 0.1
ORCA_MAX_NEIGHBORS, ORCA_TIME_HORIZON = 10, 2.0  # time horizon for agents and for obstacles (the city's buildings)
WARMUP, GOAL_REACHED, CHECKPOINTS = 10, 0.5, (500, 1000)
DEFAULT_AGENTS, DEFAULT_STEPS = (100, 1000, 5000, 20000), 1000
BUILDING, HEIGHT, BLOCK = 6.0, 4.0, 12.0  # footprint side, height and grid pitch of the buildings
STREET = BLOCK - BUILDING
CLEARANCE, BUILDING_CHECK = 0.5 + RADIUS, 10  # of the street lattice from the buildings; steps between the buildings' checks
CITY_AGENTS, CITY_BUILDINGS = (1000, 5000, 20000), (100, 1600, 10000)
PEERS, SCENES = ("vrmlgen", "orca"), ("circle", "city", "crossing")


def circle_swap(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Starts and goals (n, 3) on y = 0: n / 100 rings on a lattice centred on the origin."""
    cells = n // CELL
    cols = math.ceil(math.sqrt(cells))
    rows = math.ceil(cells / cols)
    c = np.arange(cells)
    centres = np.stack([c % cols - (cols - 1) / 2, c // cols - (rows - 1) / 2], axis=1) * PITCH
    spacing = 2 * math.pi / CELL
    angles = np.arange(CELL) * spacing + np.random.default_rng(seed).uniform(-JITTER, JITTER, (cells, CELL)) * spacing
    ring = RING * np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (cells, CELL, 2)
    starts, goals = (centres[:, None] + ring).reshape(-1, 2), (centres[:, None] - ring).reshape(-1, 2)
    return np.insert(starts, 1, 0.0, axis=1), np.insert(goals, 1, 0.0, axis=1)  # (x, z) -> (x, 0, z)


def city_blocks(m: int) -> np.ndarray:
    """Footprint centres (m, 2) in (x, z): sqrt(m) x sqrt(m) buildings on the 12 m grid, centred on the origin."""
    k = math.isqrt(m)
    c = (np.arange(k) - (k - 1) / 2) * BLOCK
    return np.stack(np.meshgrid(c, c, indexing="ij"), axis=-1).reshape(-1, 2)


def street_points(m: int) -> tuple[np.ndarray, np.ndarray]:
    """The city's street lattice: points (P, 2) in (x, z) on the half metres (none on an axis, so no
    mirror image is the point itself), at least CLEARANCE from the buildings and within the ring street;
    and whether each walks along x: on a street running along x, and at a crossing where
    floor(x) + floor(z) is even (the same at -x, -z, so no two points share a mirror image)."""
    k = math.isqrt(m)
    reach = STREET / 2 - CLEARANCE  # of the lanes from their street's centre line, at (j - k/2) BLOCK for j = 0 ... k
    edge = k * BLOCK / 2 + reach
    u = np.arange(-math.floor(edge + 0.5), math.floor(edge + 0.5)) + 0.5  # the half metres in [-edge, edge]
    lane = np.abs((u + k * BLOCK / 2 + BLOCK / 2) % BLOCK - BLOCK / 2) <= reach
    x, z = np.meshgrid(u, u, indexing="ij")
    on_x_street, on_z_street = lane[None, :], lane[:, None]  # a street along x has z in a lane
    keep = on_x_street | on_z_street
    along_x = on_x_street & (~on_z_street | ((np.floor(x) + np.floor(z)) % 2 == 0))
    return np.stack([x[keep], z[keep]], axis=1), along_x[keep]


def city_walk(points: np.ndarray, along_x: np.ndarray, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Starts and goals (n, 3) on y = 0: a seeded sample of the street points, each walking to its mirror image along its street."""
    pick = np.random.default_rng(seed).choice(len(points), n, replace=False)
    starts = points[pick]
    goals = starts * np.where(along_x[pick, None], (-1.0, 1.0), (1.0, -1.0))
    return np.insert(starts, 1, 0.0, axis=1), np.insert(goals, 1, 0.0, axis=1)


def city_crossing(points: np.ndarray, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Starts and goals (n, 3) on y = 0: two seeded samples of the street points (no two starts
    alike, nor two goals)."""
    rng = np.random.default_rng(seed)
    starts, goals = (points[rng.choice(len(points), n, replace=False)] for _ in range(2))
    return np.insert(starts, 1, 0.0, axis=1), np.insert(goals, 1, 0.0, axis=1)


def building_distance(blocks: np.ndarray):
    """A function of the positions (n, 3): the least distance of a centre to a building's footprint in
    the xz plane. The grid is a product of rows and columns, so the nearest centre has the nearest footprint."""
    tree = cKDTree(blocks)

    def distance(positions: np.ndarray) -> float:
        xz = positions[:, ::2]
        _, nearest = tree.query(xz)
        gap = np.maximum(np.abs(xz - blocks[nearest]) - BUILDING / 2, 0.0)
        return float(np.hypot(gap[:, 0], gap[:, 1]).min())

    return distance


def vrmlgen_peer(starts: np.ndarray, goals: np.ndarray, steps: int, blocks: np.ndarray):
    """A vrmlgen Simulation with the scenario's field defaults, the buildings as boxes
    standing on the ground; its step returns a copy of the positions."""
    side = 2 * float(np.abs(np.vstack([starts[:, ::2], goals[:, ::2], blocks])).max()) + BUILDING  # the drawn ground
    world = {"name": "city" if len(blocks) else "circle_swap", "time_step": DT, "duration": steps * DT, "ground": [side, side]}
    agents = [
        {"name": f"a{k}", "start": s.tolist(), "goal": g.tolist(), "radius": RADIUS, "sensor_radius": SENSOR, "max_speed": SPEED}
        for k, (s, g) in enumerate(zip(starts, goals))
    ]
    obstacles = [
        {"name": f"b{k}", "type": "box", "center": [x, HEIGHT / 2, z], "size": [BUILDING, HEIGHT, BUILDING]}
        for k, (x, z) in enumerate(blocks.tolist())
    ]
    sim = Simulation(from_dict({"world": world, "agents": agents, "obstacles": obstacles}))

    def step() -> np.ndarray:
        sim.step()
        return np.array(sim.positions)

    return step


def orca_peer(starts: np.ndarray, goals: np.ndarray, steps: int, blocks: np.ndarray):
    """ORCA on the ground plane (x, z) as its (x, y), the buildings as squares (counter-clockwise there);
    preferred velocity straight to the goal at full speed, slowed so as not to overshoot it within one
    step. Its step returns the positions as (n, 3)."""
    import pyrvo

    sim = pyrvo.RVOSimulator()
    sim.set_time_step(DT)
    sim.set_agent_defaults(SENSOR, ORCA_MAX_NEIGHBORS, ORCA_TIME_HORIZON, ORCA_TIME_HORIZON, RADIUS, SPEED)
    h = BUILDING / 2
    for x, z in blocks.tolist():
        sim.add_obstacle([(x - h, z - h), (x + h, z - h), (x + h, z + h), (x - h, z + h)])
    sim.process_obstacles()
    for x, _, z in starts.tolist():
        sim.add_agent((x, z))
    n, goal = len(starts), goals[:, ::2]
    positions = starts.copy()

    def step() -> np.ndarray:
        gap = goal - positions[:, ::2]
        dist = np.hypot(gap[:, 0], gap[:, 1])
        preferred = gap * (np.minimum(SPEED, dist / DT) / np.maximum(dist, 1e-12))[:, None]
        for i, velocity in enumerate(preferred.tolist()):
            sim.set_agent_pref_velocity(i, velocity)
        sim.do_step()
        positions[:, ::2] = [sim.get_agent_position(i).to_tuple() for i in range(n)]
        return positions.copy()

    return step


def checkpoints(steps: int) -> list[int]:
    """The steps after which the share reached is taken: 500, 1000 and the last."""
    return [c for c in CHECKPOINTS if c < steps] + [steps]


def measure(step, goals: np.ndarray, steps: int, to_buildings=None) -> dict:
    """Run `steps` steps: median ms per step after warm-up, minimum centre distance, share reached; with
    `to_buildings` (positions -> distance) also the least distance to a building, every 10 steps and at the end."""
    times, min_distance, reached, clearance = [], math.inf, {}, math.inf
    marks = checkpoints(steps)
    for k in range(1, steps + 1):
        start = time.perf_counter()
        positions = step()
        times.append(time.perf_counter() - start)
        nearest, _ = cKDTree(positions).query(positions, k=2)  # outside the timed region
        min_distance = min(min_distance, float(nearest[:, 1].min()))
        if to_buildings and (k % BUILDING_CHECK == 0 or k == steps):
            clearance = min(clearance, to_buildings(positions))
        if k in marks:
            reached[k] = float((np.linalg.norm(positions - goals, axis=1) <= GOAL_REACHED).mean())
    result = {"ms_per_step": 1000 * statistics.median(times[WARMUP:]), "min_distance": min_distance, "reached": reached}
    return result | ({"building_distance": clearance} if to_buildings else {})


def print_table(label: str, results: dict) -> None:
    """One row per peer after `label`; in the city also the build time and the least distance to a building."""
    ratio = results["orca"]["ms_per_step"] / results["vrmlgen"]["ms_per_step"] if len(results) == 2 else None
    for peer, r in results.items():
        shares = "  ".join(f"{100 * share:6.1f} %" for share in r["reached"].values())
        overlap = "overlap" if r["min_distance"] < 2 * RADIUS else ""
        ratio_text = f"{ratio:9.2f}" if ratio is not None and peer == "orca" else f"{'':9}"
        build, walls = "", ""
        if "building_distance" in r:
            build = f" {r['build_s']:9.2f}"
            walls = f"  {r['building_distance']:8.3f} {'inside' if r['building_distance'] < RADIUS else '':<6}"
        print(f"{label}  {peer:<8}{build} {r['ms_per_step']:10.2f} {ratio_text}  {r['min_distance']:8.3f} {overlap:<7}{walls}  {shares}", flush=True)


def runs(scene: str, agents: list[int], buildings: list[int], out):
    """(label, n, m, starts, goals, building centres) per run; a city too small for n starts gets a line on `out`."""
    if scene == "circle":
        for n in agents:
            yield f"{n:>6}", n, 0, *circle_swap(n), np.empty((0, 2))
        return
    for m in buildings:
        points, along_x = street_points(m)
        for n in agents:
            if n > len(points):
                print(f"N = {n} does not fit in the streets of M = {m} buildings: they hold {len(points)} starts; skipped", file=out, flush=True)
                continue
            walk = city_walk(points, along_x, n) if scene == "city" else city_crossing(points, n)
            yield f"{n:>6} {m:>6}", n, m, *walk, city_blocks(m)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=SCENES, default="circle", help="circle swap (default) or city streets")
    parser.add_argument("--agents", type=int, action="append", metavar="N",
                        help="number of agents, for the circle a multiple of 100 (repeatable; default 100 1000 5000 20000, city 1000 5000 20000)")
    parser.add_argument("--buildings", type=int, action="append", metavar="M",
                        help="city: number of buildings, a perfect square (repeatable; default 100 1600 10000)")
    parser.add_argument("--steps", type=int, default=DEFAULT_STEPS, help=f"steps per run (default {DEFAULT_STEPS})")
    parser.add_argument("--peers", default=",".join(PEERS), help="comma-separated peers among vrmlgen, orca (default both)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per line per (peer, n) (city: per (peer, n, m))")
    args = parser.parse_args(argv)
    city = args.scene != "circle"
    agents = args.agents or list(CITY_AGENTS if city else DEFAULT_AGENTS)
    buildings = args.buildings or list(CITY_BUILDINGS)
    peers = [p.strip() for p in args.peers.split(",") if p.strip()]
    if city and any(n < 1 for n in agents):
        parser.error("--agents must be positive")
    if not city and any(n < CELL or n % CELL for n in agents):
        parser.error(f"--agents must be positive multiples of {CELL}")
    if args.buildings and not city:
        parser.error("--buildings needs --scene city or crossing")
    if any(m < 1 or math.isqrt(m) ** 2 != m for m in buildings):
        parser.error("--buildings must be positive perfect squares")
    if args.steps <= WARMUP:
        parser.error(f"--steps must exceed the {WARMUP} warm-up steps")
    if not peers or set(peers) - set(PEERS):
        parser.error(f"--peers must name some of {', '.join(PEERS)}")
    if "orca" in peers:
        try:
            import pyrvo  # noqa: F401
        except ImportError:
            print("pyrvo is not installed (pip install pyrvo): ORCA is skipped", file=sys.stderr)
            peers.remove("orca")
            if not peers:
                return
    run = {"vrmlgen": vrmlgen_peer, "orca": orca_peer}

    if not args.json:
        marks = "  ".join(f"{f'@{m}':>8}" for m in checkpoints(args.steps))
        if city:
            walk = "each to the mirror image of its start" if args.scene == "city" else "each to a street point of its own"
            print(f"{args.scene}: M buildings {BUILDING:g} x {HEIGHT:g} x {BUILDING:g} m on a {BLOCK:g} m grid, {STREET:g} m streets, {walk}; {args.steps} steps of {DT} s; "
                  f"build: s to construct the peer; ms/step: median after {WARMUP} warm-up steps; ratio: ORCA / vrmlgen")
            print(f"overlap: min centre distance below {2 * RADIUS:g} m; to bldg: least distance of a centre to a building's footprint (every {BUILDING_CHECK} steps), "
                  f"inside below {RADIUS:g} m; @k: share of agents within {GOAL_REACHED:g} m of their goal after k steps")
            print(f"{'N':>6} {'M':>6}  {'peer':<8} {'build (s)':>9} {'ms/step':>10} {'ratio':>9}  {'min d (m)':>8} {'':<7}  {'to bldg':>8} {'':<6}  {marks}")
        else:
            print(f"tiled circle swap, {args.steps} steps of {DT} s; ms/step: median after {WARMUP} warm-up steps; ratio: ORCA / vrmlgen")
            print(f"overlap: min centre distance below {2 * RADIUS:g} m; @k: share of agents within {GOAL_REACHED:g} m of their goal after k steps")
            print(f"{'N':>6}  {'peer':<8} {'ms/step':>10} {'ratio':>9}  {'min d (m)':>8} {'':<7}  {marks}")
    for label, n, m, starts, goals, blocks in runs(args.scene, agents, buildings, sys.stderr if args.json else sys.stdout):
        results = {}
        for peer in peers:
            start = time.perf_counter()
            step = run[peer](starts, goals, args.steps, blocks)
            build_s = time.perf_counter() - start
            results[peer] = measure(step, goals, args.steps, building_distance(blocks) if city else None) | {"build_s": build_s}
            if args.json:
                r = results[peer]
                record = {"peer": peer, "n": n, "steps": args.steps, "ms_per_step": round(r["ms_per_step"], 4),
                          "min_distance": round(r["min_distance"], 6), "reached": r["reached"][args.steps]}
                if city:
                    record = {"scene": args.scene, "peer": peer, "n": n, "buildings": m} | record | {
                        "build_s": round(build_s, 3), "building_distance": round(r["building_distance"], 6), "inside": r["building_distance"] < RADIUS}
                print(json.dumps(record), flush=True)
        if not args.json:
            print_table(label, results)


if __name__ == "__main__":
    main()
