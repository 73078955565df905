"""Benchmark: `vrmlgen simulate` and `vrmlgen export` end to end on the tiled circle swap, against the stepping alone.

The scenario is bench_sim.py's tiled circle swap (cells of 100 agents on rings of 16 m, 40 m apart),
written as a JSON scenario file into a temporary folder. For each N:

- stepping: `Simulation.step()` `--steps` times in this process, with a copy of the positions after
  each step (as bench_sim.py times vrmlgen); building the Simulation is not timed;
- `vrmlgen simulate FILE --out DIR --quiet`, `vrmlgen export FILE --out DIR --format F --quiet`
  (which simulates too) and `vrmlgen export FILE --result NPZ ...` (from simulate's `.npz`), each a
  child process (`python -m vrmlgen`) timed from start to exit, with its own peak memory (maximum
  resident set size, from `os.wait4` for that child alone);
- a breakdown (time.perf_counter, in a fresh child process of this script) of what those commands
  do: loading the scenario, the engine (building the Simulation and stepping, up to the last step's
  progress call), the analysis (the rest of `vrmlgen.sim.simulate`), each of simulate's files
  (written as the command writes them), the metrics table, loading the `.npz`, and export's world
  and each format (rendered and written). What a command takes beyond the sum of its parts is
  start-up (the interpreter and the imports) and the noise of single runs.

Targets (issue 23): each command within 2 times the stepping; peak memory under 1.5 GB at N = 5000. On a shared
machine CPU seconds are the steadier: the ratios are printed of both, wall (cpu).

    python benchmarks/bench_pipeline.py                             # N = 1000, 5000, 20000; 600 steps
    python benchmarks/bench_pipeline.py --agents 5000 --steps 300 --formats x3d --json
    python benchmarks/bench_pipeline.py --agents 1000 --rounds 3 --no-breakdown
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sim import CELL, DT, PITCH, RADIUS, SENSOR, SPEED, circle_swap  # noqa: E402

import vrmlgen  # noqa: E402
from vrmlgen.atomic import safe_stem, write_files  # noqa: E402
from vrmlgen.cli.export import add_export_options, export_options  # noqa: E402
from vrmlgen.cli.output import kept  # noqa: E402
from vrmlgen.cli.simulate import metrics_table  # noqa: E402
from vrmlgen.sim import Simulation  # noqa: E402

DEFAULT_AGENTS, DEFAULT_STEPS = (1000, 5000, 20000), 600
TARGET_RATIO, TARGET_PEAK_MB, TARGET_N = 2.0, 1500, 5000
RSS_UNIT = 1 if sys.platform == "darwin" else 1024  # ru_maxrss: bytes on macOS, KiB on Linux


def scenario_data(n: int, steps: int) -> dict:
    """The tiled circle swap as scenario data: bench_sim.py's starts and goals, its radius, sensor and
    speed, every field parameter at its default, the ground the size of the lattice."""
    starts, goals = circle_swap(n)
    side = math.ceil(math.sqrt(n // CELL)) * PITCH
    world = {"name": f"circle_swap_{n}", "time_step": DT, "duration": round(steps * DT, 9), "ground": [side, side]}
    agents = [{"name": f"a{k}", "start": s.tolist(), "goal": g.tolist(), "radius": RADIUS, "sensor_radius": SENSOR, "max_speed": SPEED}
              for k, (s, g) in enumerate(zip(starts, goals))]
    return {"world": world, "agents": agents}


def export_args(formats: str) -> argparse.Namespace:
    """`vrmlgen export`'s world options as the command parses them."""
    parser = argparse.ArgumentParser()
    add_export_options(parser)
    return parser.parse_args(["--format", formats])


def default_formats() -> str:
    parser = argparse.ArgumentParser()
    add_export_options(parser)
    return parser.get_default("format")


def stepping(path: Path, steps: int) -> tuple[float, float]:
    """Wall and CPU seconds for `steps` steps of the scenario's Simulation, each followed by a copy of the positions."""
    sim = Simulation(vrmlgen.load_scenario(path))
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        sim.step()
        sim.positions.copy()
    return time.perf_counter() - start, time.process_time() - cpu


def command(args: list[str], folder: Path, label: str) -> dict:
    """Run `python ARGS` as a child (`-m vrmlgen ...`); its wall seconds, CPU seconds and peak memory (MB)."""
    with open(folder / f"{label}.out", "wb") as out, open(folder / f"{label}.err", "wb") as err:
        start = time.perf_counter()
        process = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err)
        _, status, usage = os.wait4(process.pid, 0)  # this child's own rusage, not the maximum over all children
        wall = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode:
        raise SystemExit(f"python {' '.join(args)}: exit status {process.returncode}\n{(folder / f'{label}.err').read_text()}")
    return {"s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_mb": usage.ru_maxrss * RSS_UNIT / 1e6}


