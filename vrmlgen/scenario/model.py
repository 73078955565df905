"""The scenario model: frozen dataclasses whose field metadata is also the file schema.

Every field carries its documentation, unit and range; `schema.py` validates files against these
classes and renders the reference in `docs/scenario.md`. Units are metres, seconds and radians
inside; angles are written in degrees in files (`unit="deg"`) and converted on load.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, Literal, NewType

import numpy as np

Vec3 = tuple[float, float, float]
Color = NewType("Color", tuple[float, float, float])  # [r, g, b] in 0..1, or "#rrggbb" in files

_MISSING = dataclasses.MISSING

NUMBER_LIMIT = 1e6  # no number of a file may be larger in magnitude (1000 km, 11.6 days, 1e6 m/s ...)
MIN_LENGTH = 1e-3  # the smallest size, radius or distance: every file writes lengths to 0.1 mm
MIN_TIME_STEP = 1e-3
TIME_GAP = 0.75


def spec(default=_MISSING, *, doc: str, unit: str = "", gt=None, ge=None, le=None):
    """A schema field: default (absent = required), one-line doc, unit and numeric bounds."""
    meta = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "le": le}
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True, kw_only=True)
class Placement:
    translation: Vec3 = spec((0.0, 0.0, 0.0), doc="Where the environment's origin goes.", unit="m")
    up: Literal["y", "z", "x", "-y", "-z", "-x"] | None = spec(
        None, doc="The environment's own up axis, turned onto +Y by the smallest turn before the yaw: `\"z\"` for a Z-up world (Blender's exports: its +Z up, -Y towards the viewer). Default +Y, with a warning when the world looks like it lies on its side (`\"y\"` says it does not).")
    yaw: float = spec(0.0, doc="Rotation of the environment about +Y (after `up`).", unit="deg")
    scale: float = spec(1.0, doc="Uniform scale of the environment (e.g. 0.01 for a world modelled in centimetres).", gt=0)


@dataclass(frozen=True, kw_only=True)
class World:
    name: str = spec("", doc="Scenario name; names the output files. Default: the file's stem.")
    duration: float = spec(60.0, doc="Simulated time.", unit="s", gt=0)
    time_step: float = spec(0.05, doc="Integration step; frames are recorded every step.", unit="s", ge=MIN_TIME_STEP)
    seed: int = spec(0, doc="Seed of the random generator used by `field.jitter`.", ge=0)
    ground: tuple[float, float] = spec((60.0, 40.0), doc="Size of the drawn ground plane (x, z), centred on the origin.", unit="m", ge=MIN_LENGTH)
    ground_level: float = spec(0.0, doc="Height y of the drawn ground plane.", unit="m")
    ground_color: Color = spec((0.45, 0.6, 0.4), doc="Colour of the ground plane.")
    bounds: tuple[float, float, float, float] | None = spec(
        None, doc="Hard limits `[xmin, xmax, zmin, zmax]` for agent centres; none when absent.", unit="m")
    motion: Literal["ground", "free"] = spec("ground", doc="Default motion of the agents: `ground` keeps each at its start height (it walks the x-z plane), `free` lets it fly in 3D.")
    environment: str | None = spec(None, doc="An existing world the agents move through: a VRML97 (.wrl), X3D (.x3d, .x3dv), glTF (.glb, .gltf), OBJ, STL or PLY file (gzipped too), relative to the scenario. Its shapes are obstacles, named after their DEF names, except those wholly below or above the agents' bodies (ground, roofs; of a mesh, its triangles alike: a room's floor and ceiling).")
    environment_placement: Placement = spec(Placement(), doc="Where the environment goes in the scenario's coordinates.")


@dataclass(frozen=True, kw_only=True)
class Field:
    obstacle_repulsion: float = spec(10.0, doc="Default repulsive value k of obstacles (eq. 6: `k·(D-d)/D`).", unit="m/s", ge=0)
    agent_repulsion: float = spec(1.0, doc="Default repulsive value k of agents felt by other agents.", unit="m/s", ge=0)
    agents_repel: bool = spec(True, doc="Whether agents repel each other.")
    time_gap: float = spec(TIME_GAP, doc="Time gap T of the headway: an agent closes the gap to the person in its way ahead no faster than `gap / T` (the collision-free speed model's time gap; smaller: denser, faster crowds).", unit="s", ge=MIN_TIME_STEP)
    tangential: float = spec(1.0, doc="Share of each repulsion added sideways when the object lies ahead (another agent: to the right; an obstacle: round its nearer side); breaks head-on and local-minimum dead-locks.", ge=0)
    slowdown_distance: float = spec(1.0, doc="Distance to the goal below which the attraction speed falls linearly.", unit="m", ge=MIN_LENGTH)
    arrival_tolerance: float = spec(0.05, doc="An agent within this distance of its goal stops there (and has arrived).", unit="m", ge=MIN_LENGTH)
    navigation: bool = spec(True, doc="Route the attraction of ground agents whose straight way is blocked by static obstacles along the shortest way round them (a navigation field).")
    contact_tolerance: float = spec(1e-3, doc="SSD/SPD touching band: `|d - (r1+r2)|` within it counts as touching.", unit="m", gt=0)
    jitter: float = spec(0.0, doc="Standard deviation of seeded random velocity noise.", unit="m/s", ge=0)


@dataclass(frozen=True, kw_only=True)
class Response:
    spd_color: Color = spec((1.0, 1.0, 0.0), doc="Agent colour while its sensor detects a plane-like object (box, wall, plane): SPD. A world shows another (an Okabe-Ito colour) where this one is too like a colour of the scene.")
    ssd_color: Color = spec((0.8, 0.5, 1.0), doc="Agent colour while its sensor detects a sphere-like obstacle (sphere, cylinder, mesh): SSD. The default purple is lighter than the default agent blue, so that colour-blind viewers tell them apart.")
    agent_color: Color = spec((0.9, 0.62, 0.0), doc="Agent colour while its sensor detects another agent (SSD between two agents), so that the pairs that see each other stand out from detections of obstacles. SPD's colour comes first, then this one, then SSD's.")
    agents: bool = spec(True, doc="Whether an agent shows `agent_color` while it detects another agent; `false` leaves the people of a crowd, who always see each other, in their own colours (their detections of obstacles still show).")
    mode: Literal["baked", "live"] = spec("baked", doc="Colour response precomputed (every viewer) or computed by a live Script node (viewers that run scripts).")


@dataclass(frozen=True, kw_only=True)
class Motion:
    waypoints: tuple[Vec3, ...] = spec(doc="Points the obstacle's centre visits after its `center`.", unit="m")
    speed: float = spec(1.0, doc="Speed along the path.", unit="m/s", gt=0)
    mode: Literal["once", "loop", "pingpong"] = spec("loop", doc="`once` stops at the last point, `loop` returns to the start and repeats, `pingpong` goes back and forth.")
    start_time: float = spec(0.0, doc="Time at which the motion begins.", unit="s", ge=0)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh centred on a bounding sphere of radius `radius` before scaling (a mesh file's
    least one; an environment's shape's round its bounding box)."""

    vertices: np.ndarray
    faces: np.ndarray
    radius: float


