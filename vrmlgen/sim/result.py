"""The simulation result: trajectories, detection states, events and per-agent metrics."""

from __future__ import annotations

import gc
import io
import json
import math
import zipfile
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, fields
from itertools import repeat
from operator import attrgetter
from pathlib import Path

import numpy as np

from ..atomic import write_files
from ..errors import ResultError, shown

_ARRAYS = ("times", "positions", "headings", "obstacle_positions", "spd_detect", "ssd_detect")
EVENT_KINDS = ("detect_start", "detect_end", "contact_start", "contact_end", "pushed")
STATUSES = ("arrived", "left", "held back", "stopped", "en route", "no way", "waiting", "on journey")
CSV_CHUNK_ROWS = 1 << 18  # rows of the CSV formatted at a time (about 15 MB of text)
NPZ_LEVEL = 1  # deflate level of the archive's entries: as small as level 6 on results (within 3 %), twice as fast
NPZ_STORED_ABOVE = 4 << 20  # bytes: floating-point arrays larger than this are stored, not deflated
META_PIECE = 1 << 22  # characters of the metadata's text encoded at a time
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")  # a CSV cell starting so is a formula to a spreadsheet


@dataclass(frozen=True, slots=True)
class Event:
    """A change of detection state: `agent`'s sensor (detect) or body (contact) meets `other`."""

    time: float
    agent: str
    other: str
    kind: str  # one of EVENT_KINDS; "pushed": a moving obstacle moved the agent faster than its max_speed
    method: str  # "SPD" (box, wall, plane) or "SSD" (sphere, cylinder, mesh, agent)

    @classmethod
    def of_columns(cls, *columns) -> tuple[Event, ...]:
        """The Events of equally long columns of their fields (in the fields' order), each value put
        straight into its slot: the frozen `__init__` sets every field through `object.__setattr__`,
        several times slower. The collector is paused meanwhile (Events hold no cycles)."""
        with _collector_paused():
            events = list(map(object.__new__, repeat(cls, len(columns[0]))))
            for name, column in zip((f.name for f in fields(cls)), columns, strict=True):
                deque(map(getattr(cls, name).__set__, events, column), maxlen=0)
            return tuple(events)


EVENT_KEYS = tuple(sorted(f.name for f in fields(Event)))  # an event's fields in the order of their names (as JSON sorts them)


