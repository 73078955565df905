"""Benchmark: exporting animated worlds, vrmlgen against X3DPSAIL (PyPI `x3d`), side by side.

1. A synthetic 1000-agent x 1000-step result (smooth random walks, no simulator run): build_world,
   render .x3d and .wrl, export (render + atomic write), unreduced and reduced.
2. X3DPSAIL builds and serialises the same unreduced scene (a Transform, a 1001-key
   PositionInterpolator and 2 ROUTEs per agent, one TimeSensor); vrmlgen builds that very scene in
   its World model and renders it ("same scene"), and its full worlds; ratio X3DPSAIL / vrmlgen.
3. Keyframe reduction on examples/paper_fig10.toml: .x3d size unreduced and reduced.
4. CLI start-up: `vrmlgen export examples/paper_fig10.toml` against `python -c "import numpy"`.

Every time is a median over rounds that run each measurement once, interleaved (vrmlgen and
X3DPSAIL in the same process; the two commands alternately), so a busy machine slows both alike.
Wall and CPU seconds are printed: CPU time is the steadier of the two on a shared machine.

    python benchmarks/bench_export.py            # 1000 agents, 3 rounds, 7 CLI runs each
    python benchmarks/bench_export.py --quick    # 200 agents, 3 CLI runs each
    python benchmarks/bench_export.py --json     # one JSON object per measurement
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import json
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vrmlgen.writers import export, render
from vrmlgen.scenario import from_dict, load_scenario
from vrmlgen.sim import SimResult, simulate
from vrmlgen.world import Node, Route, World, build_world

ROOT = Path(__file__).resolve().parent.parent
FIG10 = ROOT / "examples" / "paper_fig10.toml"
STEPS, DT, SPEED, SPACING, RADIUS, SENSOR = 1000, 0.1, 1.2, 4.0, 0.3, 2.0
UNREDUCED = {"position_tolerance": 0.0, "heading_tolerance": 0.0}
JSON = False


def emit(row: dict, line: str) -> None:
    print(json.dumps(row) if JSON else line, flush=True)


def cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the CLI runs)."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def measure(tasks: dict, repeats: int) -> dict:
    """Every task once per round, `repeats` rounds, interleaved so that a busy machine slows all
    alike: {name: (median wall seconds, median CPU seconds, last value)}."""
    wall, cpu, value = {k: [] for k in tasks}, {k: [] for k in tasks}, {}
    for _ in range(repeats):
        for name, fn in tasks.items():
            w, c = time.perf_counter(), cpu_seconds()
            value[name] = fn()
            wall[name].append(time.perf_counter() - w)
            cpu[name].append(cpu_seconds() - c)
    return {k: (statistics.median(wall[k]), statistics.median(cpu[k]), value[k]) for k in tasks}


def synthetic(n: int, steps: int = STEPS, seed: int = 0):
    """A Scenario and a SimResult: n agents on a grid, each on a smooth random walk (turn rate an
    AR(1) process), heading along the motion, a few SPD/SSD detection spells each, no obstacles."""
    rng = np.random.default_rng(seed)
    cols = int(np.ceil(np.sqrt(n)))
    grid = np.arange(n)
    starts = np.insert((np.stack([grid % cols, grid // cols], axis=1) - (cols - 1) / 2) * SPACING, 1, 0.0, axis=1)  # a 4 m grid
    turn = np.zeros((steps, n))
    for k in range(1, steps):
        turn[k] = 0.95 * turn[k - 1] + 0.05 * rng.normal(0.0, 1.0, n)  # rad/s
    heading = rng.uniform(-np.pi, np.pi, n) + np.cumsum(turn * DT, axis=0)  # (steps, n)
    velocity = SPEED * np.stack([np.cos(heading), np.zeros_like(heading), -np.sin(heading)], axis=-1)  # yaw 0 faces +X
    positions = starts + np.concatenate([np.zeros((1, n, 3)), np.cumsum(velocity * DT, axis=0)])
    headings = np.concatenate([heading[:1], heading])
    spd, ssd = np.zeros((steps + 1, n), bool), np.zeros((steps + 1, n), bool)
    for a in range(n):
        for states, spells in ((spd, rng.integers(1, 3)), (ssd, rng.integers(1, 4))):
            for begin in rng.integers(0, steps - 60, spells):
                states[begin : begin + rng.integers(10, 60), a] = True
    names = tuple(f"a{k}" for k in range(n))
    extent = float(np.abs(positions[..., ::2]).max()) * 2 + 10
    world = {"name": f"synthetic_{n}", "duration": steps * DT, "time_step": DT, "ground": [extent, extent]}
    agents = [{"name": name, "start": positions[0, a].tolist(), "goal": positions[-1, a].tolist(), "radius": RADIUS,
               "sensor_radius": SENSOR} for a, name in enumerate(names)]
    result = SimResult(name=world["name"], times=np.round(np.arange(steps + 1) * DT, 9), positions=positions, headings=headings,
                       agent_names=names, obstacle_names=(), dynamic_names=(), obstacle_positions=np.zeros((steps + 1, 0, 3)),
                       spd_detect=spd, ssd_detect=ssd)
    return from_dict({"world": world, "agents": agents}), result


def x3dpsail_scene(result):
    """The unreduced scene in X3DPSAIL: per agent a Transform (sphere), a PositionInterpolator with
    every frame and 2 ROUTEs, all driven by one TimeSensor."""
    with contextlib.redirect_stdout(io.StringIO()):  # its import prints a greeting
        from x3d.x3d import (X3D, ROUTE, Appearance, Material, PositionInterpolator, Scene, Shape, Sphere, TimeSensor,
                             Transform)

    keys = (result.times / result.times[-1]).tolist()
    children = [TimeSensor(DEF="CLOCK", cycleInterval=float(result.times[-1]), loop=True)]
    for a, name in enumerate(result.agent_names):
        track = [tuple(p) for p in result.positions[:, a].tolist()]
        children += [
            Transform(DEF=name, translation=track[0], children=[
                Shape(appearance=Appearance(material=Material(diffuseColor=(0.8, 0.2, 0.2))), geometry=Sphere(radius=RADIUS))]),
            PositionInterpolator(DEF=f"{name}_POS", key=keys, keyValue=track),
            ROUTE(fromNode="CLOCK", fromField="fraction_changed", toNode=f"{name}_POS", toField="set_fraction"),
            ROUTE(fromNode=f"{name}_POS", fromField="value_changed", toNode=name, toField="set_translation")]
    return X3D(profile="Immersive", version="4.0", Scene=Scene(children=children))


def same_scene(result):
    """X3DPSAIL's scene (above) in vrmlgen's World model: the like-for-like comparison."""
    key = result.times / result.times[-1]
    nodes, routes = [Node("TimeSensor", "CLOCK", cycleInterval=float(result.times[-1]), loop=True)], []
    for a, name in enumerate(result.agent_names):
        nodes += [Node("Transform", name, translation=result.positions[0, a], children=[
                      Node("Shape", appearance=Node("Appearance", material=Node("Material", diffuseColor=(0.8, 0.2, 0.2))),
                           geometry=Node("Sphere", radius=RADIUS))]),
                  Node("PositionInterpolator", f"{name}_POS", key=key, keyValue=result.positions[:, a])]
        routes += [Route("CLOCK", "fraction_changed", f"{name}_POS", "set_fraction"), Route(f"{name}_POS", "value_changed", name, "set_translation")]
    return World(title=result.name, nodes=nodes, routes=routes, meta={"generator": "vrmlgen"}, duration=float(result.times[-1]))


def bench_worlds(n: int, repeats: int) -> None:
    """Sections 1 and 2: vrmlgen's build, render and export steps and X3DPSAIL's, in one round robin."""
    scenario, result = synthetic(n)
    variants = {"unreduced": UNREDUCED, "reduced": {}, "unreduced, bare": UNREDUCED | {"sensors": False, "paths": False}}
    worlds = {v: build_world(scenario, result, **options) for v, options in variants.items()} | {"same scene": same_scene(result)}
    out = Path(tempfile.mkdtemp(prefix="bench_export_"))
    tasks = {}
    for k, v in enumerate(worlds):
        tasks[v, "build_world"] = functools.partial(same_scene, result) if v == "same scene" else functools.partial(build_world, scenario, result, **variants[v])
        for fmt in ("x3d", "wrl"):
            tasks[v, f"render .{fmt}"] = functools.partial(render, worlds[v], f"bench.{fmt}")
            tasks[v, f"export .{fmt}"] = functools.partial(export, worlds[v], out / f"world{k}.{fmt}")
    try:
        scene = x3dpsail_scene(result)
        tasks["X3DPSAIL", "build"] = functools.partial(x3dpsail_scene, result)
        tasks["X3DPSAIL", "XML()"] = scene.XML
        try:
            x3dpsail_scene(synthetic(2, 100)[1]).VRML()
            tasks["X3DPSAIL", "VRML()"] = scene.VRML
        except Exception as error:  # noqa: BLE001 - report it and go on without this serialisation
            emit({"side": "X3DPSAIL", "step": "VRML()", "error": repr(error)}, f"  X3DPSAIL VRML() fails: {error!r}")
    except ImportError:
        print("x3d (X3DPSAIL) is not installed (pip install x3d): the comparison is skipped", file=sys.stderr)
    if not JSON:
        print(f"1-2. synthetic world: {n} agents x {STEPS} steps ({STEPS + 1} frames, dt {DT} s); median of {repeats} interleaved rounds")
        print(f"  {'variant':<16} {'step':<12} {'wall s':>8} {'CPU s':>8} {'MB':>8} {'MB/s':>7}")
    try:
        times = measure(tasks, repeats)
        size = {name: len(v.encode("utf-8")) if isinstance(v, str) else v.stat().st_size
                for name, (_, _, v) in times.items() if isinstance(v, (str, Path))}
    finally:
        shutil.rmtree(out)
    for (variant, step), (wall, cpu, _) in times.items():
        row = {"side": "X3DPSAIL" if variant == "X3DPSAIL" else "vrmlgen", "variant": variant, "step": step,
               "wall_s": round(wall, 4), "cpu_s": round(cpu, 4)}
        line = f"  {variant:<16} {step:<12} {wall:8.3f} {cpu:8.3f}"
        if step == "build_world" and worlds[variant].stats:
            row["position_keys"] = worlds[variant].stats["position_keys"]
            line += f"  position keys {row['position_keys'][0]} -> {row['position_keys'][1]}"
        elif (variant, step) in size:
            mb = size[variant, step] / 1e6
            row |= {"mb": round(mb, 3), "mb_per_s": round(mb / wall, 2)}
            line += f" {mb:8.2f} {mb / wall:7.1f}"
        emit(row, line)

    if not JSON and ("X3DPSAIL", "build") in times:
        print("  ratio X3DPSAIL (build + serialise) / vrmlgen (build_world + render), wall (CPU); target at least 5")
    for method, fmt in (("XML()", "x3d"), ("VRML()", "wrl")):
        if ("X3DPSAIL", method) not in times:
            continue
        for variant in ("same scene", "unreduced", "unreduced, bare"):
            ratio = [(times["X3DPSAIL", "build"][i] + times["X3DPSAIL", method][i])
                     / (times[variant, "build_world"][i] + times[variant, f"render .{fmt}"][i]) for i in (0, 1)]
            emit({"measure": "ratio", "x3dpsail": method, "vrmlgen": f"{variant} .{fmt}", "wall": round(ratio[0], 2),
                  "cpu": round(ratio[1], 2), "target": 5, "met": ratio[0] >= 5},
                 f"  {method:<6} vs {variant + ' .' + fmt:<20} {ratio[0]:6.2f} ({ratio[1]:.2f})  {'met' if ratio[0] >= 5 else 'NOT met'}")


def bench_reduction() -> None:
    scenario = load_scenario(FIG10)
    result = simulate(scenario)
    sizes = {}
    for variant, options in (("unreduced", UNREDUCED), ("reduced", {})):
        world = build_world(scenario, result, **options)
        sizes[variant] = len(render(world, "fig10.x3d").encode("utf-8"))
        before, after = world.stats["position_keys"]
        emit({"measure": "reduction", "variant": variant, "bytes": sizes[variant], "position_keys": [before, after]},
             f"  {variant:<10} {sizes[variant] / 1e3:10.1f} kB   position keys {before} -> {after}")
    ratio = sizes["reduced"] / sizes["unreduced"]
    emit({"measure": "reduction", "ratio": round(ratio, 4), "target": 0.1, "met": ratio <= 0.1},
         f"  reduced / unreduced = {ratio:.4f}  (target at most 0.1: {'met' if ratio <= 0.1 else 'NOT met'})")


def bench_cli(runs: int) -> None:
    script = Path(sys.executable).with_name("vrmlgen")  # the console script itself, not a version manager's shim
    vrmlgen = [str(script)] if script.exists() else [shutil.which("vrmlgen") or "vrmlgen"]
    with tempfile.TemporaryDirectory() as out:
        commands = {"vrmlgen export": vrmlgen + ["export", str(FIG10), "--out", out, "--format", "wrl,x3d,html"],
                    "import numpy": [sys.executable, "-c", "import numpy"]}
        tasks = {name: functools.partial(subprocess.run, command, check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
                 for name, command in commands.items()}
        times = measure(tasks, runs)  # a, b, a, b, ...
    for name, (wall, cpu, _) in times.items():
        emit({"measure": "cli", "command": name, "wall_s": round(wall, 4), "cpu_s": round(cpu, 4), "runs": runs},
             f"  {name:<16} {wall:8.3f} {cpu:8.3f}")
    ratio = [times["vrmlgen export"][i] / times["import numpy"][i] for i in (0, 1)]
    emit({"measure": "cli", "wall": round(ratio[0], 3), "cpu": round(ratio[1], 3), "target": 3, "met": ratio[0] < 3},
         f"  ratio {ratio[0]:.2f} ({ratio[1]:.2f})  target under 3: {'met' if ratio[0] < 3 else 'NOT met'}")


def main(argv=None) -> None:
    global JSON
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 agents and 3 CLI runs, for a smoke run")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of the world measurements (default 3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per measurement")
    args = parser.parse_args(argv)
    JSON = args.json
    n, cli_runs = (200, 3) if args.quick else (1000, 7)

    bench_worlds(n, args.repeats)
    if not JSON:
        print(f"3. keyframe reduction, {FIG10.relative_to(ROOT)} rendered to .x3d")
    bench_reduction()
    if not JSON:
        print(f"4. CLI start-up, median of {cli_runs} interleaved runs; ratio vrmlgen export / import numpy, wall (CPU)")
        print(f"  {'command':<16} {'wall s':>8} {'CPU s':>8}")
    bench_cli(cli_runs)


if __name__ == "__main__":
    main()
