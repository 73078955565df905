"""The paper's reproduction report: its scenarios simulated, its numbers recomputed beside the ones it prints.

Everything in the report is computed here from the bundled example scenarios and the paper's input
data below; the paper's printed results appear only as quoted strings, each compared with the
computed value at the precision the paper prints it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import __version__, plots, sweep
from .errors import ExportError
from .scenario import examples as bundled
from .sim import simulate
from .sim.analysis import displacement
from .sim.detect import ssd_distance
from .sim.obstacles import center_of
from .templating import render
from .world import palette

FIG10, NO_FIELD, SPD_DEMO, SSD_DEMO = "paper_fig10.toml", "paper_fig10_no_field.toml", "spd_demo.toml", "ssd_demo.toml"

# The paper's data. Table V: dynamic object and obstacle positions, and the distance d it prints.
PAPER_TABLE_V = (((4.79, -0.5, 0.3), (-9.29, -0.5, 0.3), "67"),
                 ((-1, -0.5, 0.3), (-3, -0.5, 0.3), "2"),
                 ((-1.6, -0.5, -1.8), (-3, -0.5, 0.3), "4.4"))
# A1-D1: start and final position, and the printed |V|, unit vector (x, y, z) and sum of its components.
PAPER_VECTORS = {"A1": ((25, 0, -12), (-34.77, 0, -0.29), "60.9063", ("0.98134", "0", "0.19226"), "1.1736"),
                 "B1": ((-33, 0, 2), (34.88, 0, -2.08), "68", ("0.9982", "0", "0.06"), "1.0582"),
                 "C1": ((-4, 0, -12), (0.05, 0, 14.29), "26.6", ("0.15225", "0", "0.98834"), "1.14059"),
                 "D1": ((7, 0, 12), (0.08, 0, -14.43), "27.155", ("0.2548", "0", "0.9733"), "1.2281")}
PAPER_K = (5, 10, 15)  # the repulsive values of Fig. 12
SWEEP = "obstacles.*.repulsion"
STRAIGHT = 1e-3  # m: a path within this of its start-goal line is straight
FIGURES = ("report_fig10_paths", "report_fig11_coordinates", "report_fig10_clearance", "report_fig12_paths", "report_fig12_clearance",
           "report_fig13_paths")


def compare(computed: float, printed: str) -> str:
    """The computed value against the printed one at the printed precision: `matches`, `last digit`
    (one unit apart in it, as rounding the parts before adding them gives), `sign dropped` or `differs`."""
    decimals = len(printed.partition(".")[2])
    shown, paper = f"{computed:.{decimals}f}", f"{float(printed):.{decimals}f}"
    if float(shown) == float(paper):
        return "matches"
    if shown.lstrip("-") == paper.lstrip("-"):
        return "**sign dropped**"
    return "last digit" if round(abs(float(shown) - float(paper)) * 10**decimals) == 1 else "**differs**"


def table_v() -> list[list[str]]:
    rows = []
    for k, (agent, obstacle, printed) in enumerate(PAPER_TABLE_V, 1):
        d = float(ssd_distance(agent, obstacle))
        rows.append([str(k), _vec(agent), _vec(obstacle), f"{d:.4g}", printed, compare(d, printed)])
    return rows


def vectors(fig10: plots.Run) -> tuple[list[list[str]], list[list[str]]]:
    """|V| rows and unit-vector rows for A1-D1 from the paper's positions, with the simulated |V|."""
    simulated = {m.name: m for m in fig10.result.metrics}
    norms, units = [], []
    for name, (start, end, printed_norm, printed_unit, printed_sum) in PAPER_VECTORS.items():
        v, norm = displacement(start, end)
        unit = v / norm
        m = simulated[name]
        norms.append([name, _vec(start), _vec(end), _vec(v), f"{norm:.4f}", printed_norm, compare(norm, printed_norm),
                      f"{m.V_norm:.4f}", "yes" if m.reached else "no"])
        flags = [compare(c, p) for c, p in zip(unit, printed_unit)]
        units.append([name, _vec(unit, 5), "(" + ", ".join(printed_unit) + ")", ", ".join(flags), f"{unit.sum():.5f}", printed_sum,
                      compare(unit.sum(), printed_sum), f"{np.linalg.norm(unit):.5f}"])
    return norms, units