@contextmanager
def _collector_paused():
    """The cyclic garbage collector off within (on again after, if it was): while a great many
    objects are made, it would walk all the live ones again and again."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


@dataclass(frozen=True)
class AgentMetrics:
    name: str
    radius: float
    start: list[float]
    goal: list[float]
    final: list[float]
    V: list[float]  # displacement from start to final position
    V_norm: float
    unit: list[float]  # V / |V| (its norm is 1; its components do not add to 1)
    path_length: float
    arrival_time: float | None  # when it last entered the goal region and stayed in it to the end; or when it left by its exit
    reached: bool  # in the goal region at the end, or left by its exit
    min_clearance: dict  # {"obstacles": {name: gap}, "agents": gap}; gaps surface to surface, m
    status: str = "arrived"  # one of STATUSES, at the end of the run
    final_distance: float = 0.0  # from the goal at the end, m
    exit: str | None = None  # the exit it left by (status "left"), None if it did not leave


@dataclass(frozen=True, eq=False)
class SimResult:
    name: str
    times: np.ndarray  # (T,) s
    positions: np.ndarray  # (T, N, 3) agent centres, m
    headings: np.ndarray  # (T, N) yaw about +Y, rad; 0 faces +X
    agent_names: tuple[str, ...]
    obstacle_names: tuple[str, ...]
    dynamic_names: tuple[str, ...]
    obstacle_positions: np.ndarray  # (T, M_dynamic, 3) centres of the dynamic obstacles
    spd_detect: np.ndarray  # (T, N) bool: the sensor detects a plane-like object
    ssd_detect: np.ndarray  # (T, N) bool: the sensor detects a sphere-like object or agent
    events: tuple[Event, ...] = ()
    metrics: tuple[AgentMetrics, ...] = field(default=())
    frames: np.ndarray | None = None  # (N, 2) each agent's first and last frame (it appears, it leaves); None: every frame.
    # Outside its frames an agent's position holds its first or last one, and its flags are off.
    stages: tuple[dict, ...] = ()  # per stage of the journeys that anyone reached: name, kind, reached, passed, first, last, times (, still, waited)

    def spans(self) -> np.ndarray:
        """(N, 2) each agent's first and last frame: `frames`, or the whole run."""
        if self.frames is None:
            return np.tile([0, len(self.times) - 1], (len(self.agent_names), 1))
        return self.frames

    def present(self) -> np.ndarray:
        """(T, N) bool: whether each agent is in the world in each frame."""
        return self.present_in(self.spans(), len(self.times))

    @staticmethod
    def present_in(spans: np.ndarray, count: int) -> np.ndarray:
        """(count, N) bool: within each agent's span (N, 2) of first and last frame."""
        index = np.arange(count)[:, None]
        return (index >= spans[:, 0]) & (index <= spans[:, 1])

    def departures(self) -> dict[str, list[float]]:
        """Per exit (by name, in order of the first to leave by it), the times people left by it, in order."""
        times: dict[str, list[float]] = {}
        for m in sorted((m for m in self.metrics if m.exit is not None), key=lambda m: m.arrival_time):
            times.setdefault(m.exit, []).append(m.arrival_time)
        return times

    def __repr__(self) -> str:
        return (f"SimResult({self.name!r}: {len(self.agent_names)} agents, {len(self.times)} frames over {float(self.times[-1]):g} s, "
                f"{len(self.events)} events)")

    def metrics_json(self) -> dict:
        return {"agents": [asdict(m) for m in self.metrics]} | self._exits_json() | self._stages_json()

    def metrics_text(self) -> str:
        """The `.metrics.json` text: `metrics_json()` with an indent of 2 and a final newline."""
        return json.dumps({"agents": [_fields(m) for m in self.metrics]} | self._exits_json() | self._stages_json(), indent=2, allow_nan=False) + "\n"

    def _stages_json(self) -> dict:
        """`{"stages": [...]}`: who passed each stage of the journeys when; nothing without journeys."""
        return {"stages": [dict(s) for s in self.stages]} if self.stages else {}

    def _exits_json(self) -> dict:
        """`{"exits": [{name, left, first, last, times}]}`: who left by each exit when; nothing without departures."""
        gone = self.departures()
        if not gone:
            return {}
        return {"exits": [{"name": name, "left": len(t), "first": t[0], "last": t[-1], "times": t} for name, t in gone.items()]}

    def to_csv(self) -> str:
        """`t,name,x,y,z` rows, time-major, of the agents present, to the micrometre (numbers formatted in bulk); names
        quoted as RFC 4180 says, and a name a spreadsheet would take for a formula behind a `'`."""
        return b"".join(self.csv_chunks()).decode("utf-8")

    def csv_chunks(self, rows: int = CSV_CHUNK_ROWS) -> Iterator[bytes]:
        """The UTF-8 bytes of `to_csv()` in pieces of about `rows` rows (whole frames), so that a
        large result streams to its file in bounded memory. Each piece is one character matrix
        (time, `,name,`, x, y, z and the separators; blank cells 0 bytes, then deleted)."""
        from ..writers.numbers import cells

        yield b"t,name,x,y,z\n"
        count, n = self.positions.shape[:2]
        if n == 0:
            return
        names = [f",{csv_cell(name)},".encode("utf-8") for name in self.agent_names]
        name_width = max(map(len, names))
        name_cells = np.frombuffer(b"".join(name.ljust(name_width, b"\0") for name in names), np.uint8).reshape(n, name_width)
        frames, present = max(1, rows // n), None if self.frames is None else self.present()
        for first in range(0, count, frames):
            last = min(first + frames, count)
            time_cells = cells(self.times[first:last], 6)
            xyz = cells(self.positions[first:last], 6, spare=1)  # x, y, z of each row, each with its separator
            xyz[:, -1] = ord(",")
            xyz[2::3, -1] = ord("\n")
            t_width, xyz_width = time_cells.shape[1], 3 * xyz.shape[1]
            matrix = np.empty((last - first, n, t_width + name_width + xyz_width), np.uint8)
            matrix[:, :, :t_width] = time_cells[:, None]
            matrix[:, :, t_width : t_width + name_width] = name_cells
            matrix[:, :, t_width + name_width :] = xyz.reshape(last - first, n, xyz_width)
            if present is not None:
                matrix = matrix[present[first:last]]  # the rows of the agents present, still time-major
            yield matrix.tobytes().translate(None, b"\0")

    def write_csv(self, file) -> None:
        """`to_csv()` into a binary file, piece by piece."""
        for chunk in self.csv_chunks():
            file.write(chunk)

    def write_metrics(self, file) -> None:
        """`metrics_text()` into a binary file."""
        file.write(self.metrics_text().encode("utf-8"))

    def files(self, folder, stem: str) -> dict:
        """The files of `vrmlgen simulate`, `{path: writer}` for `atomic.write_files` (each writer
        streams into its temporary file): `<stem>.csv`, `.npz` and `.metrics.json`."""
        folder = Path(folder)
        return {folder / f"{stem}.csv": self.write_csv, folder / f"{stem}.npz": self.write_npz,
                folder / f"{stem}.metrics.json": self.write_metrics}

    def to_npz(self) -> bytes:
        """Every array, the names, events and metrics as one `.npz` archive (deterministic bytes)."""
        buffer = io.BytesIO()
        self.write_npz(buffer)
        return buffer.getvalue()

    def write_npz(self, file) -> None:
        """`to_npz()` into a binary file (seekable), array by array."""
        optional = {} if self.frames is None else {"frames": self.frames}
        _write_npz(file, {k: getattr(self, k) for k in _ARRAYS} | optional, self.meta_text())

    def meta_text(self) -> str:
        """The archive's `meta`: the names, events and metrics as `json.dumps(..., sort_keys=True)`
        writes them, the events (most of it) formatted here in bulk."""
        parts = {"name": self.name, "agent_names": self.agent_names, "obstacle_names": self.obstacle_names,
                 "dynamic_names": self.dynamic_names, "metrics": [_fields(m) for m in self.metrics]} | ({"stages": list(self.stages)} if self.stages else {})
        texts = {key: json.dumps(value, sort_keys=True) for key, value in parts.items()} | {"events": _events_json(self.events)}
        return "{" + ", ".join(f"{json.dumps(key)}: {texts[key]}" for key in sorted(texts)) + "}"

    def save_npz(self, path) -> None:
        write_files({path: self.write_npz})

    @classmethod
    def load_npz(cls, path, scenario=None) -> SimResult:
        """A result saved by `save_npz`; ResultError for a file that is not one (or is damaged), or
        not of `scenario`'s agents when one is given."""
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                meta = json.loads(data["meta"].item())  # a 0-d bytes array (a text array before 2026-12-21)
                arrays = {k: data[k] for k in _ARRAYS + (("frames",) if "frames" in data else ())}
            result = cls(name=meta["name"], agent_names=tuple(meta["agent_names"]), obstacle_names=tuple(meta["obstacle_names"]),
                         dynamic_names=tuple(meta["dynamic_names"]), events=tuple(Event(**e) for e in meta["events"]),
                         metrics=tuple(AgentMetrics(**m) for m in meta["metrics"]), stages=tuple(meta.get("stages", ())), **arrays)
        except OSError as error:
            raise ResultError(f"{path}: cannot read: {error.strerror or error}") from None
        except (ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as error:
            raise ResultError(f"{path}: not a result saved by `vrmlgen simulate` ({type(error).__name__}: {error})") from None
        result.check_shapes(path)
        if scenario is not None:
            result.check_matches(scenario, path)
        return result

    def check_matches(self, scenario, path) -> None:
        """ResultError unless this is a run of `scenario`: its name, agents, time step and starts."""
        if self.name != scenario.name:
            raise ResultError(f"{path}: the saved result is a run of scenario {shown(self.name)}, not of {shown(scenario.name)}")
        if self.agent_names != tuple(a.name for a in scenario.agents):
            raise ResultError(f"{path}: the saved result's agents {list(self.agent_names)[:8]} are not the scenario's")
        step = float(self.times[1] - self.times[0])
        if not math.isclose(step, scenario.world.time_step, rel_tol=1e-6):
            raise ResultError(f"{path}: the saved result steps {step:g} s, the scenario's world.time_step is {scenario.world.time_step:g} s")
        moved = np.linalg.norm(self.positions[0] - np.array([a.start for a in scenario.agents], float), axis=1)
        if moved.max() > 1e-6:
            k = int(np.argmax(moved))
            raise ResultError(f"{path}: in the saved result {shown(self.agent_names[k])} starts {moved[k]:.6g} m from its start in the scenario")

    def check_shapes(self, path) -> None:
        """ResultError unless the arrays agree with each other and the names, and are finite."""
        t, n, m = len(self.times), len(self.agent_names), len(self.dynamic_names)
        expected = {"times": (t,), "positions": (t, n, 3), "headings": (t, n), "obstacle_positions": (t, m, 3), "spd_detect": (t, n),
                    "ssd_detect": (t, n)}
        for key, shape in expected.items():
            array = getattr(self, key)
            if array.shape != shape or not (array.dtype == bool or (array.dtype.kind == "f" and np.isfinite(array).all())):
                raise ResultError(f"{path}: not a result saved by `vrmlgen simulate` ({key}: expected finite {shape}, got {array.dtype} {array.shape})")
        if t < 2:
            raise ResultError(f"{path}: not a result saved by `vrmlgen simulate` (expected at least 2 frames, got {t})")
        if self.frames is not None:
            f = self.frames
            if f.shape != (n, 2) or f.dtype.kind not in "iu" or not ((0 <= f[:, 0]) & (f[:, 0] <= f[:, 1]) & (f[:, 1] < t)).all():
                raise ResultError(f"{path}: not a result saved by `vrmlgen simulate` (frames: expected ({n}, 2) first and last frames "
                                  f"within 0..{t - 1}, got {f.dtype} {f.shape})")


def csv_cell(text: str) -> str:
    """A CSV cell (RFC 4180) of a name: quoted when it holds a comma, quote or line break; a leading
    `=`, `+`, `-`, `@` or tab (a formula to a spreadsheet) gets a `'` before it; a NUL (a blank cell
    to the writer) becomes U+FFFD."""
    text = text.replace("\0", "\ufffd")
    if text[:1] in FORMULA_STARTS:
        text = "'" + text
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\r\n') else text


def _fields(record) -> dict:
    """The fields of an AgentMetrics as a dict, for JSON: `asdict` without its deep copy (it holds
    no dataclass), not to be modified."""
    return vars(record)


def _events_json(events) -> str:
    """`json.dumps([asdict(e) for e in events], sort_keys=True)` as one character matrix: a row per
    event of its keys and their values' JSON, padded with NULs, which are then deleted (JSON's text
    is ASCII and holds none)."""
    if not events:
        return "[]"
    pieces = []
    for key in EVENT_KEYS:
        pieces += [_ascii_cells([f', "{key}": ']), _json_cells(list(map(attrgetter(key), events)))]
    pieces[0] = _ascii_cells([f'{{"{EVENT_KEYS[0]}": '])
    rows = np.concatenate([np.broadcast_to(piece, (len(events), piece.shape[1])) for piece in (*pieces, _ascii_cells(["}, "]))], axis=1)
    return "[" + rows.tobytes().translate(None, b"\0")[:-2].decode("ascii") + "]"


def _json_cells(values: list) -> np.ndarray:
    """`_ascii_cells` of `json.dumps` of each of `values`, each distinct one formatted once: floats
    told apart by their bits (0.0 from -0.0), texts by their characters, anything else one by one."""
    if all(map(isinstance, values, repeat(float))):
        distinct, codes = np.unique(np.array(values, float).view(np.int64), return_inverse=True)
        distinct = distinct.view(float).tolist()
    elif all(map(isinstance, values, repeat(str))):
        index = {value: k for k, value in enumerate(dict.fromkeys(values))}
        distinct, codes = list(index), np.fromiter(map(index.__getitem__, values), np.intp, len(values))
    else:
        distinct, codes = values, np.arange(len(values))
    return _ascii_cells(list(map(json.dumps, distinct)))[codes]


def _ascii_cells(texts: list[str]) -> np.ndarray:
    """(len(texts), width) uint8: the ASCII of each text, padded with NULs."""
    cells = np.array(texts, bytes)
    return cells.view(np.uint8).reshape(len(cells), cells.itemsize)


def _write_npz(file, arrays: dict, meta: str) -> None:
    """An `.npz` archive of `arrays` and the JSON text `meta` (ASCII: `json.dumps` escapes the rest) as
    a 0-d bytes array, `meta.npy` (a quarter of a text array's UTF-32, and as quick to deflate), with fixed
    timestamps, so equal arrays give equal bytes. Entries are deflated at level 1, except
    floating-point arrays over `NPZ_STORED_ABOVE` bytes, which are stored: deflate takes a third off
    a large crowd's positions at best, and nothing off its headings, at 30-60 MB/s, against hundreds
    of MB/s for storing them. Flags and the metadata deflate to a few per cent. Archives deflated
    throughout, or with the metadata as a text array (both before 2026-12-21), read the same."""
    with zipfile.ZipFile(file, "w", zipfile.ZIP_DEFLATED, compresslevel=NPZ_LEVEL) as archive:
        for name, array in arrays.items():
            array = np.asanyarray(array)
            if array.dtype.kind == "f" and array.nbytes > NPZ_STORED_ABOVE:
                entry = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                entry.compress_type = zipfile.ZIP_STORED
            else:  # by name: ZipInfo(name), dated 1980-01-01 too, deflated at the archive's level
                entry = f"{name}.npy"
            with archive.open(entry, "w", force_zip64=True) as out:  # streamed, as numpy.savez does
                np.lib.format.write_array(out, array, allow_pickle=False)
        with archive.open("meta.npy", "w", force_zip64=True) as out:  # what write_array writes of np.array(meta.encode()), piece by piece
            np.lib.format.write_array_header_1_0(out, {"descr": f"|S{len(meta)}", "fortran_order": False, "shape": ()})
            for start in range(0, len(meta), META_PIECE):
                out.write(meta[start : start + META_PIECE].encode("ascii"))
