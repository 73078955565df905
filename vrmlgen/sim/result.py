"""The simulation result: trajectories, detection states, events and per-agent metrics."""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import write_bytes

_ARRAYS = ("times", "positions", "headings", "obstacle_positions", "spd_detect", "ssd_detect")
EVENT_KINDS = ("detect_start", "detect_end", "contact_start", "contact_end", "pushed")
STATUSES = ("arrived", "held back", "stopped", "en route", "no way")


@dataclass(frozen=True)
class Event:
    """A change of detection state: `agent`'s sensor (detect) or body (contact) meets `other`."""

    time: float
    agent: str
    other: str
    kind: str  # one of EVENT_KINDS; "pushed": a moving obstacle moved the agent faster than its max_speed
    method: str  # "SPD" (box, wall, plane) or "SSD" (sphere, cylinder, mesh, agent)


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
    arrival_time: float | None  # when it last entered the goal region and stayed in it to the end
    reached: bool  # in the goal region at the end
    min_clearance: dict  # {"obstacles": {name: gap}, "agents": gap}; gaps surface to surface, m
    status: str = "arrived"  # one of STATUSES, at the end of the run
    final_distance: float = 0.0  # from the goal at the end, m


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

    def metrics_json(self) -> dict:
        return {"agents": [asdict(m) for m in self.metrics]}

    def to_csv(self) -> str:
        """`t,name,x,y,z` rows, time-major, to the micrometre (numbers formatted in bulk)."""
        from ..writers.numbers import join

        names = [f",{name}," for name in self.agent_names]
        times = join(self.times, 6, row_sep="\n").split("\n")
        xyz = join(self.positions.reshape(-1, 3), 6, ",", "\n").split("\n")
        n = len(names)
        rows = (f"{times[k // n]}{names[k % n]}{row}\n" for k, row in enumerate(xyz))
        return "t,name,x,y,z\n" + "".join(rows)

    def to_npz(self) -> bytes:
        """Every array, the names, events and metrics as one `.npz` archive (deterministic bytes)."""
        meta = {"name": self.name, "agent_names": self.agent_names, "obstacle_names": self.obstacle_names,
                "dynamic_names": self.dynamic_names, "events": [asdict(e) for e in self.events],
                "metrics": [asdict(m) for m in self.metrics]}
        arrays = {k: getattr(self, k) for k in _ARRAYS} | {"meta": np.array(json.dumps(meta, sort_keys=True))}
        return _npz_bytes(arrays)

    def save_npz(self, path) -> None:
        write_bytes(path, self.to_npz())

    @classmethod
    def load_npz(cls, path) -> SimResult:
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in _ARRAYS}
        return cls(name=meta["name"], agent_names=tuple(meta["agent_names"]), obstacle_names=tuple(meta["obstacle_names"]),
                   dynamic_names=tuple(meta["dynamic_names"]), events=tuple(Event(**e) for e in meta["events"]),
                   metrics=tuple(AgentMetrics(**m) for m in meta["metrics"]), **arrays)


def _npz_bytes(arrays: dict) -> bytes:
    """An `.npz` archive with fixed timestamps, so equal arrays give equal bytes."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.asanyarray(array), allow_pickle=False)
            archive.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), entry.getvalue(), zipfile.ZIP_DEFLATED)
    return buffer.getvalue()