def sweep_rows(runs: dict[int, plots.Run]) -> tuple[list[list[str]], list[list[str]]]:
    """Per agent and k: the smallest gap to an obstacle and the path length; per agent whether larger
    k kept it farther away on a longer path."""
    ks = sorted(runs)
    by_k = {k: {m.name: m for m in runs[k].result.metrics} for k in ks}
    obstacles = set(runs[ks[0]].result.obstacle_names)
    rows, verdicts = [], []
    for name in runs[ks[0]].result.agent_names:
        gaps = [min(by_k[k][name].min_clearance["obstacles"].values()) for k in ks]
        lengths = [by_k[k][name].path_length for k in ks]
        rows += [[name, str(k), f"{g:.6f}", f"{length:.6f}"] for k, g, length in zip(ks, gaps, lengths)]
        detected = any(e.agent == name and e.other in obstacles and e.kind == "detect_start" for k in ks for e in runs[k].result.events)
        farther, longer = _increasing(gaps), _increasing(lengths)
        verdict = ("holds" if farther and longer else "not tested: no obstacle came within its sensor" if not detected
                   else "**does not hold**")
        verdicts.append([name, "yes" if farther else "no", "yes" if longer else "no", verdict])
    return rows, verdicts


def field_rows(with_field: plots.Run, without: plots.Run) -> list[list[str]]:
    rows = []
    for a, agent in enumerate(with_field.scenario.agents):
        line = float(np.linalg.norm(np.subtract(agent.goal, agent.start)))
        cells = [agent.name, f"{line:.3f}"]
        for run in (with_field, without):
            m = run.result.metrics[a]
            deviation = _deviation(run.result.positions[:, a], agent.start, agent.goal)
            cells += [f"{m.path_length:.3f}", f"{deviation:.3f}", f"{min(m.min_clearance['obstacles'].values()):.3f}"]
        cells.append("yes" if _deviation(without.result.positions[:, a], agent.start, agent.goal) < STRAIGHT else "no")
        rows.append(cells)
    return rows


def demo_scenes(run: plots.Run) -> dict:
    """Tables I-II: when the sensor is apart from the object, touches it (d = r, interpolated between
    frames) and penetrates it, with the distance and the agent's colour then."""
    scenario, result = run.scenario, run.result
    agent, obstacle = scenario.agents[0], scenario.obstacles[0]
    if type(obstacle).METHOD == "SSD":  # eq. 5 between the centres against r1 + r2
        d = ssd_distance(result.positions[:, 0], center_of(obstacle))
        limit, measure, bound = agent.sensor_radius + obstacle.radius, "\\|C2 - C1\\|", "r1 + r2"
    else:  # eq. 3: the distance from the centre to the plane of the nearest face against r
        d = plots.obstacle_distances(run)[:, 0, 0]
        limit, measure, bound = agent.sensor_radius, "d", "r"
    times, colours, end = result.times, _colours(run), len(result.times) - 1
    k = int(np.argmax(d <= limit))
    if not (0 < k < end and d[k] <= limit):
        raise ExportError(f"{scenario.source}: expected the sensor to reach {obstacle.name} after the start and before the end")
    crossing = times[k - 1] + (d[k - 1] - limit) / (d[k - 1] - d[k]) * (times[k] - times[k - 1])
    own, response = colours[0], colours[k]
    before, after = slice(0, k), slice(k + 1, None)
    scenes = [["1", f"{measure} > {bound}", f"0 to {times[k - 1]:.2f}", f"{d[0]:.3f} at t = 0", own,
               _yes((d[before] > limit).all() and (colours[before] == own).all())],
              ["2", f"{measure} = {bound}", f"{crossing:.4f} (frame {times[k]:.2f})", f"{limit:.3f} (frame: {d[k]:.3f})", response,
               _yes(response != own)],
              ["3", f"{measure} < {bound}", f"{times[k + 1]:.2f} to {times[end]:.2f}", f"{d[end]:.3f} at t = {times[end]:.2f}",
               colours[end], _yes((d[after] < limit).all() and (colours[after] == response).all())]]
    return {"name": scenario.name, "agent": agent.name, "object": obstacle.name, "method": type(obstacle).METHOD, "measure": measure,
            "bound": bound, "limit": f"{limit:g}", "crossing": crossing, "scenes": scenes}


