"""Mesh obstacles by their surface: the baked signed-distance field against distances computed by hand."""

import math

import numpy as np
import pytest
import trimesh

import vrmlgen
from vrmlgen.scenario.load import from_dict, load_mesh
from vrmlgen.scenario.model import MeshObstacle
from vrmlgen.sim import detect, meshes
from vrmlgen.sim.obstacles import ObstacleSet
from vrmlgen.world.build import build_world


def _load(tmp_path, tm, name="m.obj"):
    """A trimesh mesh through the scenario's own loader (centred on its minimum bounding sphere)."""
    tm.export(tmp_path / name)
    return load_mesh(tmp_path / name, name)


def _turn(yaw, v):
    """`R(yaw)·v` about +Y, as VRML's rotation (0 1 0 yaw) turns its children: +X goes to -Z."""
    cos, sin = math.cos(yaw), math.sin(yaw)
    v = np.asarray(v, float)
    return np.stack([cos * v[..., 0] + sin * v[..., 2], v[..., 1], -sin * v[..., 0] + cos * v[..., 2]], axis=-1)


def _torus():
    """Major radius 2, minor 0.5; trimesh makes it in the x-y plane (its hole along +Z)."""
    return trimesh.creation.torus(2.0, 0.5, major_sections=64, minor_sections=32)


def test_box_mesh_matches_the_analytic_box(tmp_path):
    half = np.array([1.5, 0.5, 1.0])
    field = meshes.field_of(_load(tmp_path, trimesh.creation.box(2 * half)))
    assert field.values[0].size <= meshes.NODES
    center, yaw, scale = np.array([1.0, 2.0, -3.0]), 0.7, 2.0
    # by hand (local frame, then x2): a face 1 m out, an edge (1, 1) out, 0.2 m in under the top face
    local = np.array([[2.5, 0, 0], [2.5, 1.5, 0], [0, 0.3, 0]])
    d, n = meshes.mesh_distance(center + scale * _turn(yaw, local), center, field, scale, yaw)
    assert d == pytest.approx([2.0, 2 * math.sqrt(2), -0.4], abs=1e-6)
    assert n == pytest.approx(_turn(yaw, [[1, 0, 0], [1 / math.sqrt(2), 1 / math.sqrt(2), 0], [0, 1, 0]]), abs=1e-6)
    # many points, inside and out (to 4 half-widths away), against detect.box_distance
    local = np.random.default_rng(1).uniform(-4, 4, (20000, 3))
    world = center + scale * _turn(yaw, local)
    d, n = meshes.mesh_distance(world, center, field, scale, yaw)
    d_box, n_box = detect.box_distance(world, [center], [scale * half], [yaw])
    error = np.abs(d - d_box) / (scale * field.step)  # in cells
    dot = np.einsum("ni,ni->n", n, n_box)
    q = np.abs(local) - half
    inside = (q < 0).all(axis=1)
    # inside, 2 cells from the medial surface (the faces' bisectors and the mid-planes) the field is linear:
    # trilinear reads it exactly; on those ridges it rounds the crest off by at most a third of a cell
    top2 = np.sort(q, axis=1)[:, 1:]
    clear = inside & (top2[:, 1] - top2[:, 0] > 2 * field.step) & (np.abs(local[np.arange(len(q)), q.argmax(axis=1)]) > 2 * field.step)
    assert error[clear].max() < 1e-6 and dot[clear].min() > 1 - 1e-9
    assert error[inside].max() < 0.35
    # outside: within a fifth of a cell, the normal within 20 degrees (at the edges), mostly within 1
    assert error[~inside].max() < 0.2
    assert dot[~inside].min() > math.cos(math.radians(20)) and np.median(dot[~inside]) > math.cos(math.radians(1))