@dataclass(frozen=True, kw_only=True)
class Agent:
    name: str = spec(doc="Unique name; becomes the DEF name in exported worlds.")
    start: Vec3 = spec(doc="Start position of the centre.", unit="m")
    goal: Vec3 | None = spec(None, doc="Goal position of the centre; give it or `exit`.", unit="m")
    exit: str | tuple[str, ...] | None = spec(None, doc="Name of the `[[exits]]` entry the agent leaves by, instead of a `goal`: it walks to the exit's point (`goal` is set to it) and leaves the simulation once its body reaches the exit; or a list of names: it leaves by the one of them it expects to be out soonest by (route, speed and the queue there), decided again every second.")
    exit_choice: Literal["quickest", "nearest"] = spec("quickest", doc="With a list of exits, which one to head for: `quickest`, the one it expects to be out soonest by (its route over its speed plus the people ahead of it there over the exit's capacity); `nearest`, the one of the shortest route round the walls, whatever the queue.")
    journey: tuple[str, ...] = spec((), doc="Names of `[[stages]]` entries the agent goes through in turn (waypoints it passes, areas it waits in) before it heads for its `goal` or `exit`.")
    goal_radius: float | None = spec(None, doc="Radius of the goal region: inside it the agent has arrived, and walks on towards the goal until it stops there or is held back; default `field.arrival_tolerance` (not with an `exit`).", unit="m", ge=MIN_LENGTH)
    motion: Literal["ground", "free"] | None = spec(None, doc="`ground` or `free`; default `world.motion`.")
    shape: Literal["sphere", "cylinder", "mesh"] = spec("sphere", doc="Drawn shape; collisions always use the bounding sphere of `radius`.")
    radius: float = spec(0.5, doc="Radius of the body's bounding sphere (SSD/SPD radius r).", unit="m", ge=MIN_LENGTH)
    height: float | None = spec(None, doc="Cylinder height (shape `cylinder`, below `2·radius`); default `radius·√2`.", unit="m", ge=MIN_LENGTH)
    mesh: str | None = spec(None, doc="Mesh file (OBJ/STL/PLY/GLB) for shape `mesh`, relative to the scenario; scaled so its minimum bounding sphere has `radius`.")
    sensor_radius: float = spec(2.0, doc="Radius of the sensor sphere: the range D of eq. 6, measured from the centre; at least `radius`.", unit="m", ge=MIN_LENGTH)
    max_speed: float = spec(1.0, doc="Maximum speed; the attraction to the goal has this speed.", unit="m/s", gt=0)
    color: Color = spec((0.2, 0.4, 1.0), doc="Colour when nothing is detected.")
    start_time: float = spec(0.0, doc="Time at which the agent sets off.", unit="s", ge=0)
    repulsion: float | None = spec(None, doc="Repulsive value k other agents feel from this one; default `field.agent_repulsion`.", unit="m/s", ge=0)
    repulsive: bool = spec(True, doc="Whether other agents are repelled by this one.")
    loaded_mesh: Mesh | None = dataclasses.field(default=None, compare=False, repr=False)
    group: int | None = dataclasses.field(default=None, compare=False, repr=False)  # index of the `[[groups]]` entry it is a person of
    source: int | None = dataclasses.field(default=None, compare=False, repr=False)  # index of the `[[sources]]` entry that releases it (at its start_time, once its start is free)


