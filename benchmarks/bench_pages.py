"""Benchmark: crowd pages in headless Chromium with software WebGL (2 cores, no GPU).

The tiled circle swap of bench_sim.py (1000 and 10 000 agents, 600 steps) is simulated and exported
as self-contained pages with their defaults (a crowd's), and paper_fig10 beside them as the
viewers' own floor. Each page is opened in a fresh browser by page_timing.mjs, the pages in turn
round after round, and the medians printed:

  load   s from navigation until the player runs and two frames are drawn
  frame  s between frames while playing (median)
  pause  s from a mouse click on Pause until the first frame after it was handled
  size   MB of the page (without the X_ITE runtime beside an .xite.html page)

    python benchmarks/bench_pages.py                 # 1000 and 10 000 agents, 3 rounds
    python benchmarks/bench_pages.py --agents 1000 --rounds 5
    python benchmarks/bench_pages.py --json          # one JSON object per page
    python benchmarks/bench_pages.py --baseline /tmp/old   # and the pages of another checkout
                                                          # (git worktree add /tmp/old REV), timed in the same rounds

Needs the test harness's browser and npm packages: `sh tests/setup.sh`.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_pipeline import scenario_data  # noqa: E402

import vrmlgen  # noqa: E402
from vrmlgen.export_options import ExportOptions  # noqa: E402
from vrmlgen.atomic import write_files  # noqa: E402
from vrmlgen.scenario import from_dict  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TIMING = Path(__file__).resolve().parent / "page_timing.mjs"
STEPS = 600
FIGURES = ("load", "frame", "pause")


def pages(scenario, folder: Path, **options) -> list[Path]:
    """The scenario simulated and exported as self-contained X3DOM and X_ITE pages."""
    export = ExportOptions(formats=("html", "xite"), self_contained=True, **options)
    files = export.render(export.world(scenario, vrmlgen.simulate(scenario)), str(folder / scenario.name))
    write_files(files)
    return [folder / f"{scenario.name}.html", folder / f"{scenario.name}.xite.html"]


def export_all(agents: list[int], folder: Path) -> list[Path]:
    """paper_fig10 and the circle swaps of `agents` as pages in `folder`."""
    made = pages(vrmlgen.load_scenario(ROOT / "examples" / "paper_fig10.toml"), folder)
    for n in agents:
        made += pages(from_dict(scenario_data(n, STEPS)), folder)
    return made


def baseline_pages(checkout: Path, agents: list[int], folder: Path) -> list[Path]:
    """The same pages exported by the vrmlgen of another checkout (this script run with it first on
    the path)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    subprocess.run([sys.executable, __file__, "--export-only", str(folder), "--agents", *map(str, agents)], env=env, check=True)
    return sorted(folder.glob("*.html"), key=lambda p: p.stat().st_size)


def timing(page: Path) -> dict:
    out = subprocess.run(["node", str(TIMING), str(page)], capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--baseline", type=Path, metavar="CHECKOUT", help="also time the pages another checkout exports")
    parser.add_argument("--export-only", type=Path, metavar="DIR", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.export_only:
        export_all(args.agents, args.export_only)
        return
    with tempfile.TemporaryDirectory() as tmp:
        targets = export_all(args.agents, Path(tmp))
        if args.baseline:
            targets += baseline_pages(args.baseline, args.agents, Path(tmp) / "baseline")
        runs = {page: [] for page in targets}
        for _ in range(args.rounds):
            for page in targets:
                runs[page].append(timing(page))
        if not args.json:
            print(f"{'page':38} {'MB':>6} {'load s':>7} {'frame s':>8} {'pause s':>8}  (medians of {args.rounds})")
        for page, rows in runs.items():
            failed = [r["error"] for r in rows if "error" in r]
            name = f"baseline/{page.name}" if page.parent.name == "baseline" else page.name
            row = {"page": name, "size_mb": round(page.stat().st_size / 1e6, 2), "rounds": len(rows), "errors": failed}
            row |= {f: round(statistics.median(r[f] for r in rows if f in r), 3) if len(failed) < len(rows) else None for f in FIGURES}
            if args.json:
                print(json.dumps(row), flush=True)
            else:
                figures = " ".join(f"{row[f]:>8.2f}" if row[f] is not None else f"{'-':>8}" for f in FIGURES)
                print(f"{row['page']:38} {row['size_mb']:>6.2f} {figures}" + (f"  failed: {failed[0]}" if failed else ""), flush=True)


if __name__ == "__main__":
    main()