def test_torus_hole_is_free_space(tmp_path):
    flat = _torus().apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))  # hole along +Y
    assert flat.bounds[:, 1] == pytest.approx([-0.5, 0.5])
    field = meshes.field_of(_load(tmp_path, flat))
    center, yaw, scale = np.array([3.0, 1.0, -2.0]), math.radians(30), 2.0
    # local: the hole's centre (1.5 m from the inner rim), 1 m above it, 0.3 m in from the rim, the tube's core
    local = np.array([[0, 0, 0], [0, 1, 0], [1.2, 0, 0], [2, 0, 0]])
    d, n = meshes.mesh_distance(center + scale * _turn(yaw, local), center, field, scale, yaw)
    assert d[:3] == pytest.approx(scale * np.array([1.5, math.sqrt(5) - 0.5, 0.3]), abs=0.02 * scale)  # faceted: 64 x 32 sections
    # away from the tube into the hole, as the facet there (a 64th of a turn wide, the exact normal is either of two) faces
    assert n[2] @ _turn(yaw, [-1, 0, 0]) > math.cos(math.pi / 64) - 1e-6
    assert d[3] == pytest.approx(-0.5 * scale, abs=scale * field.step)  # the core is a crest of the field: within a cell


def test_wall_mesh_counts_by_its_surface_not_its_bounding_sphere(tmp_path):
    mesh = _load(tmp_path, trimesh.creation.box((20, 2, 0.2)))
    wall = MeshObstacle(name="Wall", file="m.obj", center=(0.0, 1.0, 0.0), loaded_mesh=mesh)
    obstacles = ObstacleSet([wall], 10.0)
    assert obstacles.bound == pytest.approx([math.sqrt(10**2 + 1 + 0.1**2)])  # the broad phase keeps the bounding sphere
    points = np.array([[0, 1, 1.0], [11, 1, 0], [5, 1, -0.05]])  # 1 m in front of its middle, 1 m past its end, inside
    d, n = obstacles.pair_surface(points, np.zeros(3, int), obstacles.start)
    assert d == pytest.approx([0.9, 1.0, -0.05], abs=1e-6)  # the bounding sphere said -9.15, -0.05 and -5.1
    assert n[0] == pytest.approx([0, 0, 1]) and n[1] == pytest.approx([1, 0, 0])
    assert obstacles.surface_of(0, points) == pytest.approx(d)
    rows, _, near, _ = obstacles.within(points, obstacles.start, 0.95)  # the broad phase keeps what the surface is near
    assert rows.tolist() == [0, 2] and near == pytest.approx([0.9, -0.05], abs=1e-6)


def test_open_mesh_has_unsigned_distances(tmp_path):
    quad = trimesh.Trimesh([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], [[0, 2, 1], [0, 3, 2]])
    field = meshes.field_of(_load(tmp_path, quad))
    d, n = meshes.mesh_distance([[0.3, 0.5, 0], [0.3, -0.5, 0], [2, 0, 0]], [0, 0, 0], field, 1.0, 0.0)
    assert field.values.shape[2] == 2 * meshes.MARGIN + 1  # flat: the grid is thin, these points lie outside it
    assert d == pytest.approx([0.5, 0.5, 1.0], abs=1e-4)
    # outside the grid the nearest node's surface point stands in for the point's, up to half a cell aside
    assert n == pytest.approx(np.array([[0, 1, 0], [0, -1, 0], [1, 0, 0]]), abs=field.step / 2 / 0.5)


def test_a_mesh_used_twice_bakes_once(tmp_path, monkeypatch):
    mesh = _load(tmp_path, trimesh.creation.box((1, 1, 1)))
    baked = []
    monkeypatch.setattr(meshes, "bake", lambda m, bake=meshes.bake: baked.append(m) or bake(m))
    obstacles = ObstacleSet([MeshObstacle(name=f"B{k}", file="m.obj", center=(3.0 * k, 0.5, 0.0), loaded_mesh=mesh) for k in range(2)], 10.0)
    assert baked == [mesh]
    d, _ = obstacles.pair_surface([[1.5, 0.5, 0]] * 2, np.array([0, 1]), obstacles.start)
    assert d == pytest.approx([1.0, 1.0], abs=1e-6)


def _nodes(node):
    yield node
    for value in node.fields.values():
        for child in (value if isinstance(value, list) else [value]):
            if hasattr(child, "fields"):
                yield from _nodes(child)


