"""How long a `[[groups]]` entry takes to expand: 10 000 people (the defaults: radius 0.2-0.25 m,
Weidmann's speeds) in a 60 m x 60 m square around 16 pillars, alone (`groups.expand`) and with the
whole load (`from_dict`: schema, expansion, checks); and a packed group (density 3.5 persons/m²).
Prints the median of RUNS runs of each (target: under a second for 10 000).
Run: python benchmarks/bench_groups.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vrmlgen.scenario import groups, schema  # noqa: E402
from vrmlgen.scenario.load import from_dict  # noqa: E402
from vrmlgen.scenario.model import Scenario  # noqa: E402

RUNS = 7
PILLARS = [{"type": "box", "name": f"P{i}{j}", "center": [-22.5 + 15 * i, 1, -22.5 + 15 * j], "size": [2, 2, 2]} for i in range(4) for j in range(4)]


def scenario(**group) -> dict:
    return {"world": {"duration": 10}, "obstacles": PILLARS,
            "groups": [{"name": "G01", "area": {"rectangle": [-30, 30, -30, 30]}, "goal": [0, 0, 40], **group}]}


def median_seconds(run) -> float:
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    for label, data in (("10 000 people, count", scenario(count=10_000)), ("density 3.5 /m² (12 600 people)", scenario(density=3.5))):
        model = schema.build(Scenario, data)
        people = len(groups.expand(model))
        expand = median_seconds(lambda: groups.expand(model))
        load = median_seconds(lambda: from_dict(data))
        print(f"{label}: {people} people; expand median {expand * 1000:.0f} ms, whole load median {load * 1000:.0f} ms (of {RUNS} runs)")


if __name__ == "__main__":
    main()
