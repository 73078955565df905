"""Benchmark: reading an existing world as an environment, and simulating in it.

A generated town of N buildings (default 5000: boxes, cylinders and detailed IndexedFaceSet houses
under Transforms, about 10 MB) in VRML97 and X3D XML; prints the time to read it into obstacles
(parse, walk, obstacles; median of the rounds) against the target (under 5 s), and the time per
step of agents crossing the town's boxes and cylinders read from it against the same obstacles
written in the scenario file, alternately in the same rounds.
Run: python benchmarks/bench_environment.py [--buildings N] [--rounds R] [--agents N] [--steps S]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vrmlgen import environment  # noqa: E402
from vrmlgen.scenario.model import Agent, Placement  # noqa: E402

HOUSE_RINGS = 12  # facets round a detailed house: what makes the file about 10 MB at 5000 buildings


def town(buildings: int, seed: int = 1) -> tuple[str, str]:
    """(VRML97 text, X3D XML text) of the same town: a grid of blocks 12 m apart."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(buildings)))
    wrl, x3d = ["#VRML V2.0 utf8\n"], ['<?xml version="1.0" encoding="UTF-8"?>\n<X3D profile="Interchange" version="4.0"><Scene>\n']
    for k in range(buildings):
        x, z = (k % side - side / 2) * 12.0, (k // side - side / 2) * 12.0
        yaw, height = float(rng.uniform(0, np.pi)), float(rng.uniform(3, 15))
        at = f"{x:.3f} {height / 2:.3f} {z:.3f}"
        if k % 3 == 0:
            geometry_wrl, geometry_x3d = f"Box {{ size 6 {height:.3f} 5 }}", f'<Box size="6 {height:.3f} 5"/>'
        elif k % 3 == 1:
            geometry_wrl, geometry_x3d = f"Cylinder {{ radius 3 height {height:.3f} }}", f'<Cylinder radius="3" height="{height:.3f}"/>'
        else:
            points, index = _house(height, rng)
            p = ", ".join(" ".join(f"{v:.4f}" for v in row) for row in points)
            i = " ".join(map(str, index))
            geometry_wrl = f"IndexedFaceSet {{ coord Coordinate {{ point [ {p} ] }} coordIndex [ {i} ] }}"
            geometry_x3d = f'<IndexedFaceSet coordIndex="{i}"><Coordinate point="{p}"/></IndexedFaceSet>'
        wrl.append(f"DEF B{k} Transform {{ translation {at} rotation 0 1 0 {yaw:.5f} children Shape {{ "
                   f"appearance Appearance {{ material Material {{ diffuseColor 0.7 0.6 0.5 }} }} geometry {geometry_wrl} }} }}\n")
        x3d.append(f'<Transform DEF="B{k}" translation="{at}" rotation="0 1 0 {yaw:.5f}"><Shape><Appearance><Material diffuseColor="0.7 0.6 0.5"/>'
                   f"</Appearance>{geometry_x3d}</Shape></Transform>\n")
    return "".join(wrl), "".join(x3d) + "</Scene></X3D>\n"


def _house(height: float, rng) -> tuple[np.ndarray, list[int]]:
    """A prism of HOUSE_RINGS x HOUSE_RINGS points on a jittered ellipse: its side faces and caps."""
    n = HOUSE_RINGS
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([3 * np.cos(angles), np.zeros(n), 2.5 * np.sin(angles)]) * rng.uniform(0.9, 1.1, (n, 1))
    levels = np.linspace(-height / 2, height / 2, n)
    points = np.concatenate([ring + (0, y, 0) for y in levels])
    index = []
    for level in range(n - 1):
        for j in range(n):
            a, b = level * n + j, level * n + (j + 1) % n
            index += [a, b, b + n, a + n, -1]
    index += list(range(n - 1, -1, -1)) + [-1] + list(range((n - 1) * n, n * n)) + [-1]
    return points, index


def read_seconds(path: Path, rounds: int) -> tuple[float, int]:
    agents = [Agent(name="A", start=(0, 0, 0), goal=(1, 0, 0), radius=0.3)]
    times, count = [], 0
    for _ in range(rounds):
        start = time.perf_counter()
        count = sum(o is not None for o in environment.load(path, Placement(), agents, set())[0].obstacles)
        times.append(time.perf_counter() - start)
    return statistics.median(times), count


def stepping(buildings: int, agents: int, steps: int, rounds: int, folder: Path) -> tuple[float, float]:
    """ms per step (medians) among the same boxes and cylinders, read from an environment and
    written in the scenario file, run alternately."""
    from vrmlgen import load_scenario
    from vrmlgen.sim import Simulation

    wrl, _ = town(buildings)
    (folder / "blocks.wrl").write_text("".join(line for line in wrl.splitlines(True) if "IndexedFaceSet" not in line))
    side = int(np.ceil(np.sqrt(buildings))) * 12.0
    lanes = np.linspace(-side / 2, side / 2, agents)  # a row of walkers along the south edge, 0.3 m bodies apart
    walkers = "".join(f'[[agents]]\nname = "W{k}"\nstart = [{x:.3f}, 0, {-side / 2 - 5 - 2 * (k % 2):.2f}]\ngoal = [{x:.3f}, 0, {side / 2 + 5:.2f}]\n'
                      f"radius = 0.3\nsensor_radius = 1.5\nmax_speed = 1.3\n" for k, x in enumerate(lanes))
    head = f"[world]\nduration = {steps * 0.1}\ntime_step = 0.1\n"
    (folder / "from_environment.toml").write_text(head + 'environment = "blocks.wrl"\n' + walkers)
    scenario = load_scenario(folder / "from_environment.toml")
    written = []
    for o in scenario.obstacles:
        kind = type(o).__name__
        if kind == "BoxObstacle":
            written.append(f'[[obstacles]]\ntype = "box"\nname = "{o.name}"\ncenter = {list(o.center)}\nsize = {list(o.size)}\nyaw = {float(np.degrees(o.yaw))!r}\n')
        else:
            written.append(f'[[obstacles]]\ntype = "cylinder"\nname = "{o.name}"\ncenter = {list(o.center)}\nradius = {o.radius!r}\nheight = {o.height!r}\n')
    (folder / "written.toml").write_text(head + walkers + "".join(written))
    times = {"environment": [], "written": []}
    for _ in range(rounds):
        for label, name in (("environment", "from_environment.toml"), ("written", "written.toml")):
            sim = Simulation(load_scenario(folder / name))
            start = time.perf_counter()
            for _ in range(steps):
                sim.step()
            times[label].append((time.perf_counter() - start) / steps * 1000)
    return statistics.median(times["environment"]), statistics.median(times["written"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--buildings", type=int, default=5000, help="buildings in the town (default 5000)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds; times are medians (default 3)")
    parser.add_argument("--agents", type=int, default=200, help="agents crossing the town in the stepping comparison (default 200)")
    parser.add_argument("--steps", type=int, default=100, help="steps of 0.1 s timed in the stepping comparison (default 100)")
    args = parser.parse_args()
    wrl, x3d = town(args.buildings)
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in (("town.wrl", wrl), ("town.x3d", x3d)):
            path = Path(tmp) / name
            path.write_text(text)
            seconds, count = read_seconds(path, args.rounds)
            print(f"{name}: {path.stat().st_size / 2**20:.1f} MB, {args.buildings} buildings -> {count} obstacles in {seconds:.2f} s "
                  f"(median of {args.rounds}; target under 5 s: {'met' if seconds < 5 else 'not met'})")
        boxes = args.buildings * 2 // 3
        environment_ms, written_ms = stepping(args.buildings, args.agents, args.steps, args.rounds, Path(tmp))
        print(f"stepping {args.agents} agents among the {boxes} boxes and cylinders of the town: {environment_ms:.2f} ms/step from the "
              f"environment, {written_ms:.2f} ms/step written in the scenario file (ratio {environment_ms / written_ms:.2f}; medians of {args.rounds})")


if __name__ == "__main__":
    main()
