"""Mesh obstacles by their surface: exact distances against distances computed by hand, by the analytic
box and by libigl."""

import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import vrmlgen
from vrmlgen.scenario.load import from_dict, load_mesh
from vrmlgen.scenario.model import Mesh, MeshObstacle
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
    surface = meshes.surface_of(_load(tmp_path, trimesh.creation.box(2 * half)))
    center, yaw, scale = np.array([1.0, 2.0, -3.0]), 0.7, 2.0
    # by hand (local frame, then x2): a face 1 m out, an edge (1, 1) out, 0.2 m in under the top face
    local = np.array([[2.5, 0, 0], [2.5, 1.5, 0], [0, 0.3, 0]])
    d, n = meshes.mesh_distance(center + scale * _turn(yaw, local), center, surface, scale, yaw)
    assert d == pytest.approx([2.0, 2 * math.sqrt(2), -0.4], abs=1e-12)
    assert n == pytest.approx(_turn(yaw, [[1, 0, 0], [1 / math.sqrt(2), 1 / math.sqrt(2), 0], [0, 1, 0]]), abs=1e-12)
    # many points, inside and out (to 4 half-widths away), against detect.box_distance: exact
    local = np.random.default_rng(1).uniform(-4, 4, (20000, 3))
    world = center + scale * _turn(yaw, local)
    d, n = meshes.mesh_distance(world, center, surface, scale, yaw)
    d_box, n_box = detect.box_distance(world, [center], [scale * half], [yaw])
    assert np.abs(d - d_box).max() < 1e-12
    q = np.sort(np.abs(local) - half, axis=1)
    untied = q[:, 2] - q[:, 1] > 1e-9  # inside, the nearest face is one face (off the medial surface)
    assert np.einsum("ni,ni->n", n, n_box)[untied].min() > 1 - 1e-12


@pytest.mark.parametrize("solid", [True, False])
def test_distances_match_libigl_over_a_torus_and_a_triangle_soup(tmp_path, solid):
    """An independent implementation: libigl's signed distance (pseudonormal) on the same triangles."""
    import igl

    rng = np.random.default_rng(2)
    if solid:
        tm = _torus()
    else:  # open, non-manifold, crossing itself: unsigned
        tm = trimesh.Trimesh(rng.uniform(-1, 1, (200, 3)), rng.permuted(np.tile(np.arange(200), (3, 2)), axis=1).T[:300], process=False)
        tm.update_faces(tm.nondegenerate_faces())
    mesh = _load(tmp_path, tm)
    surface = meshes.surface_of(mesh)
    assert surface.solid is solid
    points = rng.uniform(-3, 3, (5000, 3)) * np.ptp(mesh.vertices, axis=0) / 4
    d, n = surface.distance(points)
    sign = igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL if solid else igl.SIGNED_DISTANCE_TYPE_UNSIGNED
    expected, _, closest = igl.signed_distance(points, mesh.vertices, mesh.faces, sign_type=sign)[:3]
    assert np.abs(d - expected).max() < 1e-12
    assert np.abs(points - d[:, None] * n - closest).max() < 1e-9  # the normal leads from the nearest surface point
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-12


def test_closed_bodies_wound_either_way_in_one_mesh_are_solid_outward():
    near, far = trimesh.creation.box((2, 2, 2)), trimesh.creation.box((2, 2, 2)).apply_translation((10, 0, 0))
    far.invert()  # its triangles face inwards, as some exporters write a body
    both = trimesh.util.concatenate([near, far])
    surface = meshes.surface_of(Mesh(vertices=both.vertices, faces=both.faces, radius=6.0))
    d, n = surface.distance([[2, 0, 0], [10.5, 0, 0], [12, 0, 0], [5, 0, 0]])
    assert surface.solid and d == pytest.approx([1, -0.5, 1, 4], abs=1e-12)
    assert n == pytest.approx(np.array([[1, 0, 0], [1, 0, 0], [1, 0, 0], [1, 0, 0]]), abs=1e-12)


