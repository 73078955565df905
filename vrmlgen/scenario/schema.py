"""Validate plain data (parsed TOML/JSON/YAML) against the model's dataclasses.

The dataclass type hints and `spec` metadata are the schema; errors name the field path and what
was expected; unknown keys get a "did you mean".
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from functools import cache

from ..errors import ScenarioError, shown
from .model import NUMBER_LIMIT, OBSTACLE_KINDS, Color, Obstacle, Spread

_HEX_COLOR = re.compile(r"#([0-9a-fA-F]{6})")
# what no name or text may hold: control characters, lone surrogates and Unicode non-characters
_NOT_TEXT = re.compile("[\x00-\x1f\x7f-\x9f\ud800-\udfff\ufdd0-\ufdef%s]" % "".join(chr(plane + 0xFFFE) + chr(plane + 0xFFFF) for plane in range(0, 0x110000, 0x10000)))


def build(cls, data, path: str = ""):
    """Make an instance of dataclass `cls` from a mapping, raising ScenarioError on the first fault."""
    if not isinstance(data, dict):
        raise ScenarioError(f"expected a table of fields, got {_describe(data)}", field=path or None)
    known = schema_fields(cls)
    for key in data:
        if key not in known:
            hint = difflib.get_close_matches(key, list(known), n=1, cutoff=0.6) if isinstance(key, str) else None
            suggestion = f" (did you mean '{hint[0]}'?)" if hint else f"; known: {', '.join(known)}"
            raise ScenarioError(f"unknown key {shown(key)}{suggestion}", field=_join(path, key))
    values = {}
    for name, (hint, meta, required) in known.items():
        where = _join(path, name)
        if name not in data:
            if required:
                raise ScenarioError(f"missing required field ({meta['doc'].rstrip('.')})", field=where)
            continue
        values[name] = _convert(hint, data[name], where, meta)
    return cls(**values)


@cache
def schema_fields(cls) -> dict[str, tuple[object, dict, bool]]:
    """The file fields of a dataclass: name -> (type hint, metadata, required)."""
    hints = typing.get_type_hints(cls)
    return {
        f.name: (hints[f.name], f.metadata, f.default is dataclasses.MISSING)
        for f in dataclasses.fields(cls)
        if "doc" in f.metadata
    }


def _convert(hint, value, where: str, meta):
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        listed = isinstance(value, (list, tuple)) and next((a for a in options if typing.get_origin(a) is tuple), None)
        return None if value is None else _convert(listed or options[0], value, where, meta)
    if origin is typing.Literal:
        if not isinstance(value, str) or value not in args:
            hint_ = difflib.get_close_matches(value, [str(a) for a in args], n=1) if isinstance(value, str) else None
            extra = f" (did you mean '{hint_[0]}'?)" if hint_ else ""
            raise ScenarioError(f"expected one of {', '.join(map(repr, args))}, got {shown(value)}{extra}", field=where)
        return value
    if hint is Obstacle:
        return _obstacle(value, where)
    if hint is Color:
        return _color(value, where)
    if hint is Spread:
        return _spread(value, where, meta)
    if dataclasses.is_dataclass(hint):
        return build(hint, value, where)
    if origin is tuple:
        return _sequence(args, value, where, meta)
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"expected true or false, got {_describe(value)}", field=where)
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"expected a whole number, got {_describe(value)}", field=where)
        return _bounded(value, where, meta)
    if hint is float:
        return _number(value, where, meta)
    if hint is str:
        if not isinstance(value, str) or not value.strip():
            raise ScenarioError(f"expected a non-empty string, got {_describe(value)}", field=where)
        if _NOT_TEXT.search(value):
            raise ScenarioError(f"expected text without control characters, lone surrogates or non-characters, got {shown(value)}", field=where)
        return value
    raise TypeError(f"schema cannot convert {hint!r}")  # a model defect, never user input


def _color(value, where):
    if isinstance(value, str):
        match = _HEX_COLOR.fullmatch(value.strip())
        if match:
            return tuple(int(match[1][i : i + 2], 16) / 255 for i in (0, 2, 4))
    elif isinstance(value, (list, tuple)) and len(value) == 3:
        rgb = tuple(_number(c, f"{where}[{i}]", {}) for i, c in enumerate(value))
        if all(0 <= c <= 1 for c in rgb):
            return rgb
    raise ScenarioError(f"expected a colour '#rrggbb' or [r, g, b] with components in 0..1, got {shown(value)}", field=where)


NORMAL_KEYS = ("mean", "sd", "min", "max")


def _spread(value, where, meta):
    """A number (fixed), `[low, high]` (uniform) or `{mean, sd, min, max}` (normal, truncated; the
    bounds default to mean -/+ 3 sd): each bound within the field's range."""
    if isinstance(value, dict):
        unknown = [k for k in value if k not in NORMAL_KEYS]
        if unknown:
            raise ScenarioError(f"unknown key {shown(unknown[0])}; a normal distribution has {', '.join(NORMAL_KEYS)}", field=_join(where, unknown[0]))
        for key in ("mean", "sd"):
            if key not in value:
                raise ScenarioError(f"a normal distribution needs `{key}`", field=_join(where, key))
        mean = _number(value["mean"], _join(where, "mean"), meta)
        sd = _number(value["sd"], _join(where, "sd"), {"ge": 0})
        spread = Spread(*(_bound(value, key, mean + side * 3 * sd, _join(where, key), meta) for key, side in (("min", -1), ("max", 1))), mean, sd)
    elif isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise ScenarioError(f"expected a range [low, high] of 2 numbers, got {len(value)} items", field=where)
        spread = Spread(*(_number(v, f"{where}[{i}]", meta) for i, v in enumerate(value)))
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        fixed = _number(value, where, meta)
        spread = Spread(fixed, fixed)
    else:
        raise ScenarioError(f"expected a number, a range [low, high] or a table {{mean, sd, min, max}}, got {_describe(value)}", field=where)
    if spread.low > spread.high:
        raise ScenarioError(f"expected low <= high, got {spread.low:g} > {spread.high:g}", field=where)
    if spread.mean is not None and not spread.low <= spread.mean <= spread.high:
        raise ScenarioError(f"expected the mean {spread.mean:g} within min..max {spread.low:g}..{spread.high:g}", field=where)
    return spread


