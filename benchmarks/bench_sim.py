"""Benchmark: the tiled circle swap, vrmlgen against ORCA (pyrvo, the RVO2 C++ library), side by side.

A cell is 100 agents on a ring of radius 16 m, each walking to the antipodal point of its ring;
cells sit on a square lattice of pitch 40 m, so the work per agent is the same at every N. For each
N and peer this prints the median time of a step (after warm-up, including reading every position
back into a numpy array), the minimum centre distance over the run (overlap below 2 radii) and the
share of agents within 0.5 m of their goal.

    python benchmarks/bench_sim.py                                  # N = 100 ... 20000, 1000 steps
    python benchmarks/bench_sim.py --agents 1000 --steps 300 --peers vrmlgen --json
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
ORCA_MAX_NEIGHBORS, ORCA_TIME_HORIZON = 10, 2.0  # time horizon for agents and for obstacles (there are none)
WARMUP, GOAL_REACHED, CHECKPOINTS = 10, 0.5, (500, 1000)
DEFAULT_AGENTS, DEFAULT_STEPS = (100, 1000, 5000, 20000), 1000
PEERS = ("vrmlgen", "orca")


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


def vrmlgen_peer(starts: np.ndarray, goals: np.ndarray, steps: int):
    """A vrmlgen Simulation with the scenario's field defaults; its step returns a copy of the positions."""
    cols = math.ceil(math.sqrt(len(starts) // CELL))
    world = {"name": "circle_swap", "time_step": DT, "duration": steps * DT, "ground": [cols * PITCH, cols * PITCH]}
    agents = [
        {"name": f"a{k}", "start": s.tolist(), "goal": g.tolist(), "radius": RADIUS, "sensor_radius": SENSOR, "max_speed": SPEED}
        for k, (s, g) in enumerate(zip(starts, goals))
    ]
    sim = Simulation(from_dict({"world": world, "agents": agents}))

    def step() -> np.ndarray:
        sim.step()
        return np.array(sim.positions)

    return step


def orca_peer(starts: np.ndarray, goals: np.ndarray, steps: int):
    """ORCA on the ground plane (x, z); preferred velocity straight to the goal at full speed,
    slowed so as not to overshoot it within one step. Its step returns the positions as (n, 3)."""
    import pyrvo

    sim = pyrvo.RVOSimulator()
    sim.set_time_step(DT)
    sim.set_agent_defaults(SENSOR, ORCA_MAX_NEIGHBORS, ORCA_TIME_HORIZON, ORCA_TIME_HORIZON, RADIUS, SPEED)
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


def measure(step, goals: np.ndarray, steps: int) -> dict:
    """Run `steps` steps: median ms per step after warm-up, minimum centre distance, share reached."""
    times, min_distance, reached = [], math.inf, {}
    marks = checkpoints(steps)
    for k in range(1, steps + 1):
        start = time.perf_counter()
        positions = step()
        times.append(time.perf_counter() - start)
        nearest, _ = cKDTree(positions).query(positions, k=2)  # outside the timed region
        min_distance = min(min_distance, float(nearest[:, 1].min()))
        if k in marks:
            reached[k] = float((np.linalg.norm(positions - goals, axis=1) <= GOAL_REACHED).mean())
    return {"ms_per_step": 1000 * statistics.median(times[WARMUP:]), "min_distance": min_distance, "reached": reached}


def print_table(n: int, results: dict) -> None:
    ratio = results["orca"]["ms_per_step"] / results["vrmlgen"]["ms_per_step"] if len(results) == 2 else None
    for peer, r in results.items():
        shares = "  ".join(f"{100 * share:6.1f} %" for share in r["reached"].values())
        overlap = "overlap" if r["min_distance"] < 2 * RADIUS else ""
        ratio_text = f"{ratio:9.2f}" if ratio is not None and peer == "orca" else f"{'':9}"
        print(f"{n:>6}  {peer:<8} {r['ms_per_step']:10.2f} {ratio_text}  {r['min_distance']:8.3f} {overlap:<7}  {shares}", flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, action="append", metavar="N", help="number of agents, a multiple of 100 (repeatable; default 100 1000 5000 20000)")
    parser.add_argument("--steps", type=int, default=DEFAULT_STEPS, help=f"steps per run (default {DEFAULT_STEPS})")
    parser.add_argument("--peers", default=",".join(PEERS), help="comma-separated peers among vrmlgen, orca (default both)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per line per (peer, n)")
    args = parser.parse_args(argv)
    agents = args.agents or list(DEFAULT_AGENTS)
    peers = [p.strip() for p in args.peers.split(",") if p.strip()]
    if any(n < CELL or n % CELL for n in agents):
        parser.error(f"--agents must be positive multiples of {CELL}")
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
        print(f"tiled circle swap, {args.steps} steps of {DT} s; ms/step: median after {WARMUP} warm-up steps; ratio: ORCA / vrmlgen")
        print(f"overlap: min centre distance below {2 * RADIUS:g} m; @k: share of agents within {GOAL_REACHED:g} m of their goal after k steps")
        marks = "  ".join(f"{f'@{m}':>8}" for m in checkpoints(args.steps))
        print(f"{'N':>6}  {'peer':<8} {'ms/step':>10} {'ratio':>9}  {'min d (m)':>8} {'':<7}  {marks}")
    for n in agents:
        starts, goals = circle_swap(n)
        results = {}
        for peer in peers:
            results[peer] = measure(run[peer](starts, goals, args.steps), goals, args.steps)
            if args.json:
                r = results[peer]
                print(json.dumps({"peer": peer, "n": n, "steps": args.steps, "ms_per_step": round(r["ms_per_step"], 4),
                                  "min_distance": round(r["min_distance"], 6), "reached": r["reached"][args.steps]}), flush=True)
        if not args.json:
            print_table(n, results)


if __name__ == "__main__":
    main()