@dataclass(frozen=True)
class Spread:
    """A distribution a group draws one value per person from: fixed (`low == high`), uniform on
    `[low, high]`, or normal (`mean`, `sd`) truncated to `[low, high]`."""

    low: float
    high: float
    mean: float | None = None
    sd: float | None = None


@dataclass(frozen=True, kw_only=True)
class Area:
    """A region of the ground (x, z): one rectangle, circle or polygon, or a node of the environment."""

    rectangle: tuple[float, float, float, float] | None = spec(None, doc="A rectangle `[xmin, xmax, zmin, zmax]` (as `world.bounds`).", unit="m")
    center: tuple[float, float] | None = spec(None, doc="Centre `[x, z]` of a circle (with `radius`).", unit="m")
    radius: float | None = spec(None, doc="Radius of the circle.", unit="m", ge=MIN_LENGTH)
    polygon: tuple[tuple[float, float], ...] | None = spec(None, doc="Corners `[[x, z], ...]` of a polygon (at least three, its sides not crossing).", unit="m")
    node: str | None = spec(None, doc="The DEF name of a node of `world.environment` (a Shape, or a Transform or Group: all the geometry below it; of a glTF file, a node's name): the convex hull of its geometry seen from above, once the environment is placed (a platform's top, a painted floor, a turned box's rectangle).")


