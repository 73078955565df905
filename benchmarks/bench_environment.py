"""Benchmark: reading an existing world as an environment, and simulating in it.

A generated town of N buildings (default 5000: boxes, cylinders and detailed IndexedFaceSet houses
under Transforms, about 10 MB) in VRML97 and X3D XML; prints the time to read it into obstacles
(parse, walk, obstacles; median of the rounds) against the target (under 5 s), and the time per
step of agents crossing the town's boxes and cylinders read from it against the same obstacles
written in the scenario file, alternately in the same rounds. First, a castle of a few large
meshes (a curtain wall 0.25 m thick with its towers, gates and a fence 0.15 m thick inside, as one
IndexedFaceSet 70 m across; a keep; hills as one ElevationGrid 200 m across): the time to load a
scenario in it and make its simulation, the processor time per step of 30 people walking in through
its gates, and the deepest any body goes into a mesh (libigl's exact distances, from the test
extras). Run it in a checkout of each version, alternately, to compare them.
Run: python benchmarks/bench_environment.py [--buildings N] [--rounds R] [--agents N] [--steps S] [--castle-only]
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


def castle() -> str:
    """VRML97 text of the castle: a flat ground (a Box), the hills, the wall ring and the keep."""
    ring, faces = [], []

    def prism(corners, low, high):  # a closed prism over a counter-clockwise polygon (x, z)
        base = len(ring) // 3
        for y in (low, high):
            ring.extend(c for x, z in corners for c in (x, y, z))
        n = len(corners)
        faces.extend([list(range(base + n - 1, base - 1, -1)), list(range(base + n, base + 2 * n))])
        faces.extend([base + k, base + (k + 1) % n, base + n + (k + 1) % n, base + n + k] for k in range(n))

    half, thick, gate = 30.0, 0.25, 2.0
    for sign in (-1, 1):  # the south and north walls, each with a gate in its middle; the east and west walls
        for a, b in ((-half, -gate), (gate, half)):
            prism([(a, sign * half - thick / 2), (b, sign * half - thick / 2), (b, sign * half + thick / 2), (a, sign * half + thick / 2)], 0, 5)
        prism([(sign * half - thick / 2, -half), (sign * half + thick / 2, -half), (sign * half + thick / 2, half), (sign * half - thick / 2, half)], 0, 5)
    prism([(-10, -15.075), (10, -15.075), (10, -14.925), (-10, -14.925)], 0, 1.2)  # a fence 0.15 m thick across the way in
    for cx in (-half, half):
        for cz in (-half, half):
            angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
            prism([(cx + 3 * np.cos(t), cz - 3 * np.sin(t)) for t in angles], 0, 8)
    walls = " ".join(f"{v:g}" for v in ring)
    index = " ".join(" ".join(map(str, f)) + " -1" for f in faces)
    n, spacing = 101, 2.0
    u = (np.arange(n) - (n - 1) / 2) * spacing
    rim = np.maximum(np.abs(u)[:, None], np.abs(u)[None, :])
    heights = np.where(rim < 40, -1.0, -1.0 + 9.0 * np.clip((rim - 40) / 30, 0, 1) ** 2)
    hills = " ".join(f"{h:.3f}" for h in heights.ravel())
    return ("#VRML V2.0 utf8\n"
            "DEF Ground Transform { translation 0 -0.5 0 children Shape { geometry Box { size 200 1 200 } } }\n"
            f"DEF Hills Transform {{ translation {u[0]:g} 0 {u[0]:g} children Shape {{ geometry ElevationGrid {{ xDimension {n} zDimension {n} "
            f"xSpacing {spacing:g} zSpacing {spacing:g} height [ {hills} ] }} }} }}\n"
            f"DEF Walls Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ {walls} ] }} coordIndex [ {index} ] }} }}\n"
            "DEF Keep Transform { translation 0 6 0 rotation 0 1 0 0.3 children Shape { geometry IndexedFaceSet { "
            "coord Coordinate { point [ -5 -6 -5, 5 -6 -5, 5 -6 5, -5 -6 5, -5 6 -5, 5 6 -5, 5 6 5, -5 6 5 ] } "
            "coordIndex [ 3 2 1 0 -1, 4 5 6 7 -1, 0 1 5 4 -1, 1 2 6 5 -1, 2 3 7 6 -1, 3 0 4 7 -1 ] } } }\n")


def castle_figures(agents: int, steps: int, rounds: int, folder: Path) -> tuple[float, float, float]:
    """(s to load the scenario and make its simulation, ms per step, both in processor time, and the
    deepest a body went into a mesh in m) for people walking from south of the castle through both gates to a goal in the north; medians."""
    import igl
    import trimesh

    from vrmlgen import load_scenario
    from vrmlgen.sim import Simulation

    (folder / "castle.wrl").write_text(castle())
    lanes = np.linspace(-25, 25, agents)
    walkers = "".join(f'[[agents]]\nname = "P{k}"\nstart = [{x:.3f}, 0, {-36 - 1.5 * (k % 3):.2f}]\ngoal = [0, 0, 45]\n'
                      f"radius = 0.3\nsensor_radius = 1.5\nmax_speed = 1.3\n" for k, x in enumerate(lanes))
    (folder / "castle.toml").write_text(f'[world]\nduration = {steps * 0.1}\ntime_step = 0.1\nenvironment = "castle.wrl"\nground = [200, 200]\n' + walkers)
    loads, per_step, depth = [], [], 0.0
    for _ in range(rounds):
        start = time.process_time()  # processor time, as the steps: less at the mercy of a shared machine than the wall clock
        scenario = load_scenario(folder / "castle.toml")
        sim = Simulation(scenario)
        loads.append(time.process_time() - start)
        meshes = [trimesh.Trimesh(np.asarray(o.center) + o.loaded_mesh.vertices, o.loaded_mesh.faces) for o in scenario.obstacles
                  if type(o).__name__ == "MeshObstacle"]
        start, track = time.process_time(), []
        for _ in range(steps):
            sim.step()
            track.append(sim.positions.copy())
        per_step.append((time.process_time() - start) / steps * 1000)
        centres = np.concatenate(track)
        radius = np.tile(sim.radius, steps)
        for tm in meshes:
            tm.fix_normals(multibody=True)
            sign = igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL if tm.is_watertight else igl.SIGNED_DISTANCE_TYPE_UNSIGNED
            d = igl.signed_distance(centres, np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64), sign_type=sign)[0]
            depth = max(depth, float((radius - d).max()))
    return statistics.median(loads), statistics.median(per_step), depth


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--buildings", type=int, default=5000, help="buildings in the town (default 5000)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds; times are medians (default 3)")
    parser.add_argument("--agents", type=int, default=200, help="agents crossing the town in the stepping comparison (default 200)")
    parser.add_argument("--steps", type=int, default=100, help="steps of 0.1 s timed in the stepping comparison (default 100)")
    parser.add_argument("--castle-only", action="store_true", help="only the castle's figures")
    args = parser.parse_args()
    wrl, x3d = town(args.buildings)
    with tempfile.TemporaryDirectory() as tmp:
        load, ms, depth = castle_figures(30, args.steps, args.rounds, Path(tmp))
        print(f"castle (processor time): scenario loaded and simulation made in {load:.2f} s, 30 people through its gates: {ms:.2f} ms/step; "
              f"deepest a body went into a mesh: {depth:.3f} m (medians of {args.rounds})")
        if args.castle_only:
            return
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