def test_torus_hole_is_free_space(tmp_path):
    flat = _torus().apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))  # hole along +Y
    assert flat.bounds[:, 1] == pytest.approx([-0.5, 0.5])
    surface = meshes.surface_of(_load(tmp_path, flat))
    center, yaw, scale = np.array([3.0, 1.0, -2.0]), math.radians(30), 2.0
    # local: the hole's centre, 1 m above it, 0.3 m in from the rim, the tube's core (faceted: 64 x 32 sections)
    local = np.array([[0, 0, 0], [0, 1, 0], [1.2, 0, 0], [2, 0, 0]])
    d, n = meshes.mesh_distance(center + scale * _turn(yaw, local), center, surface, scale, yaw)
    assert d == pytest.approx(scale * np.array([1.5, math.sqrt(5) - 0.5, 0.3, -0.5]), abs=0.004 * scale)
    # away from the tube into the hole, as the facet there (a 64th of a turn wide, the exact normal is either of two) faces
    assert n[2] @ _turn(yaw, [-1, 0, 0]) > math.cos(math.pi / 64) - 1e-6


def _one_shape_world(path, tm) -> None:
    """A VRML97 world of one IndexedFaceSet: the mesh's triangles."""
    points = " ".join(f"{x:.17g} {y:.17g} {z:.17g}," for x, y, z in tm.vertices)
    faces = " ".join(f"{a} {b} {c} -1" for a, b, c in tm.faces)
    path.write_text(f"#VRML V2.0 utf8\nShape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ {points} ] }} coordIndex [ {faces} ] }} }}\n")


def _wall_and_far_block(length, thickness, yaw, far, bearing):
    """A wall 2 m high standing on y = 0 at the origin, turned by `yaw`, and a 2 m block `far` metres
    away along `bearing`: one mesh."""
    wall = trimesh.creation.box((length, 2, thickness)).apply_transform(trimesh.transformations.rotation_matrix(yaw, [0, 1, 0]))
    block = trimesh.creation.box((2, 2, 2)).apply_translation((far * math.cos(bearing), 0, far * math.sin(bearing)))
    return trimesh.util.concatenate([wall, block]).apply_translation((0, 1, 0))


def test_a_thin_wall_beside_a_far_block_in_one_mesh_is_walked_round(tmp_path):
    """The issue's reduction: one IndexedFaceSet of a 0.2 m wall and a block 100 m away; a grid
    fitted to the whole mesh (100 000 nodes: 0.83 m cells) let the agent through the wall."""
    shapely = pytest.importorskip("shapely")
    _one_shape_world(tmp_path / "walls.wrl", _wall_and_far_block(6, 0.2, 0, 70 * math.sqrt(2), math.pi / 4))
    result = vrmlgen.simulate(from_dict({
        "world": {"duration": 20, "environment": "walls.wrl"},
        "agents": [{"name": "A", "start": [0.5, 0, -4], "goal": [0.5, 0, 4], "radius": 0.3}],
    }, source=tmp_path / "s.toml"))
    (metrics,) = result.metrics
    assert metrics.reached
    xz = result.positions[:, 0][:, [0, 2]]
    gap = shapely.distance(shapely.box(-3, -0.1, 3, 0.1), shapely.points(xz)) - 0.3  # the body is at the wall's height
    assert gap.min() > 0.5, "round the wall's end, well clear"
    assert metrics.min_clearance["obstacles"]["IndexedFaceSet"] == pytest.approx(gap.min(), abs=1e-6)


@settings(max_examples=4, deadline=None, derandomize=True)
@given(length=st.floats(3, 6), thickness=st.floats(0.05, 0.15), yaw=st.floats(-1.0, 1.0), far=st.floats(150, 250),
       bearing=st.floats(0.5, 1.1), x=st.floats(-1, 1), radius=st.floats(0.2, 0.3))
