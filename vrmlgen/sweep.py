"""Parameter sweeps: `--set PATH=V1,V2,...` grids over a scenario's raw data, and their metrics tables.

A path is dotted into the file's data: table keys, list indices (`agents.0`), item names
(`obstacles.Rock1`) or `*` for every item. Values parse as TOML values (numbers, booleans, strings,
arrays); a bare word that is not TOML is a string. Every variant is validated like a file, so a bad
value's error names the field.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .batch import Input, sha256_file
from .errors import ScenarioError
from .scenario.load import from_dict, read_data

# every repulsion off: the paper's Fig. 13b
WITHOUT_FIELD = (("field.agents_repel", False), ("obstacles.*.repulsive", False))


@dataclass(frozen=True)
class Setting:
    path: str
    values: tuple

    @property
    def key(self) -> str:
        """The short name in variant names and table columns: the last named segment of the path."""
        return next(s for s in reversed(self.path.split(".")) if s != "*" and not s.isdigit())


def parse_setting(text: str) -> Setting:
    """`PATH=V1,V2,...` as a Setting; ScenarioError naming the argument when malformed."""
    path, sep, values = (part.strip() for part in text.partition("="))
    segments = path.split(".")
    if not sep or not values or "" in segments or all(s == "*" or s.isdigit() for s in segments):
        raise ScenarioError("expected PATH=VALUE[,VALUE...] with a dotted PATH such as obstacles.*.repulsion", field=f"--set {text}")
    return Setting(path, tuple(parse_values(values)))


def parse_values(text: str) -> list:
    """Comma-separated TOML values (commas inside quotes or brackets belong to the value); an item
    that is not TOML is a string."""
    return [_value(item.strip()) for item in _split(text)]


def _split(text: str) -> list[str]:
    items, start, depth, quote = [], 0, 0, None
    for k, char in enumerate(text):
        if quote:
            quote = None if char == quote and text[k - 1] != "\\" else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            items.append(text[start:k])
            start = k + 1
    return items + [text[start:]]


def _value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def assign(data: dict, path: str, value) -> None:
    """Set `path` in raw scenario data (in place), creating missing tables on the way; ScenarioError
    (field: the path) when a segment leads nowhere or `*` matches nothing."""
    segments = path.split(".")
    nodes = [data]
    for depth, segment in enumerate(segments[:-1]):
        for node in nodes:
            if isinstance(node, dict) and segment != "*":
                node.setdefault(segment, {})
        nodes = [node[key] for node in nodes for key in _keys(node, segment, ".".join(segments[:depth]), path)]
    targets = [(node, key) for node in nodes for key in _keys(node, segments[-1], ".".join(segments[:-1]), path)]
    if not targets:
        raise ScenarioError(f"matches nothing: '{'.'.join(segments[:-1])}' selects no item", field=path)
    for node, key in targets:
        node[key] = copy.deepcopy(value)


def _keys(node, segment: str, where: str, path: str):
    """The keys of `node` (found at `where`) that `segment` selects."""
    if isinstance(node, list):
        if segment == "*":
            return range(len(node))
        if segment.isdigit():
            if int(segment) >= len(node):
                raise ScenarioError(f"expected an index below {len(node)}: '{where}' has {len(node)} items", field=path)
            return [int(segment)]
        named = [k for k, item in enumerate(node) if isinstance(item, dict) and item.get("name") == segment]
        if not named:
            names = ", ".join(str(item.get("name")) for item in node if isinstance(item, dict))
            raise ScenarioError(f"no item named '{segment}' in '{where}' (names: {names or 'none'})", field=path)
        return named
    if isinstance(node, dict):
        return list(node) if segment == "*" else [segment]
    raise ScenarioError(f"cannot go into '{where}': it holds {type(node).__name__} {node!r}, not a table or list", field=path)


def variants(path: Path, settings: list[Setting]) -> list[Input]:
    """The grid of variants (the cartesian product of the settings, the last varying fastest), each
    validated and named `<scenario>-<key>=<value>,...`; the first fault raises ScenarioError."""
    path = Path(path)
    data = read_data(path)
    base = build(data, path).name
    digest = sha256_file(path)
    keys = [s.key if [t.key for t in settings].count(s.key) == 1 else s.path for s in settings]
    inputs = []
    for values in itertools.product(*(s.values for s in settings)):
        name = f"{base}-" + ",".join(f"{key}={show(value)}" for key, value in zip(keys, values))
        assignments = tuple((s.path, v) for s, v in zip(settings, values))
        inputs.append(Input(source=path, name=name, sha256=digest, assignments=assignments,
                            scenario=build(changed(data, path, (("world.name", name),) + assignments), path, name)))
    return inputs


def changed(data: dict, source: Path, assignments) -> dict:
    """A copy of raw scenario data with `(path, value)` assignments; errors name the file and the `--set`."""
    data = copy.deepcopy(data)
    for where, value in assignments:
        try:
            assign(data, where, value)
        except ScenarioError as error:
            raise ScenarioError(error.reason, file=str(source), field=f"--set {where}") from None
    return data


def without_field(data: dict, source: Path) -> dict:
    """The scenario with every repulsion off: agents do not repel, obstacles are not repulsive."""
    return changed(data, source, [(p, v) for p, v in WITHOUT_FIELD if not p.startswith("obstacles") or data.get("obstacles")])


def build(data: dict, source: Path, variant: str | None = None):
    """Validate raw data into a Scenario; errors name the file (and the variant)."""
    try:
        return from_dict(data, source=source)
    except ScenarioError as error:
        reason = f"{error.reason} (in variant {variant})" if variant else error.reason
        raise ScenarioError(reason, file=str(source), field=error.field) from None


def show(value) -> str:
    """A value as TOML writes it (strings bare): names variants and fills table cells."""
    return value if isinstance(value, str) else json.dumps(value)


COLUMNS = ("agent", "reached", "arrival_time", "V_norm", "path_length", "min_clearance_obstacles", "min_clearance_agents")
HEADINGS = {"arrival_time": "arrival s", "V_norm": "\\|V\\| m", "path_length": "path m", "min_clearance_obstacles": "clearance obstacles m",
            "min_clearance_agents": "clearance agents m"}


def table(entries: list[dict], settings: list[Setting]) -> list[dict]:
    """One row per agent of every finished variant: the variant, its values and the agent's key metrics."""
    rows = []
    for entry in entries:
        if entry["status"] != "ok":
            continue
        values = {s.path: show(entry["set"][s.path]) for s in settings}
        rows += [{"variant": entry["name"]} | values | {c: m[c] for c in COLUMNS} for m in entry["metrics"]]
    return rows


def to_csv(rows: list[dict], settings: list[Setting]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, ["variant", *(s.path for s in settings), *COLUMNS], lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if v is None else v for k, v in row.items()} for row in rows)
    return buffer.getvalue()


def to_markdown(rows: list[dict], settings: list[Setting], failed: list[dict]) -> str:
    head = ["variant", *(s.path for s in settings), *(HEADINGS.get(c, c) for c in COLUMNS)]
    lines = ["| " + " | ".join(f"`{h}`" if h in {s.path for s in settings} else h for h in head) + " |",
             "| " + " | ".join("---" if k < len(settings) + 2 else "---:" for k in range(len(head))) + " |"]
    for row in rows:
        cells = [row["variant"], *(row[s.path] for s in settings), row["agent"], "yes" if row["reached"] else "no"]
        cells += [_number(row[c]) for c in COLUMNS[2:]]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + [f"Failed: {e['name']}: {e['error']}" for e in failed] if failed else []
    return "\n".join(lines) + "\n"


def _number(value) -> str:
    return "-" if value is None else f"{value:.3f}"
