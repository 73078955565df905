"""JuPedSim's SQLite trajectory file: read (schema versions 1, 2 and 3) and written (version 2, the
one JuPedSim 1.4 writes and PedPy's `load_trajectory_from_jupedsim_sqlite` reads).

The tables: `metadata(key, value)` with `version` and `fps`; `trajectory_data(frame, id, pos_x,
pos_y, ori_x, ori_y)` (version 3 has no orientations); `geometry(wkt)` (version 1) or
`geometry(hash, wkt)` and `frame_data(frame, geometry_hash)` (versions 2 and 3): the walkable
area as WKT, the union of all of them. Orientations are not read: the worlds turn a body the way
it walks.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np

from ..errors import ResultError
from . import DEFAULT_RADIUS
from .rows import Imported, from_rows

VERSIONS = (1, 2, 3)
WRITTEN_VERSION = 2
SQLITE_MAGIC = b"SQLite format 3\0"
ROW = np.dtype([("frame", np.int64), ("id", np.int64), ("x", float), ("y", float)])
GEOMETRY_HASH = 1  # JuPedSim keys a geometry by Python's hash() of its WKT, which differs between runs; a fixed key keeps the file deterministic


def is_sqlite(path) -> bool:
    """Whether the file starts as an SQLite database does (False if it cannot be read)."""
    try:
        with open(path, "rb") as file:
            return file.read(len(SQLITE_MAGIC)) == SQLITE_MAGIC
    except OSError:
        return False


def read_sqlite(path, radius: float = DEFAULT_RADIUS) -> Imported:
    """The people and walkable area of a JuPedSim SQLite file; ResultError naming the file, the
    table and what is wrong (missing tables, an unknown version, NaN positions, an id twice in a
    frame, an unreadable WKT)."""
    path = Path(path)
    try:
        connection = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    except sqlite3.Error as error:
        raise ResultError(f"{path}: cannot open as SQLite: {error}") from None
    try:
        with connection:
            return _read(connection, path, radius)
    except sqlite3.DatabaseError as error:
        raise ResultError(f"{path}: not a readable JuPedSim SQLite file: {error}") from None
    finally:
        connection.close()


def _read(connection, path: Path, radius: float) -> Imported:
    tables = {name: [c[1] for c in connection.execute(f"PRAGMA table_info({name})")]
              for (name,) in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    for table in ("metadata", "trajectory_data", "geometry"):
        if table not in tables:
            raise ResultError(f"{path}: no table {table!r}: not a JuPedSim trajectory file (it has {', '.join(sorted(tables)) or 'no tables'})")
    meta = dict(connection.execute("SELECT key, value FROM metadata"))
    try:
        version = int(meta["version"])
    except (KeyError, ValueError):
        raise ResultError(f"{path}: table metadata: no integer 'version' (got {meta.get('version')!r})") from None
    if version not in VERSIONS:
        raise ResultError(f"{path}: table metadata: schema version {version} is not one vrmlgen reads ({', '.join(map(str, VERSIONS))})")
    try:
        fps = float(meta["fps"])
    except (KeyError, ValueError):
        raise ResultError(f"{path}: table metadata: no number 'fps' (got {meta.get('fps')!r})") from None
    columns = ["frame", "id", "pos_x", "pos_y"]
    missing = [c for c in columns if c not in tables["trajectory_data"]]
    if missing:
        raise ResultError(f"{path}: table trajectory_data: no column {missing[0]!r}")
    rows = _fetch(connection, path)
    where = lambda k: f"{path}: table trajectory_data" + ("" if k is None else f" (frame {rows['frame'][k]}, id {rows['id'][k]})")
    result = from_rows(path.stem, fps, rows["frame"], rows["id"], rows["x"], rows["y"], where, radius=radius, ordered=False)
    return Imported(result, np.full(len(result.agent_names), float(radius)), _geometry(connection, path))


def _fetch(connection, path: Path) -> np.ndarray:
    """The rows as one structured array (frame, id, x, y), read straight from the cursor; a NULL
    position (SQLite stores a NaN as NULL) becomes infinity, for `from_rows` to refuse."""
    query = "SELECT frame, id, COALESCE(pos_x, 9e999), COALESCE(pos_y, 9e999) FROM trajectory_data"
    try:
        return np.fromiter(connection.execute(query), dtype=ROW)
    except (TypeError, ValueError, OverflowError):
        bad = connection.execute("SELECT frame, id, pos_x, pos_y FROM trajectory_data WHERE typeof(frame) != 'integer' OR typeof(id) != 'integer' "
                                 "OR typeof(pos_x) NOT IN ('real', 'integer', 'null') OR typeof(pos_y) NOT IN ('real', 'integer', 'null') LIMIT 1").fetchone()
        raise ResultError(f"{path}: table trajectory_data: a row that is not whole frame and id numbers and positions: {bad!r}") from None


def _geometry(connection, path: Path):
    """The union of the file's walkable areas (shapely); ResultError for a WKT that does not parse."""
    import shapely

    areas = []
    for (wkt,) in connection.execute("SELECT wkt FROM geometry"):
        try:
            area = shapely.from_wkt(wkt)
        except (shapely.errors.GEOSException, TypeError) as error:
            raise ResultError(f"{path}: table geometry: unreadable WKT {str(wkt)[:60]!r} ({error})") from None
        if area is None or not area.is_valid:
            raise ResultError(f"{path}: table geometry: the WKT {str(wkt)[:60]!r} is not a valid area ({shapely.is_valid_reason(area) if area is not None else 'empty'})")
        areas.append(area)
    return shapely.union_all(areas) if areas else None