def test_no_body_is_ever_more_than_a_centimetre_inside_a_mesh(tmp_path_factory, length, thickness, yaw, far, bearing, x, radius):
    """A thin wall of a mesh as large as it gets, across the agent's way; the oracle is libigl's exact
    signed distance from every recorded centre to the same triangles."""
    import igl

    folder = tmp_path_factory.mktemp("wall")
    tm = _wall_and_far_block(length, thickness, yaw, far, bearing)
    _one_shape_world(folder / "walls.wrl", tm)
    result = vrmlgen.simulate(from_dict({
        "world": {"duration": 6, "environment": "walls.wrl"},
        "agents": [{"name": "A", "start": [x, 0, -3], "goal": [-x, 0, 3], "radius": radius}],
    }, source=folder / "s.toml"))
    d = igl.signed_distance(result.positions[:, 0], np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64),
                            sign_type=igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)[0]
    assert d.min() > radius - 0.01


def test_wall_mesh_counts_by_its_surface_not_its_bounding_sphere(tmp_path):
    mesh = _load(tmp_path, trimesh.creation.box((20, 2, 0.2)))
    wall = MeshObstacle(name="Wall", file="m.obj", center=(0.0, 1.0, 0.0), loaded_mesh=mesh)
    obstacles = ObstacleSet([wall], 10.0)
    assert obstacles.bound == pytest.approx([math.sqrt(10**2 + 1 + 0.1**2)])  # the broad phase keeps the bounding sphere
    points = np.array([[0, 1, 1.0], [11, 1, 0], [5, 1, -0.05]])  # 1 m in front of its middle, 1 m past its end, inside
    d, n = obstacles.pair_surface(points, np.zeros(3, int), obstacles.start)
    assert d == pytest.approx([0.9, 1.0, -0.05], abs=1e-12)  # the bounding sphere said -9.15, -0.05 and -5.1
    assert n[0] == pytest.approx([0, 0, 1]) and n[1] == pytest.approx([1, 0, 0])
    assert obstacles.surface_of(0, points) == pytest.approx(d)
    rows, _, near, _ = obstacles.within(points, obstacles.start, 0.95)  # the broad phase keeps what the surface is near
    assert rows.tolist() == [0, 2] and near == pytest.approx([0.9, -0.05], abs=1e-12)


def test_open_mesh_has_unsigned_distances(tmp_path):
    quad = trimesh.Trimesh([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], [[0, 2, 1], [0, 3, 2]])
    surface = meshes.surface_of(_load(tmp_path, quad))
    assert not surface.solid
    d, n = meshes.mesh_distance([[0.3, 0.5, 0], [0.3, -0.5, 0], [2, 0, 0], [1.5, 0, 2]], [0, 0, 0], surface, 1.0, 0.0)
    assert d == pytest.approx([0.5, 0.5, 1.0, math.hypot(0.5, 1)], abs=1e-12)
    assert n == pytest.approx(np.array([[0, 1, 0], [0, -1, 0], [1, 0, 0], [0.5 / math.hypot(0.5, 1), 0, 1 / math.hypot(0.5, 1)]]), abs=1e-12)


def test_a_mesh_of_lines_only_is_never_near(tmp_path):
    flat = Mesh(vertices=np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), faces=np.array([[0, 1, 2]]), radius=1.0)
    d, _ = meshes.surface_of(flat).distance([[1.0, 0, 0]])
    assert d.tolist() == [math.inf]


def test_a_mesh_used_twice_is_prepared_once(tmp_path, monkeypatch):
    mesh = _load(tmp_path, trimesh.creation.box((1, 1, 1)))
    prepared = []
    monkeypatch.setattr(meshes, "prepare", lambda m, prepare=meshes.prepare: prepared.append(m) or prepare(m))
    obstacles = ObstacleSet([MeshObstacle(name=f"B{k}", file="m.obj", center=(3.0 * k, 0.5, 0.0), loaded_mesh=mesh) for k in range(2)], 10.0)
    assert prepared == [mesh]
    d, _ = obstacles.pair_surface([[1.5, 0.5, 0]] * 2, np.array([0, 1]), obstacles.start)
    assert d == pytest.approx([1.0, 1.0], abs=1e-12)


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
    assert np.abs(obstacles.surface_of(0, world_points)).max() < 1e-9  # every drawn corner on the physical surface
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