@dataclass(frozen=True, kw_only=True)
class Stage:
    """A stage of a journey: a waypoint people pass, or an area they wait in until they are released."""

    name: str = spec(doc="Unique name, which agents, groups and sources give in their `journey`.")
    point: tuple[float, float] | None = spec(None, doc="A waypoint `[x, z]`: who comes within `distance` of it has passed it and walks on to the next stage; give it or `area`.", unit="m")
    distance: float | None = spec(None, doc="How near a waypoint's `point` one passes (the body's centre); default 0.5 m (waypoints only).", unit="m", ge=MIN_LENGTH)
    area: Area | None = spec(None, doc="A waiting area (a table with `rectangle`, `center` and `radius`, `polygon`, or `node`): who steps into it stands at a free spot in it until released by `until`, `wait` or `every`; with none of them, reaching the area passes it.")
    until: float | None = spec(None, doc="Who waits in the area is released at this time (or at once, coming later).", unit="s", ge=0)
    wait: float | None = spec(None, doc="Each person is released this long after stepping into the area.", unit="s", ge=0)
    every: float | None = spec(None, doc="Released in batches: `batch` people every `every` seconds (a ticket gate, a lift), those who stepped in first going first.", unit="s", gt=0)
    batch: int | None = spec(None, doc="How many are released at each `every`; default 1.", ge=1)
    first: float | None = spec(None, doc="Time of the first batch; default `every`.", unit="s", ge=0)


@dataclass(frozen=True, kw_only=True)
class Exit:
    """A place on the ground people leave the world by: a door line or an area."""

    name: str = spec(doc="Unique name, which agents and groups give as their `exit`.")
    segment: tuple[tuple[float, float], tuple[float, float]] | None = spec(None, doc="A line `[[x1, z1], [x2, z2]]` (a door): a body that reaches it (its centre within its radius of the line, from either side) has left.", unit="m")
    area: Area | None = spec(None, doc="Or an area (a table with `rectangle`, `center` and `radius`, `polygon`, or `node`): a body that reaches it (its centre within its radius of the area, or inside it) has left.")
    capacity: float | None = spec(None, doc="How many people pass it per second, for those who choose among exits; default 1.3 persons/s per metre of the segment's length (of an area: of the shorter side of the smallest rectangle round it).", unit="1/s", gt=0)


SPEED = Spread(0.5, 2.0, 1.34, 0.26)  # Weidmann's free walking speeds
RADIUS = Spread(0.2, 0.25)
DRAWN = ("radius", "max_speed")  # the agent fields a group draws per person


def _with_agent_fields(cls):
    """Give a group (or a source) every file field of Agent but its name, its start, the drawn ones
    and those it defines itself, with the agent's type, default and documentation: the defaults of
    its people."""
    own = set(cls.__annotations__)
    for f in dataclasses.fields(Agent):
        if "doc" in f.metadata and f.name not in ("name", "start", *DRAWN) and f.name not in own:
            cls.__annotations__[f.name] = Agent.__annotations__[f.name]
            setattr(cls, f.name, dataclasses.field(default=f.default, metadata=f.metadata))
    return dataclass(frozen=True, kw_only=True)(cls)


@_with_agent_fields
class Group:
    """A crowd placed in an area; it expands to agents named `<name>-0001`, `<name>-0002`, ..."""

    name: str = spec(doc="Unique name; its people are named after it, `<name>-0001` on (as many digits as the count has, at least four).")
    area: Area = spec(doc="Where the people start: a table with `rectangle`, `center` and `radius`, `polygon`, or `node`.")
    count: int | None = spec(None, doc="Number of people; give it or `density`.", ge=1)
    density: float | None = spec(None, doc="People per square metre of the area (`count` = density x area, rounded).", unit="1/m²", gt=0)
    y: float = spec(0.0, doc="Height of the people's centres (the y of their starts).", unit="m")
    seed: int = spec(0, doc="Seed of the draws of the people's places, radii and speeds.", ge=0)
    radius: Spread = spec(RADIUS, doc="Radius of each person's body, drawn: a number, a range `[low, high]` (uniform) or `{mean, sd, min, max}` (normal, truncated to min..max; these default to mean -/+ 3 sd).", unit="m", ge=MIN_LENGTH)
    max_speed: Spread = spec(SPEED, doc="Maximum (walking) speed of each person, drawn as `radius` is; default Weidmann's 1.34 +/- 0.26 m/s within 0.5..2.", unit="m/s", gt=0)
    exit_shares: tuple[float, ...] | None = spec(None, doc="With a list of exits: instead of each choosing, the people are shared out among them in these proportions (`[3, 1]`: three in four by the first), in turn by their numbers.", gt=0)


