"""The field reference of `docs/scenario.md`, rendered from the model so the docs cannot drift.

`python -m vrmlgen.scenario.reference docs/scenario.md` rewrites the block between the markers.
"""

from __future__ import annotations

import sys
import types
import typing
from pathlib import Path

from .model import OBSTACLE_KINDS, Agent, Area, Color, Exit, Field, Group, Motion, Obstacle, Placement, Response, Source, Spread, Stage, World
from .schema import schema_fields

BEGIN, END = "<!-- fields:begin -->", "<!-- fields:end -->"

SECTIONS = [("[world]", World), ("[world.environment_placement]", Placement), ("[field]", Field), ("[response]", Response), ("[[agents]]", Agent), ("[[groups]]", Group), ("[[sources]]", Source), ("area (of a group, a source, an exit or a stage)", Area), ("[[exits]]", Exit), ("[[stages]]", Stage),
            ("[[obstacles]] (every type)", Obstacle)] + [
    (f'[[obstacles]] type = "{kind}"', cls) for kind, cls in OBSTACLE_KINDS.items()] + [("motion (of an obstacle)", Motion)]


def render() -> str:
    parts = []
    common = set(schema_fields(Obstacle))
    for title, cls in SECTIONS:
        skip = common if cls in OBSTACLE_KINDS.values() else set()
        rows = ["| field | type | unit | default | meaning |", "| --- | --- | --- | --- | --- |"]
        for name, (hint, meta, required) in schema_fields(cls).items():
            if name in skip:
                continue
            default = "required" if required else _default(cls, name)
            rows.append(f"| `{name}` | {_type(hint)} | {meta['unit'] or '-'} | {default} | {meta['doc'].replace('|', chr(92) + '|')}{_range(meta)} |")
        parts.append(f"### {title}\n\n" + "\n".join(rows))
    return "\n\n".join(parts)


def _default(cls, name) -> str:
    field = cls.__dataclass_fields__[name]
    value = field.default
    if value is None:
        return "none"
    if isinstance(value, Placement):
        return "below"
    if isinstance(value, Spread):
        return _spread(value)
    if field.metadata.get("unit") == "deg":
        return f"`{value:g}`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, tuple):
        return "`[]`" if not value else f"`[{', '.join(f'{v:g}' for v in value)}]`"
    if isinstance(value, str):
        return f'`"{value}"`' if value else "file stem"
    return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"


def _type(hint) -> str:
    if hint is Color:
        return "colour"
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Literal:
        return " \\| ".join(f'`"{a}"`' for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type(a) for a in args if a is not type(None))
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {_type(args[0])}"
        if all(typing.get_origin(a) is tuple for a in args):
            return f"{len(args)} points"
        return "vector" if args == (float, float, float) else f"{len(args)} numbers"
    if isinstance(hint, type) and issubclass(hint, Obstacle):
        return "obstacle"
    if hint in (Motion, Placement, Area):
        return "table"
    if hint is Spread:
        return "distribution"
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(hint, getattr(hint, "__name__", str(hint)))


def _spread(spread: Spread) -> str:
    if spread.mean is None:
        return f"`{spread.low:g}`" if spread.low == spread.high else f"`[{spread.low:g}, {spread.high:g}]`"
    return f"`{{mean = {spread.mean:g}, sd = {spread.sd:g}, min = {spread.low:g}, max = {spread.high:g}}}`"


def _range(meta) -> str:
    words = [f"{op} {meta[key]:g}" for key, op in (("gt", ">"), ("ge", ">="), ("le", "<=")) if meta.get(key) is not None]
    return f" ({', '.join(words)})" if words else ""


def update(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(f"{head}{BEGIN}\n{render()}\n{END}{tail}", encoding="utf-8")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m vrmlgen.scenario.reference docs/scenario.md  (rewrites its field reference)")
    update(Path(sys.argv[1]))
