"""Where a crowd engineer measures, found from the plan and the trajectories: a line across every
door (a passage of the walkable area 0.4 to 2.4 m wide between wider parts) and one in front of
every exit (where people leave the world before the end), each with the area before it, on the side
the crowd comes from. Everything is in the plan's coordinates (x, y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import polygons

DOOR_WIDTH = (0.4, 2.4)  # m: a passage narrower than a body is a gap, a wider one a room or corridor
EXIT_GAP = 2.0  # m: people who leave within this of one another leave by one exit
SETBACK = 0.5  # m: an exit's line lies this far before the first place anyone leaves by it
MARGIN = 0.5  # m: an exit's line reaches this far past the outermost people leaving by it
AREA_DEPTH = 2.0  # m: the measurement area reaches this far back from its line
LAST_STEP = 0.5  # s: the direction people leave in is their motion over this time
TOUCH = 1e-6  # m: closer than this, pieces of the plan touch


@dataclass(frozen=True, eq=False)
class Place:
    """A measurement line `(x1, y1, x2, y2)` and the convex area in front of it (a shapely Polygon,
    None where walls cut the rectangle); either None when given by hand without it."""

    name: str
    line: tuple[float, float, float, float] | None
    area: object | None = None


def find_places(result, walkable, exits=(), stages=()) -> list[Place]:
    """The doors of `walkable` (a shapely Polygon) and the exits of `result` (a SimResult), each
    with its line and area: doors first, from the left, then exits in the order of the first to
    leave by each, then the waiting areas of `stages` (the scenario's `Stage`s) that anyone reached,
    as areas without a line. `exits`: the scenario's `Exit`s; the line of one that is a line is parallel to it."""
    plan = np.stack([result.positions[..., 0], -result.positions[..., 2]], axis=-1)  # (T, N, 2)
    return (_door_places(result, plan, walkable) + _exit_places(result, plan, walkable, {e.name: e.segment for e in exits})
            + _waiting_places(result, walkable, stages))


def _waiting_places(result, walkable, stages) -> list[Place]:
    """A place for each waiting area of the journeys that anyone reached: its area in the plan (x, -z),
    where it is convex and walkable (PedPy measures convex areas only)."""
    import shapely.affinity

    from ..scenario.groups import ground_shape
    from ..scenario.stages import kind

    reached = {s["name"] for s in result.stages if s["reached"]}
    places = []
    for k, stage in enumerate(stages):
        if kind(stage) != "waiting" or stage.name not in reached:
            continue
        area = shapely.affinity.scale(ground_shape(stage.area, f"stages[{k}].area"), 1.0, -1.0, origin=(0, 0))
        if area.convex_hull.area - area.area < 1e-9 and walkable.buffer(TOUCH).contains(area):
            places.append(Place(f"stage {stage.name}", None, area))
    return places


def _door_places(result, plan, walkable) -> list[Place]:
    """Each door's place, its area on the side where most people start."""
    first = result.spans()[:, 0]
    starts = plan[first, np.arange(len(first))]
    places = []
    for k, (middle, way, line) in enumerate(sorted(_doors(walkable), key=lambda d: d[2].bounds)):
        ahead = (starts - middle) @ way
        places.append(_place(f"door {k + 1}", line, -way if (ahead > 0).sum() > (ahead < 0).sum() else way, walkable))
    return places


def _exit_places(result, plan, walkable, segments: dict) -> list[Place]:
    """Each exit's place: its line SETBACK before the first place anyone left by it, at right
    angles to the way they walked in over their last LAST_STEP (or parallel to the exit's
    segment), MARGIN past the outermost of them, cut at the walls."""
    import shapely

    first, last = result.spans().T
    places = []
    for name, who in _leavers(result, plan[last, np.arange(len(last))]).items():
        ends = plan[last[who], who]
        way = _unit(ends - plan[np.maximum(first[who], last[who] - max(1, round(LAST_STEP / _step(result)))), who]).sum(axis=0)
        if np.hypot(*way) < TOUCH:
            continue  # they stood still as they left: no way to cross
        way = way / np.hypot(*way)
        if segments.get(name) is not None:
            (x1, z1), (x2, z2) = segments[name]
            normal = _unit(np.array([z2 - z1, x2 - x1], float))  # at right angles to the plan's (x2 - x1, z1 - z2)
            way = normal if normal @ way >= 0 else -normal
        across = np.array([-way[1], way[0]])
        along, side = (ends @ way).min() - SETBACK, ends @ across
        line = shapely.LineString([along * way + (side.min() - MARGIN) * across, along * way + (side.max() + MARGIN) * across])
        piece = _piece_near(line, walkable, shapely.Point(along * way + (side.min() + side.max()) / 2 * across))
        if piece is not None:
            places.append(_place(name, piece, way, walkable))
    return places


def _piece_near(line, walkable, point):
    """The piece of `line` inside `walkable` nearest `point`, or None."""
    cut = line.intersection(walkable)
    return min((g for g in getattr(cut, "geoms", [cut]) if g.geom_type == "LineString" and g.length), key=point.distance, default=None)


def _doors(walkable):
    """(middle, way through, line across) of every passage of the walkable area 0.4 to 2.4 m wide
    between two wider parts. The rooms are what the area keeps when shrunk by half the widest door
    (shapely buffers); grown back, each is the union of the discs of that radius that fit in it
    (Serra's opening). A door is a piece of the area the grown rooms leave out or share (a lens
    through a thin wall's gap) that touches two rooms; its line crosses it at its middle, at right
    angles to the way from one room to the other."""
    import shapely
    from shapely.ops import nearest_points

    low, high = DOOR_WIDTH
    rooms = polygons(walkable.buffer(-high / 2))
    grown = [room.buffer(high / 2) for room in rooms]
    shared = [a.intersection(b) for k, a in enumerate(grown) for b in grown[k + 1:] if a.intersects(b)]
    left = walkable.difference(shapely.union_all(grown).buffer(TOUCH))  # less the slivers along the walls
    for piece in polygons(shapely.union_all([left, *shared]).buffer(2 * TOUCH)):
        touching = [k for k, g in enumerate(grown) if piece.distance(g) < 3 * TOUCH]
        if len(touching) < 2:
            continue  # a corner rounded off, or a dead end
        middle = piece.centroid if piece.contains(piece.centroid) else piece.point_on_surface()
        a, b = (np.array(nearest_points(rooms[k], middle)[0].coords[0]) for k in touching[:2])
        way = _unit(b - a)
        centre = np.array(middle.coords[0])
        across = np.array([-way[1], way[0]]) * 2 * high
        line = _piece_near(shapely.LineString([centre - across, centre + across]), walkable, middle)
        if line is not None and low <= line.length <= high + 2 * TOUCH:
            yield centre, way, line


def _leavers(result, ends) -> dict[str, np.ndarray]:
    """{exit name: the people who left by it}: a vrmlgen run's `[[exits]]` by its metrics, else
    the people whose frames end before the last (and those in the last within EXIT_GAP of where
    one of them left), grouped where they left (within EXIT_GAP of one another), named `exit 1`,
    `exit 2`, ... in the order of the first to leave by each."""
    from scipy.cluster.hierarchy import fclusterdata
    from scipy.spatial.distance import cdist

    last = result.spans()[:, 1]
    by_metrics = {m.exit for m in result.metrics if m.exit is not None}
    if by_metrics:
        names = np.array([m.exit if m.exit is not None else "" for m in result.metrics], object)
        groups = {name: np.flatnonzero(names == name) for name in by_metrics}
        return {name: who for name, who in sorted(groups.items(), key=lambda g: last[g[1]].min())}
    early = last < len(result.times) - 1
    near = np.zeros_like(early)
    if early.any():  # still there at the end where others left: the run ended as they left (as JuPedSim's do)
        near = ~early & (cdist(ends, ends[early]).min(axis=1) < EXIT_GAP)
    gone = np.flatnonzero(early | near)
    if len(gone) < 2:
        labels = np.ones(len(gone), int)
    else:
        labels = fclusterdata(ends[gone], EXIT_GAP, criterion="distance", method="single")
    groups = sorted((gone[labels == label] for label in np.unique(labels)), key=lambda who: last[who].min())
    return {f"exit {k + 1}": who for k, who in enumerate(groups)}


def _place(name: str, line, way: np.ndarray, walkable) -> Place:
    """The place of `line`, with the rectangle AREA_DEPTH deep behind it (against `way`) as its area
    where it is wholly walkable (PedPy measures convex areas only)."""
    import shapely

    a, b = (np.array(p) for p in line.coords[:2])
    rectangle = shapely.Polygon([a, b, b - AREA_DEPTH * way, a - AREA_DEPTH * way])
    area = rectangle if walkable.buffer(TOUCH).contains(rectangle) else None
    return Place(name, (*map(float, a), *map(float, b)), area)


def _unit(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors, dtype=float), where=length > 0)


def _step(result) -> float:
    return float(result.times[1] - result.times[0])