@_with_agent_fields
class Source:
    """People released into an area over time, named `<name>-0001`, `<name>-0002`, ... in the order they are released."""

    name: str = spec(doc="Unique name; its people are named after it, `<name>-0001` on (as many digits as the count has, at least four).")
    area: Area = spec(doc="Where the people enter: a table with `rectangle`, `center` and `radius`, `polygon`, or `node`.")
    rate: float | None = spec(None, doc="People released per second, from `start_time` on (with `count` or `end_time`); or give `schedule`.", unit="1/s", gt=0)
    start_time: float = spec(0.0, doc="Time of the first release at `rate`.", unit="s", ge=0)
    end_time: float | None = spec(None, doc="Releases at `rate` stop before this time.", unit="s", gt=0)
    count: int | None = spec(None, doc="Number of people released at `rate` (or give `end_time`).", ge=1)
    schedule: tuple[tuple[float, int], ...] | None = spec(None, doc="Releases `[[time, people], ...]` instead of a rate: that many people at each time.")
    y: float = spec(0.0, doc="Height of the people's centres.", unit="m")
    seed: int = spec(0, doc="Seed of the draws of the people's entry spots, radii and speeds.", ge=0)
    radius: Spread = spec(RADIUS, doc="Radius of each person's body, drawn as a group's.", unit="m", ge=MIN_LENGTH)
    max_speed: Spread = spec(SPEED, doc="Maximum (walking) speed of each person, drawn as a group's; default Weidmann's 1.34 +/- 0.26 m/s within 0.5..2.", unit="m/s", gt=0)
    exit_shares: tuple[float, ...] | None = spec(None, doc="With a list of exits: instead of each choosing, the people are shared out among them in these proportions (`[3, 1]`: three in four by the first), in turn by their numbers.", gt=0)


@dataclass(frozen=True, kw_only=True)
class Obstacle:
    """Fields shared by every obstacle; `KIND` is the file's `type`, `METHOD` its detection."""

    KIND: ClassVar[str] = ""
    METHOD: ClassVar[str] = "SSD"
    name: str = spec(doc="Unique name; becomes the DEF name in exported worlds.")
    color: Color = spec((0.6, 0.6, 0.6), doc="Colour.")
    repulsion: float | None = spec(None, doc="Repulsive value k (the paper's 5, 10, 15); default `field.obstacle_repulsion`.", unit="m/s", ge=0)
    repulsive: bool = spec(True, doc="Whether agents are repelled by it (`false`: detected, never avoided by the field).")
    motion: Motion | None = spec(None, doc="Makes the obstacle dynamic: its centre moves along waypoints.")
    from_environment: bool = dataclasses.field(default=False, compare=False, repr=False)  # a shape of `world.environment`: drawn by it


@dataclass(frozen=True, kw_only=True)
class SphereObstacle(Obstacle):
    KIND: ClassVar[str] = "sphere"
    center: Vec3 = spec(doc="Centre.", unit="m")
    radius: float = spec(doc="Radius.", unit="m", ge=MIN_LENGTH)


@dataclass(frozen=True, kw_only=True)
class BoxObstacle(Obstacle):
    KIND: ClassVar[str] = "box"
    METHOD: ClassVar[str] = "SPD"
    center: Vec3 = spec(doc="Centre.", unit="m")
    size: Vec3 = spec(doc="Edge lengths along its own x, y, z.", unit="m", ge=MIN_LENGTH)
    yaw: float = spec(0.0, doc="Rotation about +Y.", unit="deg")


@dataclass(frozen=True, kw_only=True)
class CylinderObstacle(Obstacle):
    KIND: ClassVar[str] = "cylinder"
    center: Vec3 = spec(doc="Centre (the axis is vertical).", unit="m")
    radius: float = spec(doc="Radius.", unit="m", ge=MIN_LENGTH)
    height: float = spec(doc="Height.", unit="m", ge=MIN_LENGTH)


