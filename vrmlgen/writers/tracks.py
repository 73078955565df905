"""A crowd page's motion as one compact binary that its player decodes once, instead of thousands
of interpolator nodes that the viewer parses as text.

Each interpolator that the page's player drives and that only sets one field of one node (a body's
translation or scale, a Material's colour) becomes a track: its keys as indices into one table of
the run's key fractions, a PositionInterpolator's values quantised (`quantum`) and each taken from
the one before, a ColorInterpolator's values as indices into a palette (its keys switch, never
fade). The whole is deflated and written as base64; `templates/tracks.js` reads it back.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np

from ..errors import ExportError
from ..world.model import Node, descendants, mapped

LINEAR = {"PositionInterpolator"}  # values interpolated between keys
STEP = {"ColorInterpolator"}  # values that switch at duplicated keys (animate.step_keys)
QUANTUM_SHARE = 0.1  # of the position tolerance: a position is off its keyframes by at most sqrt(3)/2 of the quantum
MIN_QUANTUM = 1e-5  # m, for worlds that keep every frame


def split(world, driven: list[str]) -> tuple[list, list, list[str], dict | None]:
    """The world's nodes and routes without the interpolators (of `driven`) that become tracks,
    the interpolators left to drive as nodes, and the tracks (`encode`'s; None if none)."""
    targets: dict[str, list] = {}
    for r in world.routes:
        if r.from_field == "value_changed":
            targets.setdefault(r.from_node, []).append(r)
    wanted = set(driven)
    found = {n.DEF: n for n in descendants(world.nodes) if isinstance(n, Node) and n.DEF in wanted}
    moved = [d for d in driven if found[d].type in LINEAR | STEP and len(targets.get(d, ())) == 1]
    if not moved:
        return world.nodes, world.routes, driven, None
    gone = set(moved)
    routes = [r for r in world.routes if r.from_node not in gone and r.to_node not in gone]
    tracks = encode([found[d] for d in moved], [targets[d][0] for d in moved], world.tolerance)
    nodes = mapped(world.nodes, lambda n: None if isinstance(n, Node) and n.DEF in gone else n)
    return nodes, routes, [d for d in driven if d not in gone], tracks


def encode(interpolators: list[Node], routes: list, tolerance: float) -> dict:
    """The tracks of `interpolators`, each setting its route's target field: a header (targets,
    key counts, quantum, palette) and `data`, the deflated binary in base64 (little-endian: the
    key table as float64, then int32 key indices and values, first the linear tracks', then the
    step tracks')."""
    linear = [i for i, n in enumerate(interpolators) if n.type in LINEAR]
    step = [i for i, n in enumerate(interpolators) if n.type in STEP]
    keys = [np.asarray(n.fields["key"].data, float) for n in interpolators]
    values = [np.asarray(n.fields["keyValue"].data, float).reshape(len(k), -1) for n, k in zip(interpolators, keys)]
    table = np.unique(np.concatenate(keys))
    quantum = max(tolerance * QUANTUM_SHARE, MIN_QUANTUM)
    palette, colour = np.unique(np.concatenate([values[i] for i in step] or [np.zeros((0, 3))]), axis=0, return_inverse=True)
    index = [np.searchsorted(table, k) for k in keys]
    ints = [*(index[i] for i in linear), *(_deltas(_quantised(values[i], quantum, routes[i].to_field)) for i in linear), *(index[i] for i in step), colour.reshape(-1)]
    binary = table.astype("<f8").tobytes() + b"".join(np.asarray(part).astype("<i4").tobytes() for part in ints)
    header = {"keys": len(table), "quantum": quantum, "palette": palette.round(6).tolist(),
              "linear": [_target(routes[i], len(keys[i])) for i in linear],
              "step": [_target(routes[i], len(keys[i])) for i in step]}
    header["data"] = base64.b64encode(zlib.compress(binary, 6)).decode("ascii")
    return header


def _quantised(values: np.ndarray, quantum: float, field: str) -> np.ndarray:
    """The values in whole quanta; a scale at least one (a hidden body's 1e-4 would round to 0,
    which X3DOM cannot invert: it warns every frame)."""
    whole = np.rint(values / quantum)
    return np.maximum(whole, 1) if field == "set_scale" else whole


def _deltas(values: np.ndarray) -> np.ndarray:
    """Each row's difference to the row before (the first as it is): small numbers that deflate well."""
    if np.abs(values).max(initial=0) >= 2**31:
        raise ExportError(f"a position {np.abs(values).max():.0f} quanta from the origin: too far for a crowd page's tracks")
    return np.diff(values, axis=0, prepend=np.zeros((1, values.shape[1])))


def _target(route, count: int) -> list:
    """[node, field, number of keys]: the field a track sets (`set_translation` -> `translation`)."""
    return [route.to_node, route.to_field.removeprefix("set_"), count]

