"""What a step costs while a crowd leaves: 2 000 people (radius 0.22 m, Weidmann's speeds) in a
40 m x 30 m hall, four groups of 500, each sent to the exit past the 2.4 m door in its quarter's
side wall. Prints, for every WINDOW seconds simulated, the people still in and the milliseconds per
step (wall time): a step should cost less as people leave (the gone ones are out of every pair).
Run: python benchmarks/bench_exits.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vrmlgen.scenario.load import from_dict  # noqa: E402
from vrmlgen.sim.engine import Simulation  # noqa: E402

WINDOW = 5.0  # s simulated per line
DURATION = 150.0
HALF_X, HALF_Z, DOOR = 20.0, 15.0, 1.2  # the hall's half sizes, the doors' half width


def wall(name, start, end):
    return {"type": "wall", "name": name, "start": [start[0], 0, start[1]], "end": [end[0], 0, end[1]], "height": 2.0}


def hall() -> dict:
    """The hall: north and south walls whole, west and east walls each with two doors (at z = -7.5 and 7.5)."""
    walls = [wall("N", (-HALF_X - 0.1, -HALF_Z), (HALF_X + 0.1, -HALF_Z)), wall("S", (-HALF_X - 0.1, HALF_Z), (HALF_X + 0.1, HALF_Z))]
    exits, groups = [], []
    for side, x in (("W", -HALF_X), ("E", HALF_X)):
        cuts = [-HALF_Z - 0.1, -7.5 - DOOR, -7.5 + DOOR, 7.5 - DOOR, 7.5 + DOOR, HALF_Z + 0.1]
        walls += [wall(f"{side}{k}", (x, cuts[2 * k]), (x, cuts[2 * k + 1])) for k in range(3)]
        for door, z in (("N", -7.5), ("S", 7.5)):
            name = f"{side}{door}"
            exits.append({"name": name, "segment": [[x * 1.03, z - 2], [x * 1.03, z + 2]]})
            xs = sorted((0.0, x * 0.95))
            zs = sorted((0.0, (-HALF_Z if z < 0 else HALF_Z) * 0.95))
            groups.append({"name": name, "area": {"rectangle": [xs[0] + 0.2, xs[1] - 0.2, zs[0] + 0.2, zs[1] - 0.2]}, "count": 500,
                           "seed": len(groups), "radius": 0.22, "sensor_radius": 1.0, "exit": name})
    return {"world": {"duration": DURATION, "time_step": 0.05}, "exits": exits, "groups": groups, "obstacles": walls}


def main() -> None:
    sim = Simulation(from_dict(hall()))
    steps = round(WINDOW / sim.dt)
    print(f"{sim.n} people, {sim.substeps} sub-step(s) a step; ms/step per {WINDOW:g} s simulated")
    print("   t s   in   ms/step")
    while sim.t < DURATION - 1e-9 and not sim.gone.all():
        start = time.perf_counter()
        for _ in range(steps):
            sim.step()
        print(f"{sim.t:6.1f} {int((~sim.gone).sum()):5d} {1000 * (time.perf_counter() - start) / steps:8.2f}")


if __name__ == "__main__":
    main()
