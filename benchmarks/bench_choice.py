"""What the exit choice costs beside a step: the hall of bench_exits.py (2 000 people, four doors),
everyone told only to leave (`exit` = the four exits). Prints, for every WINDOW seconds simulated,
the people still in, how many head for each exit, the milliseconds per step (wall time, the
choices made within it included) and the median milliseconds of one choice for everyone in
(`ExitChoice.decide`, timed alone REPEAT times at the window's end), side by side.
Run: python benchmarks/bench_choice.py [seconds simulated, default 60]
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from benchmarks.bench_exits import WINDOW, hall  # noqa: E402
from vrmlgen.scenario.load import from_dict  # noqa: E402
from vrmlgen.sim.engine import Simulation  # noqa: E402

REPEAT = 5


def main() -> None:
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    data = hall()
    names = [e["name"] for e in data["exits"]]
    for group in data["groups"]:
        group["exit"] = names
    sim = Simulation(from_dict(data))
    steps = round(WINDOW / sim.dt)
    print(f"{sim.n} people, exits {', '.join(names)}; per {WINDOW:g} s simulated: ms/step, and ms of one choice for everyone in")
    print("   t s   in  " + "  ".join(f"{n:>4}" for n in names) + "   ms/step  ms/choice")
    while sim.t < duration - 1e-9 and not sim.gone.all():
        start = time.perf_counter()
        for _ in range(steps):
            sim.step()
        per_step = 1000 * (time.perf_counter() - start) / steps
        who = np.flatnonzero(~sim.gone)
        times = []
        for _ in range(REPEAT):
            start = time.perf_counter()
            sim.choice.decide(who, sim.positions, np.ones(len(who)))
            times.append(1000 * (time.perf_counter() - start))
        heading = np.bincount(sim.exits.of[who], minlength=len(names))
        print(f"{sim.t:6.1f} {len(who):5d}  " + "  ".join(f"{h:4d}" for h in heading) + f"  {per_step:8.2f}  {statistics.median(times):9.2f}")


if __name__ == "__main__":
    main()
