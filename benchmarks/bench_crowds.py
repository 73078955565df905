"""Benchmark: crowds as the field measures them, vrmlgen beside JuPedSim on the same scenes.

The scenes (`crowd_scenes.py`) are those crowd-simulation users check first: RiMEA test 1 (one
person, a 40 m corridor), test 4 (speed against density, beside Weidmann's fundamental diagram),
test 6 (20 people round a corner), corridors where two people or ten of mixed sizes (a wheelchair
among them) meet head-on, the bottleneck of Seyfried et al. (2009) and Liddle et al. (2011) at
widths 0.8-2.4 m, and ISO 20414's counterflow. Every peer runs the same geometry from the same
starts, and one piece of code (`crowd_measures.py`) measures all of them from the trajectories:
who got out and when, the specific flow in the door, mean speed, the deepest overlap of two bodies
and of a body into a wall, who stood still for over 10 s, and the wall time of stepping alone.

    python benchmarks/bench_crowds.py                          # every scene, vrmlgen and (if installed) JuPedSim CFSM
    python benchmarks/bench_crowds.py --scenes bottleneck --peers vrmlgen,cfsm,avm --plots out/
    python benchmarks/bench_crowds.py --scenes bottleneck --repulsion 1:1,15:15   # vrmlgen's agent:obstacle k
    python benchmarks/bench_crowds.py --json

`pip install jupedsim` adds the JuPedSim peers (cfsm, avm, sfm, gcfm: its models); without it only
vrmlgen runs. `--plots DIR` writes flow_width.png (specific flow against door width with the
experiments' band) and fundamental_diagram.png (speed against density with Weidmann's curve);
they need matplotlib.
"""

from __future__ import annotations

import argparse
import json
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import crowd_measures as measure  # noqa: E402
import crowd_scenes as scenes  # noqa: E402

WIDTHS = (0.8, 1.0, 1.2, 1.6, 2.0, 2.4)
DENSITIES = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)
SHARES = (0.0, 0.1, 0.3, 0.5)
EXPERIMENTS = (1.6, 1.9)  # specific flow (persons/(m·s)) in the bottleneck experiments (Seyfried 2009, Kretz 2006, Liddle 2011)
FD_AREA, FD_WINDOW = ((13.0, 0.0), (17.0, 4.0)), (3.0, 10.0)  # RiMEA 4: where and when speeds are measured
SCENES = {
    "rimea1": lambda: [scenes.corridor_walk()],
    "rimea4": lambda: [scenes.corridor_density(d) for d in DENSITIES],
    "rimea6": lambda: [scenes.corner()],
    "corridors": lambda: [scenes.head_on((0.3, 0.3)), scenes.head_on((0.2, 0.45)), scenes.mixed_corridor()],
    "bottleneck": lambda: [scenes.bottleneck(w) for w in WIDTHS],
    "counterflow": lambda: [scenes.counterflow(s) for s in SHARES],
}


def run(job):
    """One scene by one peer: its measures as a dict."""
    scene, peer, repulsion, exits = job
    if peer == "vrmlgen":
        from crowd_vrmlgen import vrmlgen_run

        field = {} if repulsion is None else {"agent_repulsion": repulsion[0], "obstacle_repulsion": repulsion[1]}
        times, xy, wall = vrmlgen_run(scene, exits, **field)
        name = ("vrmlgen" if repulsion is None else f"vrmlgen k={repulsion[0]:g}:{repulsion[1]:g}") + (" (exits)" if exits else "")
    else:
        from crowd_peers import jupedsim_run

        times, xy, wall = jupedsim_run(scene, peer)
        name = f"JuPedSim {peer.upper()}"
    left = measure.left_at(times, xy)
    out = np.isfinite(left)
    row = {"scene": scene.name, "peer": name, "people": len(left), "out": int(out.sum()),
           "last_out": float(left[out].max()) if out.any() else None,
           "mean_travel": float(left[out].mean()) if out.any() else None,
           "overlap": measure.largest_overlap(xy, scene.radius, every=5),
           "in_wall": measure.deepest_in_wall(scene.walkable, xy, scene.radius, every=5),
           "stalled": measure.stalled(times, xy, left), "wall_s": wall, "wall_per_sim_s": wall / scene.duration}
    if scene.width:
        flow, gap = measure.specific_flow(measure.crossings(times, xy, scene.lines["door"]), scene.width)
        row.update(width=scene.width, specific_flow=flow, longest_gap=gap)
    if "area" in scene.lines:
        density, speed = measure.speeds_in(times, xy, scene.lines["area"], FD_WINDOW)
        row.update(density=density, speed=speed, weidmann=float(scenes.weidmann(density)))
    if "corridor" in scene.lines:
        lanes, mixed = measure.lane_order(times, xy, scene.exit_of, scene.lines["corridor"])
        row.update(lanes=lanes, lanes_mixed=mixed)
    return row