def write_sqlite(result, walkable, file) -> None:
    """A version-2 JuPedSim SQLite file of `result` (the rows of each agent present, its id its
    index + 1) and the walkable area `walkable` (shapely) into the binary file `file`, built in
    memory first (SQLite needs a path, the atomic writer hands a file)."""
    import shapely

    connection = sqlite3.connect(":memory:")
    try:
        _create(connection, result, shapely.to_wkt(walkable, rounding_precision=6, trim=True), walkable.bounds)  # to the micrometre
        file.write(connection.serialize())
    finally:
        connection.close()


def _create(connection, result, wkt: str, bounds) -> None:
    fps = 1.0 / float(result.times[1] - result.times[0])
    count = len(result.times)
    frame, person = np.nonzero(result.present())  # frame-major, ids ascending
    plan_x, plan_y = result.positions[frame, person, 0], -result.positions[frame, person, 2]
    heading = result.headings[frame, person]
    rows = zip(frame.tolist(), (person + 1).tolist(), plan_x.tolist(), plan_y.tolist(), np.cos(heading).tolist(), np.sin(heading).tolist())
    xmin, ymin, xmax, ymax = bounds
    with connection:
        connection.execute("CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, pos_x REAL NOT NULL, "
                           "pos_y REAL NOT NULL, ori_x REAL NOT NULL, ori_y REAL NOT NULL)")
        connection.execute("CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL)")
        connection.executemany("INSERT INTO metadata VALUES(?, ?)", [("version", str(WRITTEN_VERSION)), ("fps", repr(fps)), ("xmin", repr(xmin)),
                                                                     ("xmax", repr(xmax)), ("ymin", repr(ymin)), ("ymax", repr(ymax))])
        connection.execute("CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL)")
        connection.execute("CREATE UNIQUE INDEX geometry_hash on geometry(hash)")
        connection.execute("INSERT INTO geometry VALUES(?, ?)", (GEOMETRY_HASH, wkt))
        connection.execute("CREATE TABLE frame_data(frame INTEGER NOT NULL, geometry_hash INTEGER NOT NULL)")
        connection.executemany("INSERT INTO frame_data VALUES(?, ?)", ((k, GEOMETRY_HASH) for k in range(count)))
        connection.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, ?, ?)", rows)
        connection.execute("CREATE INDEX frame_id_idx ON trajectory_data(frame, id)")