@dataclass(frozen=True, kw_only=True)
class WallObstacle(Obstacle):
    KIND: ClassVar[str] = "wall"
    METHOD: ClassVar[str] = "SPD"
    start: Vec3 = spec(doc="One end of the wall's base line on the ground.", unit="m")
    end: Vec3 = spec(doc="The other end.", unit="m")
    height: float = spec(2.0, doc="Height above the base line.", unit="m", ge=MIN_LENGTH)
    thickness: float = spec(0.2, doc="Thickness.", unit="m", ge=MIN_LENGTH)

    def as_box(self) -> BoxObstacle:
        """The wall as the box it is: centred over its base line, long side along it."""
        start, end = np.asarray(self.start, float), np.asarray(self.end, float)
        dx, _, dz = end - start
        center = (start + end) / 2 + (0.0, self.height / 2, 0.0)
        common = {f.name: getattr(self, f.name) for f in dataclasses.fields(Obstacle)}
        return BoxObstacle(**common, center=tuple(center), size=(float(np.hypot(dx, dz)), self.height, self.thickness), yaw=float(np.arctan2(-dz, dx)))


@dataclass(frozen=True, kw_only=True)
class PlaneObstacle(Obstacle):
    KIND: ClassVar[str] = "plane"
    METHOD: ClassVar[str] = "SPD"
    normal: Vec3 = spec(doc="Normal n (normalised on load); the free side is where `n·C + D > 0`.")
    point: Vec3 = spec((0.0, 0.0, 0.0), doc="A point P0 on the plane: `D = -P0·n` (eq. 2).", unit="m")
    size: float = spec(20.0, doc="Side of the square drawn for the (infinite) plane.", unit="m", ge=MIN_LENGTH)


@dataclass(frozen=True, kw_only=True)
class MeshObstacle(Obstacle):
    KIND: ClassVar[str] = "mesh"
    file: str = spec(doc="Mesh file (OBJ/STL/PLY/GLB), relative to the scenario.")
    center: Vec3 = spec(doc="Where the centre of the mesh's minimum bounding sphere goes.", unit="m")
    scale: float = spec(1.0, doc="Uniform scale.", gt=0)
    yaw: float = spec(0.0, doc="Rotation about +Y.", unit="deg")
    loaded_mesh: Mesh | None = dataclasses.field(default=None, compare=False, repr=False)


OBSTACLE_KINDS: dict[str, type[Obstacle]] = {
    cls.KIND: cls for cls in (SphereObstacle, BoxObstacle, CylinderObstacle, WallObstacle, PlaneObstacle, MeshObstacle)
}


@dataclass(frozen=True, kw_only=True)
class Scenario:
    world: World = spec(World(), doc="World settings.")
    field: Field = spec(Field(), doc="Potential-field parameters.")
    response: Response = spec(Response(), doc="Colour response to detections.")
    agents: tuple[Agent, ...] = spec((), doc="The moving agents listed one by one (with the groups' and sources' people: at least one); the loaded scenario's `agents` holds the groups' people after them, then the sources'.")
    groups: tuple[Group, ...] = spec((), doc="Crowds placed in an area, each expanded to agents.")
    sources: tuple[Source, ...] = spec((), doc="People released into an area over time, each expanded to agents that enter at their release.")
    exits: tuple[Exit, ...] = spec((), doc="Where people leave the world (door lines and areas on the ground).")
    stages: tuple[Stage, ...] = spec((), doc="Waypoints and waiting areas that journeys go through.")
    obstacles: tuple[Obstacle, ...] = spec((), doc="Static and dynamic obstacles.")
    source: Path | None = dataclasses.field(default=None, compare=False, repr=False)
    loaded_environment: object | None = dataclasses.field(default=None, compare=False, repr=False)  # environment.Environment

    @property
    def name(self) -> str:
        return self.world.name

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}: {len(self.agents)} agents, {len(self.obstacles)} obstacles, {self.world.duration:g} s)"