def sizes(folder: Path) -> dict:
    return {p.name: p.stat().st_size for p in sorted(folder.iterdir())}


def breakdown(path: Path, steps: int, formats: str, folder: Path) -> dict:
    """Seconds of each part of `vrmlgen simulate` and `vrmlgen export` (run with `--parts-of`, in a
    child of its own)."""
    parts, clock = {}, time.perf_counter
    start = clock()
    scenario = vrmlgen.load_scenario(path)
    parts["load"] = clock() - start
    last = {}
    start = clock()
    result = kept(vrmlgen.simulate(scenario, progress=lambda done, total: last.update(at=clock())))  # as the commands keep it
    parts["engine"] = last["at"] - start  # the Simulation built and every step taken
    parts["analysis"] = clock() - last["at"]
    files = result.files(folder, safe_stem(scenario.name))
    for file, writer in files.items():
        start = clock()
        write_files({file: writer})
        parts[file.name.split(".", 1)[1]] = clock() - start
    start = clock()
    metrics_table(result)
    parts["table"] = clock() - start
    start = clock()
    vrmlgen.SimResult.load_npz(next(f for f in files if f.suffix == ".npz"))
    parts["load_npz"] = clock() - start
    options = export_options(export_args(formats))
    start = clock()
    world = options.world(scenario, result)
    parts["world"] = clock() - start
    for fmt in options.formats:  # each format rendered and written
        start = clock()
        write_files({folder / name: text for name, text in replace(options, formats=(fmt,)).render(world, "world").items()})
        parts[fmt] = clock() - start
    return parts


def run(n: int, steps: int, formats: str, detail: bool) -> dict:
    """One round at N: the stepping, the three commands and (with `detail`) the breakdown."""
    with tempfile.TemporaryDirectory(prefix="bench_pipeline_") as tmp:
        folder = Path(tmp)
        stem = f"circle_swap_{n}"
        path = folder / f"{stem}.json"
        path.write_text(json.dumps(scenario_data(n, steps)))
        wall, cpu = stepping(path, steps)
        row = {"n": n, "steps": steps, "formats": formats, "stepping_s": wall, "stepping_cpu_s": cpu}
        row["simulate"] = command(["-m", "vrmlgen", "simulate", str(path), "--out", str(folder / "simulate"), "--quiet"], folder, "simulate")
        row["simulate"]["files"] = sizes(folder / "simulate")
        row["export"] = command(["-m", "vrmlgen", "export", str(path), "--out", str(folder / "export"), "--format", formats, "--quiet"],
                                folder, "export")
        row["export"]["files"] = sizes(folder / "export")
        row["export_result"] = command(["-m", "vrmlgen", "export", str(path), "--result", str(folder / "simulate" / f"{stem}.npz"), "--out",
                                        str(folder / "export_result"), "--format", formats, "--quiet"], folder, "export_result")
        if detail:
            (folder / "parts").mkdir()
            parts = command([__file__, "--parts-of", str(path), "--steps", str(steps), "--formats", formats, "--out", str(folder / "parts")],
                            folder, "parts")
            row["breakdown_s"] = json.loads((folder / "parts.out").read_text())
            row["breakdown_peak_mb"] = parts["peak_mb"]
    return row


def median_row(rounds: list[dict]) -> dict:
    """The median of every time over the rounds; peaks the largest, sizes the first round's."""
    row = dict(rounds[0])
    row["stepping_s"] = statistics.median(r["stepping_s"] for r in rounds)
    row["stepping_cpu_s"] = statistics.median(r["stepping_cpu_s"] for r in rounds)
    for key in ("simulate", "export", "export_result"):
        row[key] = dict(rounds[0][key], s=statistics.median(r[key]["s"] for r in rounds),
                        cpu_s=statistics.median(r[key]["cpu_s"] for r in rounds), peak_mb=max(r[key]["peak_mb"] for r in rounds))
    if "breakdown_s" in row:
        row["breakdown_s"] = {k: statistics.median(r["breakdown_s"][k] for r in rounds) for k in rounds[0]["breakdown_s"]}
    row["rounds"] = len(rounds)
    return row


SIMULATE_PARTS = ("load", "engine", "analysis", "csv", "npz", "metrics.json", "table")
EXPORT_COMMON = ("load", "engine", "analysis")  # then the world and each format


