"""`vrmlgen simulate`: trajectories (CSV, NPZ, JuPedSim SQLite, PedPy text) and metrics (JSON) of a scenario."""

from __future__ import annotations

from pathlib import Path

from ..scenario.examples import locate
from .output import kept, progress_bar, say, stage


def add_command(commands) -> None:
    simulate = commands.add_parser("simulate", help="simulate a scenario: trajectories (CSV, NPZ) and metrics (JSON)")
    simulate.add_argument("scenario", type=locate, help="a scenario file (.toml, .json, .yaml) or a bundled example's name")
    simulate.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    simulate.add_argument("--format", default="csv,npz", help="comma-separated trajectory files: csv, npz, sqlite (JuPedSim's, schema version 2, "
                                                               "for PedPy and JuPedSim's viewer), pedpy-txt (the PedPy / Jülich archive text); "
                                                               "the metrics (.metrics.json) always (default csv,npz)")
    simulate.set_defaults(run=run)


def run(args) -> int:
    from ..atomic import safe_stem, write_files
    from ..scenario import load_scenario
    from ..trajectories import write

    formats = write.formats_of(args.format)
    with stage(args, "load"):
        scenario = load_scenario(args.scenario)
    from ..sim import simulate  # the engine and its compiled loops, once the scenario holds
    with stage(args, "simulate"), progress_bar(args, "simulate") as progress:
        result = kept(simulate(scenario, progress=progress))
    with stage(args, "write"):
        write_files(write.files(result, scenario, args.out, safe_stem(scenario.name), formats))  # streamed: CSV and NPZ are not held whole
    say(args, metrics_table(result))
    return 0


def metrics_table(result) -> str:
    """A short aligned table of the per-agent metrics."""
    rows = [("agent", "reached", "arrival s", "|V| m", "path m", "clearance m", "status")]
    for m in result.metrics:
        gaps = list(m.min_clearance["obstacles"].values()) + ([m.min_clearance["agents"]] if m.min_clearance["agents"] is not None else [])
        rows.append((m.name, "yes" if m.reached else "no", "-" if m.arrival_time is None else f"{m.arrival_time:.2f}",
                     f"{m.V_norm:.3f}", f"{m.path_length:.3f}", f"{min(gaps):.3f}" if gaps else "-", m.status))
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
    table = ["  ".join(cell.ljust(w) if c == 0 else cell.rjust(w) for c, (cell, w) in enumerate(zip(row, widths))) for row in rows]
    return "\n".join(table + stages_lines(result) + exits_lines(result) + waiting_lines(result))


def stages_lines(result) -> list[str]:
    """A line per stage of the journeys that anyone reached: how many passed it (or were released from it) and when."""
    lines = []
    for stage in result.stages:
        verb = "released from" if stage["kind"] == "waiting" else "passed"
        when = f", the first at {stage['first']:.2f} s, the last at {stage['last']:.2f} s" if stage["passed"] else ""
        waited = f", waiting {stage['waited'][0]:.2f}-{stage['waited'][1]:.2f} s" if stage.get("waited") else ""
        still = f"; {stage['still']} still there at the end" if stage.get("still") else ""
        lines.append(f"{verb} {stage['name']}: {stage['passed']} of {stage['reached']}{when}{waited}{still}")
    return lines


def waiting_lines(result) -> list[str]:
    """A line for the people released who never got in (their spot stayed taken), if any."""
    waiting = [m.name for m in result.metrics if m.status == "waiting"]
    return [f"still waiting to enter at the end: {len(waiting)} ('{waiting[0]}'{', ...' if len(waiting) > 1 else ''})"] if waiting else []


def exits_lines(result) -> list[str]:
    """A line per exit: how many left by it, the first and the last when."""
    return [f"left by {name}: {len(times)} of {len(result.agent_names)}, the first at {times[0]:.2f} s, the last at {times[-1]:.2f} s"
            for name, times in result.departures().items()]