def reproduce(examples=bundled.FOLDER, progress=None) -> dict[str, bytes]:
    """`{file name: bytes}`: `report.md` and its figures (PNG). `progress(done, total)`, if given,
    hears of every run simulated and every figure drawn, one by one (`total` of them in all)."""
    examples = Path(examples)
    missing = [n for n in (FIG10, NO_FIELD, SPD_DEMO, SSD_DEMO) if not (examples / n).is_file()]
    if missing:
        raise ExportError(f"{examples}: expected the paper's scenarios {', '.join(missing)} (the bundled examples have them: leave out --examples)")
    done, total = 0, 4 + len(PAPER_K) + len(FIGURES)

    def finished(value):
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)
        return value

    fig10, no_field = (finished(plots.load_runs(examples / n)[0]) for n in (FIG10, NO_FIELD))
    variants = sweep.variants(examples / FIG10, [sweep.Setting(SWEEP, PAPER_K)])
    by_k = {k: finished(plots.Run(f"k = {k}", v.scenario, simulate(v.scenario))) for k, v in zip(PAPER_K, variants)}
    demos = [demo_scenes(finished(plots.load_runs(examples / n)[0])) for n in (SPD_DEMO, SSD_DEMO)]
    labelled = [plots.Run("with field", fig10.scenario, fig10.result), plots.Run("without field", no_field.scenario, no_field.result)]
    makers = dict(zip(FIGURES, (lambda: plots.paths_figure(fig10), lambda: plots.coordinates_figure(fig10),
                                lambda: plots.clearance_figure(fig10), lambda: plots.overlay_figure(list(by_k.values())),
                                lambda: plots.overlay_clearance_figure(list(by_k.values())), lambda: plots.overlay_figure(labelled)), strict=True))
    figures = {}
    for name, make in makers.items():  # one by one: drawing them takes about as long as the runs
        figures |= finished(plots.to_files({name: make()}, ("png",)))
    norms, units = vectors(fig10)
    sweep_table, verdicts = sweep_rows(by_k)
    ks = list(map(str, PAPER_K))
    text = render("report.md", table_v=table_v(), norms=norms, units=units, sweep=sweep_table, verdicts=verdicts, ks=", ".join(ks),
                  ks_arg=",".join(ks), sweep_path=SWEEP, field=field_rows(fig10, no_field), straight=f"{STRAIGHT * 1000:g} mm",
                  demos=demos, files={"fig10": FIG10, "no_field": NO_FIELD}, version=__version__, claim=_sum_claim(units))
    return {"report.md": text.encode("utf-8")} | figures


def _sum_claim(units) -> str:
    """The verdict on the paper's "when all components are added it will equal 1"."""
    wrong = [row[0] for row in units if abs(float(row[4]) - 1) > 1e-3]
    return (f"false for {', '.join(wrong)}: the components of a unit vector do not add to 1, its norm is 1" if wrong
            else "true for every agent")


def _increasing(values) -> bool:
    return all(b > a for a, b in zip(values, values[1:]))


def _deviation(path, start, goal) -> float:
    """The largest distance of a path from the straight line through start and goal."""
    start = np.asarray(start, float)
    u = (np.asarray(goal, float) - start) / np.linalg.norm(np.subtract(goal, start))
    rel = path - start
    return float(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max())


def _colours(run: plots.Run) -> np.ndarray:
    """The first agent's colour in every frame, `#rrggbb (field)`: SPD's response first, then
    another agent's, then SSD's."""
    response, agent = run.scenario.response, run.scenario.agents[0]
    named = ["#" + "".join(f"{round(c * 255):02x}" for c in rgb) + f" ({what})" for what, rgb in (
        ("own", agent.color), ("spd_color", response.spd_color), ("ssd_color", response.ssd_color), ("agent_color", response.agent_color))]
    return np.array(named, dtype=object)[palette.detection_states(run.result, response.agents)[:, 0]]


def _yes(flag) -> str:
    return "yes" if flag else "**no**"


def _vec(values, decimals: int | None = None) -> str:
    return "(" + ", ".join(f"{v:g}" if decimals is None else f"{v:.{decimals}f}" for v in np.asarray(values, float) + 0.0) + ")"