def table(rows) -> str:
    """The rows as a Markdown table."""
    columns = [("scene", "scene", "{}"), ("peer", "peer", "{}"), ("out", "out", "{}"), ("people", "of", "{}"), ("last_out", "last out (s)", "{:.1f}"),
               ("mean_travel", "mean travel (s)", "{:.1f}"), ("specific_flow", "J_s (1/(m·s))", "{:.2f}"), ("longest_gap", "longest door gap (s)", "{:.2f}"),
               ("density", "density (1/m²)", "{:.2f}"), ("speed", "speed (m/s)", "{:.2f}"), ("weidmann", "Weidmann (m/s)", "{:.2f}"),
               ("lanes", "lanes Φ", "{:.2f}"), ("lanes_mixed", "Φ if mixed", "{:.2f}"),
               ("overlap", "overlap (m)", "{:.3f}"), ("in_wall", "into wall (m)", "{:.3f}"), ("stalled", "stood > 10 s", "{}"),
               ("wall_per_sim_s", "wall s / sim s", "{:.4f}")]
    used = [c for c in columns if any(r.get(c[0]) is not None for r in rows)]
    lines = ["| " + " | ".join(c[1] for c in used) + " |", "|" + "|".join("---" for _ in used) + "|"]
    for r in rows:
        lines.append("| " + " | ".join("" if r.get(k) is None or (isinstance(r.get(k), float) and np.isnan(r[k])) else f.format(r[k])
                                        for k, _, f in used) + " |")
    return "\n".join(lines)


def plots(rows, folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    peers = sorted({r["peer"] for r in rows})
    door = [r for r in rows if "width" in r]
    if door:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.axhspan(*EXPERIMENTS, color="0.85", label="experiments (Seyfried 2009, Kretz 2006, Liddle 2011)")
        for peer in peers:
            mine = sorted((r["width"], r["specific_flow"]) for r in door if r["peer"] == peer)
            if mine:
                ax.plot(*zip(*mine), "o-", label=peer)
        ax.set(xlabel="door width (m)", ylabel="specific flow (persons/(m·s))", ylim=(0, 2.6), title="100 people through a door")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(folder / "flow_width.png", dpi=110)
    fd = [r for r in rows if "density" in r]
    if fd:
        fig, ax = plt.subplots(figsize=(6, 4))
        rho = np.linspace(0.3, 5.4, 100)
        ax.plot(rho, scenes.weidmann(rho), "k--", label="Weidmann (1993)")
        for peer in peers:
            mine = sorted((r["density"], r["speed"]) for r in fd if r["peer"] == peer and not np.isnan(r["density"]))
            if mine:
                ax.plot(*zip(*mine), "o", label=peer)
        ax.set(xlabel="density (persons/m²)", ylabel="speed (m/s)", title="RiMEA 4: speed against density")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(folder / "fundamental_diagram.png", dpi=110)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", default=",".join(SCENES), help=f"comma-separated, of {', '.join(SCENES)} (default: all)")
    parser.add_argument("--peers", default=None, help="comma-separated, of vrmlgen, cfsm, avm, sfm, gcfm (default: vrmlgen, and cfsm when jupedsim is installed)")
    parser.add_argument("--repulsion", default=None, help="vrmlgen's agent_repulsion:obstacle_repulsion pairs, comma-separated (default: the scenario defaults)")
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel (default: 2)")
    parser.add_argument("--plots", type=Path, default=None, help="folder for flow_width.png and fundamental_diagram.png")
    parser.add_argument("--json", action="store_true", help="one JSON object per run instead of the table")
    parser.add_argument("--exits", action="store_true", help="vrmlgen's people leave by an [[exits]] entry at the scene's exit, as the peers' do, "
                        "instead of walking on past it to a goal")
    args = parser.parse_args(argv)
    unknown = set(args.scenes.split(",")) - set(SCENES)
    if unknown:
        parser.error(f"unknown scenes {sorted(unknown)}; expected {', '.join(SCENES)}")
    if args.peers is None:
        try:
            import jupedsim  # noqa: F401

            peers = ["vrmlgen", "cfsm"]
        except ImportError:
            print("jupedsim is not installed (pip install jupedsim): only vrmlgen runs", file=sys.stderr)
            peers = ["vrmlgen"]
    else:
        peers = args.peers.split(",")
    repulsions = [None] if args.repulsion is None else [tuple(float(k) for k in pair.split(":")) for pair in args.repulsion.split(",")]
    jobs = [(scene, peer, k, args.exits) for name in args.scenes.split(",") for scene in SCENES[name]() for peer in peers
            for k in (repulsions if peer == "vrmlgen" else [None])]
    with Pool(args.jobs) as pool:
        rows = pool.map(run, jobs, chunksize=1)
    if args.json:
        for r in rows:
            print(json.dumps(r))
    else:
        print(table(rows))
    if args.plots:
        plots(rows, args.plots)


if __name__ == "__main__":
    main()