def _bound(value: dict, key: str, default: float, where: str, meta) -> float:
    """A normal distribution's `min` or `max`: given, or its default `mean -/+ 3 sd` within the field's range."""
    if key in value:
        return _number(value[key], where, meta)
    try:
        return _bounded(default, where, meta)
    except ScenarioError as error:
        raise ScenarioError(f"{error.reason.split(', got')[0]}, got mean {'-' if key == 'min' else '+'} 3 sd = {default:.3g} (the default of `{key}`): give `{key}`", field=where) from None


def _sequence(args, value, where, meta):
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"expected a list, got {_describe(value)}", field=where)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(args[0], item, f"{where}[{i}]", meta) for i, item in enumerate(value))
    if len(value) != len(args):
        raise ScenarioError(f"expected a list of {len(args)} numbers, got {len(value)} items", field=where)
    return tuple(_convert(a, item, f"{where}[{i}]", meta) for i, (a, item) in enumerate(zip(args, value)))


def _number(value, where, meta):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"expected a number, got {_describe(value)}", field=where)
    if not (isinstance(value, int) or math.isfinite(value)):
        raise ScenarioError(f"expected a finite number, got {value}", field=where)
    if not -NUMBER_LIMIT <= value <= NUMBER_LIMIT:
        raise ScenarioError(f"expected a number of magnitude at most {NUMBER_LIMIT:g}, got {shown(value, 24)}", field=where)
    value = _bounded(float(value), where, meta)
    return math.radians(value) if meta.get("unit") == "deg" else value


def _bounded(value, where, meta):
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    for key, ok, words in (("gt", value.__gt__, "greater than"), ("ge", value.__ge__, "at least"), ("le", value.__le__, "at most")):
        limit = meta.get(key)
        if limit is not None and not ok(limit):
            raise ScenarioError(f"expected a number {words} {limit}{unit}, got {value}", field=where)
    return value


def _obstacle(value, where):
    if not isinstance(value, dict):
        raise ScenarioError(f"expected a table of fields, got {_describe(value)}", field=where)
    kind = value.get("type")
    if not isinstance(kind, str) or kind not in OBSTACLE_KINDS:
        hint = difflib.get_close_matches(kind, list(OBSTACLE_KINDS), n=1) if isinstance(kind, str) else None
        extra = f" (did you mean '{hint[0]}'?)" if hint else ""
        got = "nothing" if kind is None else shown(kind)
        raise ScenarioError(f"expected a type among {', '.join(OBSTACLE_KINDS)}, got {got}{extra}", field=_join(where, "type"))
    return build(OBSTACLE_KINDS[kind], {k: v for k, v in value.items() if k != "type"}, where)


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def _describe(value) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "a list"
    return f"{type(value).__name__} {shown(value)}"
