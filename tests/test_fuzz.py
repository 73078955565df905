"""The boundary's contract under fuzzing: scenario files (TOML, JSON, YAML) mutated by hypothesis
are either refused (exit 2, one printable line, nothing written) or exported to valid files.

VRMLGEN_FUZZ_EXAMPLES sets the number of examples (default 200 a run)."""

import json
import math
import os

import pytest
import tomli_w
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from lxml import etree

from vrmlgen.cli import main

from .validators import castle_messages, xsd_errors

BASE = {
    "world": {"name": "fuzz", "duration": 1.0, "time_step": 0.1, "ground": [20.0, 20.0], "seed": 1},
    "field": {"jitter": 0.0, "arrival_tolerance": 0.05},
    "agents": [
        {"name": "A", "start": [-3.0, 0.5, 0.0], "goal": [3.0, 0.5, 0.0], "radius": 0.5, "max_speed": 1.0, "sensor_radius": 2.0},
        {"name": "B", "start": [3.0, 0.5, 1.5], "goal": [-3.0, 0.5, 1.5], "shape": "cylinder", "color": "#ff8000"},
    ],
    "obstacles": [
        {"type": "box", "name": "Box", "center": [0.0, 1.0, 4.0], "size": [1.0, 2.0, 1.0], "yaw": 30.0},
        {"type": "sphere", "name": "Ball", "center": [0.0, 0.5, -4.0], "radius": 0.7,
         "motion": {"waypoints": [[2.0, 0.5, -4.0]], "speed": 1.0, "mode": "pingpong"}},
        {"type": "wall", "name": "Wall", "start": [-8.0, 0.0, 7.0], "end": [8.0, 0.0, 7.0]},
    ],
}


def _leaves(node, path=()):
    """Every path into BASE (tables, lists and values), for mutations to replace."""
    yield path
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        yield from _leaves(child, (*path, key))


PATHS = list(_leaves(BASE))[1:]

NAUGHTY_TEXT = ["DEF", "ROUTE", "TRUE", "field", "\ud800", "\uffff", "A\nB", "\x1b[31m", "a,b", '"q"', "=HYPERLINK(1)", "]]>",
                "</script>", "x" * 300, "", " ", "box", "sphere", "ground", "baked", "é家😀"]
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-324, 5e-7, 1e-3, 1e6, 1e6 + 1, 1e300, 1e308, 10**400, -(10**30), 2**63]),
    st.integers(min_value=-(10**20), max_value=10**20),
)
VALUES = st.deferred(lambda: st.one_of(
    NUMBERS,
    st.sampled_from(NAUGHTY_TEXT),
    st.text(max_size=12),
    st.booleans(),
    st.none(),
    st.lists(NUMBERS, max_size=4),
    st.dictionaries(st.sampled_from(["type", "name", "x", "center", "waypoints"]), VALUES, max_size=2),
))


def _like(value):
    """Values to put in `value`'s place: mostly of its kind and plausible, often hostile."""
    if isinstance(value, bool):
        plausible = st.booleans()
    elif isinstance(value, (int, float)):
        plausible = st.one_of(st.floats(-60, 60), st.sampled_from([0.5, 2.0, 10.0, 0.01]).map(lambda f: value * f))
    elif isinstance(value, str):
        plausible = st.one_of(st.text(min_size=1, max_size=12), st.sampled_from(NAUGHTY_TEXT))
    else:
        plausible = VALUES
    return st.one_of(plausible, plausible, VALUES)


@st.composite
def mutated(draw):
    data = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        node = data
        try:
            for key in path[:-1]:
                node = node[key]
            if draw(st.integers(0, 9)) or not isinstance(node, dict):  # now and then an unknown key instead
                node[path[-1]] = draw(_like(node[path[-1]]))
            else:
                node[draw(st.sampled_from(["extra", "radiuss", "\x1b"]))] = draw(VALUES)
        except (KeyError, IndexError, TypeError):  # an earlier mutation replaced a parent
            pass
    return data, draw(st.sampled_from(["toml", "json", "yaml"]))


def _write(path, data, kind) -> bool:
    """Write `data` as `kind`; False where that format cannot hold it (TOML has no null, ...)."""
    try:
        if kind == "json":
            text = json.dumps(data)  # ASCII with \\u escapes: lone surrogates and NaN travel as JSON allows
        elif kind == "yaml":
            text = yaml.safe_dump(data, allow_unicode=False)
        else:
            text = tomli_w.dumps(data)
    except (TypeError, ValueError, OverflowError, yaml.YAMLError):
        return False
    path.write_bytes(text.encode("utf-8", "surrogatepass"))  # a surrogate in TOML makes a file that is not UTF-8
    return True


@settings(max_examples=int(os.environ.get("VRMLGEN_FUZZ_EXAMPLES", 200)), deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated())
def test_mutated_scenarios_are_refused_in_one_line_or_exported_valid(tmp_path_factory, capsys, case):
    data, kind = case
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / f"scenario.{kind}"
    if not _write(path, data, kind):
        event(f"{kind} cannot hold it")
        return
    out = folder / "out"
    code = main(["export", str(path), "--out", str(out), "--format", "wrl,x3d", "--quiet", "--tolerance", "0.01"])
    err = capsys.readouterr().err
    event(f"{kind}: exit {code}")
    if code == 2:
        assert err.startswith("vrmlgen: error: ") and err.count("\n") == 1 and err[:-1].isprintable(), err
        assert len(err) <= 520 and not out.exists()
        return
    assert code == 0, err
    made = sorted(p.name for p in out.iterdir())
    assert len(made) == 2 and not [n for n in made if n.startswith(".")], made
    x3d = next(out.glob("*.x3d"))
    assert xsd_errors(x3d) == []
    numbers = [float(v) for e in etree.parse(str(x3d)).iter() for name in ("keyValue", "translation", "size", "radius")
               if e.get(name) for v in e.get(name).replace(",", " ").split()]
    assert all(math.isfinite(v) and abs(v) < 1e12 for v in numbers)
    code, messages = castle_messages(next(out.glob("*.wrl")))
    assert code == 0 and not messages.strip(), messages


@pytest.mark.parametrize("kind", ["toml", "json", "yaml"])
def test_the_unmutated_base_exports_in_every_format(tmp_path, kind):
    path = tmp_path / f"base.{kind}"
    assert _write(path, BASE, kind)
    assert main(["export", str(path), "--out", str(tmp_path / "out"), "--format", "wrl,x3d", "--quiet"]) == 0
