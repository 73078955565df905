"""Benchmark: `vrmlgen batch` on 200 small scenarios, with 1 and 2 worker processes and on Dask.

The scenarios (seeded, written to a temporary folder): 2-4 agents crossing a 20 x 20 m field past
1-3 obstacles (spheres, boxes, cylinders), 14 s at 0.05 s steps; each is simulated and exported to
.wrl, .x3d, .html and .npz. Every run is the whole command, `python -m vrmlgen batch ... --force`
into a fresh folder, timed from start to exit (start-up and writing included): scenarios per second
and the speed-up of `--jobs 2` over `--jobs 1`. Dask: a `LocalCluster` on 127.0.0.1 with 2 worker
processes of 1 thread each, started before the timing (its start-up is printed apart). Rounds run
every mode once each, interleaved; the medians and the best rounds are printed, with the load average
before each run: on a shared machine other work slows the runs it overlaps.

    python benchmarks/bench_batch.py                 # 200 scenarios, 3 rounds
    python benchmarks/bench_batch.py --count 50 --rounds 1 --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SHAPES = ("sphere", "box", "cylinder")


def scenario(k: int, rng) -> str:
    """One small scene as TOML: agents start on the left or bottom edge and cross to the far side."""
    lines = [f'[world]\nname = "s{k:03d}"\nduration = 14\ntime_step = 0.05\nground = [24, 24]\n']
    for a in range(int(rng.integers(2, 5))):
        z = -8 + 4 * a + rng.uniform(-0.5, 0.5)
        start, goal = ([-9, 0, z], [9, 0, -z]) if a % 2 == 0 else ([z, 0, -9], [-z, 0, 9])
        lines.append(f'[[agents]]\nname = "A{a}"\nstart = {_vec(start)}\ngoal = {_vec(goal)}\nmax_speed = 2\n')
    for m in range(int(rng.integers(1, 4))):
        shape, center = SHAPES[m % 3], [rng.uniform(-4, 4), 0, rng.uniform(-4, 4)]
        size = {"sphere": "radius = 0.8", "box": "size = [1.5, 1, 1.5]\nyaw = 20", "cylinder": "radius = 0.6\nheight = 2"}[shape]
        lines.append(f'[[obstacles]]\ntype = "{shape}"\nname = "O{m}"\ncenter = {_vec(center)}\n{size}\n')
    return "\n".join(lines)


def _vec(v) -> str:
    return "[" + ", ".join(f"{float(c):.3f}" for c in v) + "]"


def timed(args: list[str], out: Path) -> float:
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "vrmlgen", "batch", *args, "--out", str(out), "--force"], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    last = result.stdout.strip().splitlines()[-1] if result.stdout.strip() else result.stderr
    if result.returncode != 0 or " 0 failed" not in last:
        raise SystemExit(f"batch failed ({result.returncode}): {last}\n{result.stderr[-2000:]}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=200, help="scenarios (default 200)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    parser.add_argument("--json", action="store_true", help="one JSON object per mode")
    parser.add_argument("--no-dask", dest="dask", action="store_false", help="leave out the Dask runs")
    args = parser.parse_args()

    rng = np.random.default_rng(7)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "scenarios"
        folder.mkdir()
        for k in range(args.count):
            (folder / f"s{k:03d}.toml").write_text(scenario(k, rng), encoding="utf-8")
        modes = {"jobs 1": ["--jobs", "1"], "jobs 2": ["--jobs", "2"]}
        cluster = None
        if args.dask:
            try:
                from distributed import LocalCluster
            except ImportError:
                sys.exit("the Dask runs need dask.distributed (pip install '.[dask]'); --no-dask leaves them out")

            start = time.perf_counter()
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                                   worker_dashboard_address=None)
            print(f"# Dask LocalCluster (2 workers x 1 thread) started in {time.perf_counter() - start:.2f} s", flush=True)
            modes["dask 2 workers"] = ["--executor", "dask", "--scheduler", cluster.scheduler_address]
        try:
            times, loads = {mode: [] for mode in modes}, {mode: [] for mode in modes}
            for r in range(args.rounds):
                for mode, extra in modes.items():
                    loads[mode].append(os.getloadavg()[0])
                    times[mode].append(timed([str(folder), *extra], Path(tmp) / f"out-{r}-{mode.replace(' ', '-')}"))
        finally:
            if cluster is not None:
                cluster.close()
    base = statistics.median(times["jobs 1"])
    best = min(times["jobs 1"])
    print(f"# {args.count} scenarios, {args.rounds} rounds on {os.cpu_count()} cores; median and best wall seconds, speed-ups over jobs 1;"
          " the 1-minute load average before each run (other work on the machine slows the runs it overlaps)")
    for mode, values in times.items():
        seconds = statistics.median(values)
        row = {"mode": mode, "scenarios": args.count, "seconds": round(seconds, 3), "per_second": round(args.count / seconds, 2),
               "speedup": round(base / seconds, 3), "best_seconds": round(min(values), 3), "best_speedup": round(best / min(values), 3),
               "rounds": [round(v, 3) for v in values], "loads": [round(v, 2) for v in loads[mode]]}
        print(json.dumps(row) if args.json else
              f"{mode:15s} median {seconds:6.2f} s {row['per_second']:6.2f}/s speed-up {row['speedup']:.2f} | best {min(values):6.2f} s"
              f" speed-up {row['best_speedup']:.2f} | rounds {row['rounds']} loads {row['loads']}", flush=True)


if __name__ == "__main__":
    main()