def test_the_drawn_mesh_is_the_physical_mesh(tmp_path):
    # an asymmetric L: an arm along +X and, past a 0.25 m gap, one along +Z; turned 90 degrees and scaled
    arm_x = trimesh.creation.box((4, 1, 1), trimesh.transformations.translation_matrix((1.5, 0, 0)))
    arm_z = trimesh.creation.box((1, 1, 2.5), trimesh.transformations.translation_matrix((0, 0, 2)))
    trimesh.util.concatenate([arm_x, arm_z]).export(tmp_path / "ell.obj")
    scenario = from_dict({
        "world": {"duration": 0.1, "time_step": 0.05},
        "agents": [{"name": "A", "start": [-9, 0.5, -9], "goal": [-8, 0.5, -9], "radius": 0.3}],
        "obstacles": [{"type": "mesh", "name": "Ell", "file": "ell.obj", "center": [2, 0.75, 1], "yaw": 90, "scale": 1.5}],
    }, source=tmp_path / "s.toml")
    world = build_world(scenario, vrmlgen.simulate(scenario))
    placed = next(n for root in world.nodes for n in _nodes(root) if n.DEF == "Ell")
    translation, rotation = placed.fields["translation"].data, placed.fields["rotation"].data
    scaled = placed.fields["children"][0]
    drawn = next(n for n in _nodes(scaled) if n.type == "Coordinate").fields["point"].data
    assert tuple(rotation[:3]) == (0.0, 1.0, 0.0)
    world_points = np.asarray(translation) + _turn(rotation[3], scaled.fields["scale"].data[0] * np.asarray(drawn))
    obstacles = ObstacleSet(scenario.obstacles, 10.0)
    step = 1.5 * meshes.field_of(scenario.obstacles[0].loaded_mesh).step
    assert np.abs(obstacles.surface_of(0, world_points)).max() < 0.5 * step  # every drawn corner on the physical surface (within half a cell)
    mirrored = np.asarray(translation) + _turn(-rotation[3], scaled.fields["scale"].data[0] * np.asarray(drawn))
    assert np.abs(obstacles.surface_of(0, mirrored)).max() > 1.0  # the other sense of yaw would put the arms elsewhere


def test_an_agent_walks_through_the_torus_hole(tmp_path):
    _torus().export(tmp_path / "torus.obj")  # standing: hole along +Z, turned by the yaw to +X, the agent's way
    scenario = from_dict({
        "world": {"duration": 14, "time_step": 0.05},
        "field": {"obstacle_repulsion": 1.0},
        "agents": [{"name": "A", "start": [-4, 2.5, 0], "goal": [4, 2.5, 0], "radius": 0.3}],
        "obstacles": [{"type": "mesh", "name": "Torus", "file": "torus.obj", "center": [0, 2.5, 0], "yaw": 90}],
    }, source=tmp_path / "s.toml")
    result = vrmlgen.simulate(scenario)
    metrics = result.metrics[0]
    assert metrics.reached
    assert np.abs(result.positions[:, 0, 2]).max() < 0.1  # straight through, along the hole's axis
    assert metrics.min_clearance["obstacles"]["Torus"] == pytest.approx(1.5 - 0.3, abs=0.05)  # the hole's 1.5 m less the radius


def test_an_agent_walks_along_a_wall_mesh_as_along_a_box(tmp_path):
    trimesh.creation.box((20, 2, 0.2)).export(tmp_path / "wall.obj")
    wall = {"name": "Wall", "center": [0, 1, 0], "yaw": 90}  # turned: its long side along z, its faces at x = ±0.1

    def walk(obstacle, sensor):
        scenario = from_dict({
            "world": {"duration": 20, "time_step": 0.05},
            "agents": [{"name": "A", "start": [1.1, 1, -8], "goal": [1.1, 1, 8], "radius": 0.3, "sensor_radius": sensor}],
            "obstacles": [{**wall, **obstacle}],
        }, source=tmp_path / "s.toml")
        return vrmlgen.simulate(scenario)

    mesh = {"type": "mesh", "file": "wall.obj"}
    out_of_range = walk(mesh, 0.9)  # 1 m from the face: the sensor never reaches it; inside the bounding sphere of 10 m
    assert out_of_range.metrics[0].reached
    assert out_of_range.positions[:, 0, 0] == pytest.approx(1.1)  # dead straight
    assert out_of_range.metrics[0].min_clearance["obstacles"]["Wall"] == pytest.approx(1.0 - 0.3, abs=1e-3)
    in_range, as_box = walk(mesh, 2.0), walk({"type": "box", "size": [20, 2, 0.2]}, 2.0)
    assert as_box.positions[:, 0, 0] == pytest.approx(1.1)  # a wall the way runs along steers none: straight on
    assert in_range.positions == pytest.approx(as_box.positions, abs=0.01)  # exactly as by the same box
