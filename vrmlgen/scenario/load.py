"""Read a scenario file (TOML, JSON or YAML), validate it and load its meshes."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import stat
import tomllib
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from . import exits, footprints, groups, schema, sources, stages
from .checks import agent_where, check
from .model import Agent, Mesh, MeshObstacle, PlaneObstacle, Scenario, WallObstacle

PARSERS = {".toml": "TOML", ".json": "JSON", ".yaml": "YAML", ".yml": "YAML"}
MAX_FILE_BYTES = 64 * 2**20  # a scenario file of 64 MiB holds some 500 000 agents


def load_scenario(path) -> Scenario:
    """Load and validate a scenario; any fault raises ScenarioError naming file and field."""
    path = Path(path)
    try:
        return from_dict(read_data(path), source=path)
    except ScenarioError as error:
        if error.file:
            raise
        raise ScenarioError(error.reason, file=str(path), field=error.field) from None


def read_data(path: Path) -> dict:
    """The file's contents as plain data."""
    kind = PARSERS.get(path.suffix.lower())
    if kind is None:
        raise ScenarioError(f"expected a scenario file ending in {', '.join(PARSERS)}", file=str(path))
    text = _read_text(path)
    try:
        if kind == "TOML":
            data = tomllib.loads(text)
        elif kind == "JSON":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except RecursionError:
        raise ScenarioError(f"not valid {kind}: nested too deeply", file=str(path)) from None
    except Exception as error:  # each parser has its own error class; all mean "not valid <kind>"
        raise ScenarioError(f"not valid {kind}: {_parse_error(error)}", file=str(path)) from None
    if not isinstance(data, dict):
        raise ScenarioError(f"expected a {kind} table at the top level", file=str(path))
    return data


def _read_text(path: Path) -> str:
    """The text of a regular file of at most MAX_FILE_BYTES (never a device, pipe or folder)."""
    try:
        with open(path, "rb", opener=lambda name, flags: os.open(name, flags | os.O_NONBLOCK)) as file:
            if not stat.S_ISREG(os.fstat(file.fileno()).st_mode):
                raise ScenarioError("cannot read: not a regular file", file=str(path))
            data = file.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise ScenarioError(f"cannot read: {error.strerror}", file=str(path)) from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError(f"cannot read: larger than {MAX_FILE_BYTES // 2**20} MiB", file=str(path))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioError(f"cannot read: not UTF-8 text (byte {error.start})", file=str(path)) from None


def _parse_error(error: Exception) -> str:
    """A parser's error in one line: YAML's problem and where, not its quoted excerpt."""
    mark = getattr(error, "problem_mark", None)
    if mark is not None:
        return f"{error.problem} (line {mark.line + 1}, column {mark.column + 1})"
    return str(error)


def from_dict(data: dict, source: Path | None = None) -> Scenario:
    """Validate plain data into a Scenario (meshes resolved relative to `source`)."""
    scenario = schema.build(Scenario, data)
    base = source.parent if source else Path.cwd()
    world = scenario.world
    if not world.name:
        world = dataclasses.replace(world, name=source.stem if source else "scenario")
    obstacles = tuple(_finish_obstacle(o, k, base) for k, o in enumerate(scenario.obstacles))
    scenario = footprints.resolve(dataclasses.replace(scenario, world=world, obstacles=obstacles), base)  # areas given by the environment's nodes
    groups.apart(scenario)
    scenario = exits.resolve(scenario)  # who leaves by an exit heads for its point
    scenario = stages.resolve(scenario)
    meshes: dict[Path, Mesh] = {}  # a group's mesh read once for all its people
    agents = tuple(_load_agent_mesh(a, k, base, meshes) for k, a in enumerate(_people(scenario)))
    loaded = None
    if world.environment:
        loaded, agents = _environment(world, base, agents, {o.name for o in obstacles})
        shapes = tuple(o for o in loaded.obstacles if o is not None)
        obstacles += shapes
        if (scenario.groups or scenario.sources) and shapes:  # placed again, clear of the environment's shapes too
            agents = _regrouped(dataclasses.replace(scenario, agents=agents[: len(scenario.agents)], obstacles=obstacles), loaded, base, meshes)
    scenario = dataclasses.replace(scenario, world=world, agents=agents, obstacles=obstacles, source=source, loaded_environment=loaded)
    check(scenario)
    if scenario.stages or scenario.groups or scenario.sources:
        stages.check_ways(scenario)
    return scenario


