"""The scene tree both readers produce: nodes with their DEF name and raw field values.

A field's value is a list: of tokens (strings as written, numbers and TRUE/FALSE as text, quoted
strings unquoted) or of nodes (SFNode/MFNode). A USE is the very node object its DEF made, so a
node met twice in a walk is an instance of the same thing. The walker converts values on demand.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ScenarioError


@dataclass(eq=False)
class SceneNode:
    type: str
    name: str | None = None  # its DEF name
    fields: dict[str, list] = field(default_factory=dict)
    line: int | None = None  # where it starts in its file

    def nodes(self, *names: str) -> list[SceneNode]:
        """The child nodes held by the first of these fields present."""
        for name in names:
            if name in self.fields:
                return [v for v in self.fields[name] if isinstance(v, SceneNode)]
        return []

    def node(self, *names: str) -> SceneNode | None:
        found = self.nodes(*names)
        return found[0] if found else None

    def floats(self, name: str, default=None) -> np.ndarray | None:
        """The field as numbers (a flat array), or `default` when it is absent."""
        values = self.fields.get(name)
        if values is None:
            return None if default is None else np.asarray(default, float)
        try:
            return np.array(values, float) if values else np.zeros(0)
        except (TypeError, ValueError):
            self.fail(name, f"expected numbers, got {' '.join(map(str, values[:6]))[:60]!r}")

    def vector(self, name: str, default) -> np.ndarray:
        """A field of as many numbers as `default` has (a vector, a rotation, a size), finite."""
        values = self.floats(name, default)
        if len(values) != len(default) or not np.all(np.isfinite(values)):
            self.fail(name, f"expected {len(default)} finite number{'s' if len(default) > 1 else ''}, got {' '.join(f'{v:g}' for v in values[:6])!r}")
        return values

    def rows(self, name: str, width: int, default=()) -> np.ndarray:
        """A field of numbers in rows of `width` (points, 2D points, rotations), finite; (N, width)."""
        values = self.floats(name, default)
        if len(values) % width or not np.all(np.isfinite(values)):
            self.fail(name, f"expected finite numbers in groups of {width}, got {len(values)} number{'s' if len(values) != 1 else ''}")
        return values.reshape(-1, width)

    def size(self, name: str, default) -> np.ndarray:
        """A vector of lengths, each above zero."""
        values = self.vector(name, default)
        if np.any(values <= 0):
            self.fail(name, f"expected lengths above 0, got {' '.join(f'{v:g}' for v in values)}")
        return values

    def ints(self, name: str) -> np.ndarray:
        values = self.fields.get(name) or []
        try:
            return np.array([int(v, 0) if isinstance(v, str) and v.lower().startswith(("0x", "-0x")) else int(float(v)) for v in values], np.int64)
        except (TypeError, ValueError, OverflowError):
            self.fail(name, "expected integers (of 64 bits at most)")

    def flag(self, name: str, default: bool) -> bool:
        values = self.fields.get(name)
        return default if not values else str(values[0]).upper() == "TRUE"

    def strings(self, name: str) -> list[str]:
        return [str(v) for v in self.fields.get(name, [])]

    def fail(self, name: str, message: str):
        """A ScenarioError about one of the node's fields (its file is added by the walk)."""
        where = f" (line {self.line})" if self.line else ""
        raise ScenarioError(f"{message}{where}", field=f"{self.label()}.{name}")

    def label(self) -> str:
        return f"{self.type} '{self.name}'" if self.name else self.type

    def __repr__(self) -> str:
        return f"SceneNode({self.label()}: {', '.join(self.fields)})"


class Bound:
    """A field of a PROTO body bound to the instance's field of that name (`IS`, `<connect>`)."""

    def __init__(self, name: str):
        self.name = name


def bind(node: SceneNode, values: dict[str, list], seen: set | None = None) -> None:
    """Every Bound field below `node` set to the instance's value (or the PROTO's default)."""
    seen = set() if seen is None else seen
    if id(node) in seen:
        return
    seen.add(id(node))
    for name, value in node.fields.items():
        if value and isinstance(value[0], Bound):
            node.fields[name] = value = list(values.get(value[0].name, []))
        for item in value:
            if isinstance(item, SceneNode):
                bind(item, values, seen)


def in_file(error: ScenarioError, source) -> ScenarioError:
    """The error about a node with the node's file added (the nodes do not know theirs)."""
    return error if error.file else ScenarioError(error.reason, file=str(source), field=error.field)