def print_row(row: dict) -> None:
    step = row["stepping_s"]
    cells = [f"{row['n']:>6}", f"{step:9.2f} ({row['stepping_cpu_s']:.2f})"]
    for key in ("simulate", "export", "export_result"):
        r = row[key]
        ratio = f"({r['s'] / step:.1f}/{r['cpu_s'] / row['stepping_cpu_s']:.1f})"
        cells.append(f"{r['s']:9.2f} {ratio:>9} {r['peak_mb']:8.0f}")
    print("  ".join(cells), flush=True)
    files = {**row["simulate"]["files"], **row["export"]["files"]}
    print(f"{'':6}  files MB: " + ", ".join(f"{name.split('.', 1)[1]} {size / 1e6:.1f}" for name, size in files.items()))
    parts = row.get("breakdown_s")
    if parts:
        rendered = [k for k in parts if k not in SIMULATE_PARTS + ("load_npz", "world")]
        lines = (("simulate", SIMULATE_PARTS, row["simulate"]["s"]),
                 ("export", EXPORT_COMMON + ("world", *rendered), row["export"]["s"]),
                 ("--result", ("load", "load_npz", "world", *rendered), row["export_result"]["s"]))
        for label, keys, wall in lines:
            total = sum(parts[k] for k in keys)
            print(f"{'':6}  {label + ':':10}" + ", ".join(f"{k} {parts[k]:.2f}" for k in keys)
                  + f"; sum {total:.2f}, start-up and the rest {wall - total:.2f}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, action="append", metavar="N",
                        help=f"number of agents, a multiple of {CELL} (repeatable; default {' '.join(map(str, DEFAULT_AGENTS))})")
    parser.add_argument("--steps", type=int, default=DEFAULT_STEPS, help=f"steps of {DT} s per run (default {DEFAULT_STEPS})")
    parser.add_argument("--formats", default=default_formats(), help=f"export's --format (default its default, {default_formats()})")
    parser.add_argument("--rounds", type=int, default=1, help="rounds per N; times are the medians, peaks the largest (default 1)")
    parser.add_argument("--no-breakdown", dest="breakdown", action="store_false", help="skip the breakdown")
    parser.add_argument("--json", action="store_true", help="print one JSON object per N")
    parser.add_argument("--parts-of", type=Path, help=argparse.SUPPRESS)  # the breakdown's child: its parts as JSON
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.parts_of:
        print(json.dumps(breakdown(args.parts_of, args.steps, args.formats, args.out)))
        return
    agents = args.agents or list(DEFAULT_AGENTS)
    if any(n < CELL or n % CELL for n in agents):
        parser.error(f"--agents must be positive multiples of {CELL}")
    if args.steps < 1 or args.rounds < 1:
        parser.error("--steps and --rounds must be at least 1")

    if not args.json:
        print(f"tiled circle swap, {args.steps} steps of {DT} s; export --format {args.formats}; seconds wall (ratio to the stepping: wall/cpu), "
              f"peak: the command's maximum resident set size; {args.rounds} round(s), medians")
        print(f"{'N':>6}  {'stepping (cpu)':>16}  {'simulate':>9} {'(ratio)':>9} {'peak MB':>8}  {'export':>9} {'(ratio)':>9} {'peak MB':>8}  "
              f"{'--result':>9} {'(ratio)':>9} {'peak MB':>8}")
    rows = []
    for n in agents:
        row = median_row([run(n, args.steps, args.formats, args.breakdown) for _ in range(args.rounds)])
        rows.append(row)
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print_row(row)
    if not args.json:
        for row in rows:
            ratios = {k: row[k]["s"] / row["stepping_s"] for k in ("simulate", "export")}
            cpu = {k: row[k]["cpu_s"] / row["stepping_cpu_s"] for k in ("simulate", "export")}
            met = all(r <= TARGET_RATIO for r in ratios.values())
            peak = max(row[k]["peak_mb"] for k in ("simulate", "export", "export_result"))
            memory = (f"; peak {peak:.0f} MB, target under {TARGET_PEAK_MB} MB: {'met' if peak < TARGET_PEAK_MB else 'not met'}"
                      if row["n"] == TARGET_N else "")
            print(f"N = {row['n']}: simulate {ratios['simulate']:.1f}x ({cpu['simulate']:.1f}x cpu), export {ratios['export']:.1f}x "
                  f"({cpu['export']:.1f}x cpu) the stepping, "
                  f"target {TARGET_RATIO:g}x: {'met' if met else 'not met'}{memory}")


if __name__ == "__main__":
    main()