def _environment(world, base: Path, agents, names: set[str]):
    """`world.environment` loaded and placed, and the agents standing on its ground."""
    from .. import environment

    path = base / world.environment
    if not path.is_file():
        raise ScenarioError(f"environment file not found: {path}", field="world.environment")
    try:
        return environment.load(path, world.environment_placement, agents, names, world.motion)
    except ScenarioError as error:  # about the environment's file (or one it inlines): named so
        raise ScenarioError(error.reason, file=error.file or str(path), field=error.field) from None


def _people(scenario: Scenario) -> tuple[Agent, ...]:
    """The listed agents, then the groups' people, then the sources'."""
    return exits.shared_out(scenario, groups.expand(scenario) + sources.expand(scenario))


def _regrouped(scenario: Scenario, loaded, base: Path, meshes: dict) -> tuple[Agent, ...]:
    """The listed agents and the groups' and sources' people placed among every obstacle, standing on the environment's ground."""
    from ..environment.ground import on_ground

    listed = len(scenario.agents)
    people = tuple(_load_agent_mesh(a, 0, base, meshes) for a in _people(scenario)[listed:])
    return scenario.agents + on_ground(people, loaded.pieces, scenario.world.motion)


def _load_agent_mesh(agent: Agent, k: int, base: Path, meshes: dict) -> Agent:
    where = agent_where(agent, k)
    if agent.shape == "mesh":
        if not agent.mesh:
            raise ScenarioError("expected a mesh file for shape 'mesh'", field=f"{where}.mesh")
        path = base / agent.mesh
        if path not in meshes:
            meshes[path] = load_mesh(path, f"{where}.mesh")
        return dataclasses.replace(agent, loaded_mesh=meshes[path])
    if agent.mesh:
        raise ScenarioError(f"a mesh file needs shape 'mesh', not '{agent.shape}'", field=f"{where}.mesh")
    if agent.shape == "cylinder" and agent.height is not None and agent.height >= 2 * agent.radius:
        raise ScenarioError(f"expected a height below 2·radius = {2 * agent.radius:g} m (the cylinder lies inside the collision sphere)", field=f"{where}.height")
    return agent


def _finish_obstacle(obstacle, k: int, base: Path):
    where = f"obstacles[{k}]"
    if obstacle.motion is not None and not obstacle.motion.waypoints:
        raise ScenarioError("expected at least one waypoint", field=f"{where}.motion.waypoints")
    if isinstance(obstacle, MeshObstacle):
        return dataclasses.replace(obstacle, loaded_mesh=load_mesh(base / obstacle.file, f"{where}.file"))
    if isinstance(obstacle, PlaneObstacle):
        length = math.sqrt(sum(c * c for c in obstacle.normal))
        if length < 1e-12:
            raise ScenarioError("expected a non-zero normal vector", field=f"{where}.normal")
        return dataclasses.replace(obstacle, normal=tuple(c / length for c in obstacle.normal))
    if isinstance(obstacle, WallObstacle) and math.dist(obstacle.start[::2], obstacle.end[::2]) < 1e-9:
        raise ScenarioError("expected an end apart from the start on the ground", field=f"{where}.end")
    return obstacle


def load_mesh(path: Path, where: str) -> Mesh:
    """A mesh file as triangles centred on their minimum bounding sphere."""
    import trimesh

    if not path.is_file():
        raise ScenarioError(f"mesh file not found: {path}", field=where)
    try:
        mesh = trimesh.load(path, force="mesh")
        vertices, faces = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    except Exception as error:  # trimesh raises many kinds for unreadable files
        raise ScenarioError(f"unreadable mesh {path}: {error}", field=where) from None
    if len(faces) == 0:
        raise ScenarioError(f"mesh {path} has no triangles", field=where)
    center, radius = trimesh.nsphere.minimum_nsphere(vertices)
    return Mesh(vertices=vertices - center, faces=faces, radius=float(radius))
