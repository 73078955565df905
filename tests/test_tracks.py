"""A crowd page's motion as one binary (vrmlgen/writers/tracks.py): what it holds, read back here
with numpy and zlib alone, and which pages carry it. The browser tests (test_viewers.py) check
what the pages' players show from it."""

from __future__ import annotations

import base64
import json
import re
import zlib

import numpy as np
import pytest
from lxml import html as lxml_html

import vrmlgen
from vrmlgen.scenario import from_dict
from vrmlgen.world.model import Node, Route
from vrmlgen.writers import render, tracks


def read_back(header: dict):
    """The binary as its header describes it: key table, then int32 sections."""
    data = zlib.decompress(base64.b64decode(header["data"]))
    table = np.frombuffer(data[: 8 * header["keys"]], "<f8")
    ints = np.frombuffer(data[8 * header["keys"]:], "<i4")
    n, s = sum(t[2] for t in header["linear"]), sum(t[2] for t in header["step"])
    assert len(ints) == 4 * n + 2 * s
    return table, ints[:n], ints[n:4 * n].reshape(-1, 3), ints[4 * n:4 * n + s], ints[4 * n + s:]


def test_tracks_hold_the_keys_within_half_a_quantum():
    walk = Node("PositionInterpolator", "A_POS", key=[0.0, 0.5, 1.0], keyValue=[(0.0, 0.3, 0.0), (1.23456, 0.3, -2.0), (3.0004, 0.3, -2.0)])
    colour = Node("ColorInterpolator", "A_COL", key=[0.0, 0.25, 0.25, 1.0], keyValue=[(1, 0, 0), (1, 0, 0), (0, 0, 1), (0, 0, 1)])
    header = tracks.encode([walk, colour], [Route("A_POS", "value_changed", "A", "set_translation"),
                                            Route("A_COL", "value_changed", "A_MAT", "set_diffuseColor")], tolerance=0.01)
    assert header["quantum"] == 0.001  # a tenth of the tolerance
    assert header["linear"] == [["A", "translation", 3]] and header["step"] == [["A_MAT", "diffuseColor", 4]]
    table, walk_keys, deltas, colour_keys, colours = read_back(header)
    assert table.tolist() == [0.0, 0.25, 0.5, 1.0]
    assert table[walk_keys].tolist() == [0.0, 0.5, 1.0] and table[colour_keys].tolist() == [0.0, 0.25, 0.25, 1.0]
    # each key's millimetres as the difference to the key before: 1.23456 m is 1235 mm, 3.0004 m 3000 mm
    assert deltas.tolist() == [[0, 300, 0], [1235, 0, -2000], [1765, 0, 0]]
    assert header["palette"] == [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]] and colours.tolist() == [1, 1, 0, 0]


def test_a_hidden_body_keeps_a_scale_of_one_quantum_not_zero():
    # shown 0..0.5, hidden after: 1e-4 is a tenth of the 1 mm quantum, and would round to 0
    shown = Node("PositionInterpolator", "A_VIS", key=[0.0, 0.5, 0.5, 1.0], keyValue=[(1, 1, 1), (1, 1, 1), (1e-4,) * 3, (1e-4,) * 3])
    header = tracks.encode([shown], [Route("A_VIS", "value_changed", "A", "set_scale")], tolerance=0.01)
    _, _, deltas, _, _ = read_back(header)
    assert np.cumsum(deltas, axis=0).tolist() == [[1000] * 3, [1000] * 3, [1] * 3, [1] * 3]


def crowd_world(n: int):
    agents = [{"name": f"A{k}", "start": [k * 1.5 - 200, 0.5, -5], "goal": [k * 1.5 - 200, 0.5, 5], "radius": 0.5, "sensor_radius": 0.6}
              for k in range(n)]
    agents[1]["start"][0], agents[1]["goal"][0] = -199.0, -196.0  # 1 m from A0 (sensors of 0.6 m overlap), then away
    scenario = from_dict({"world": {"duration": 2.0, "ground": [400.0, 20.0]}, "agents": agents})
    result = vrmlgen.simulate(scenario)
    return vrmlgen.build_world(scenario, result), result


@pytest.mark.parametrize("n", [3, 250])
def test_a_crowd_page_carries_its_motion_as_tracks_and_a_small_page_its_interpolators(tmp_path, n):
    world, result = crowd_world(n)
    page = render(world, tmp_path / "w.html")
    scene = lxml_html.fromstring(page.encode())
    interpolators = {e.get("def") for e in scene.iter("positioninterpolator", "colorinterpolator")}
    value = re.search(r"tracks = (null|\{.*?\});\n", page).group(1)
    if n == 3:  # as before: every interpolator a node
        assert value == "null" and interpolators == {"A0_POS", "A1_POS", "A2_POS", "A0_COL", "A1_COL"}
        return
    header = json.loads(value)
    # A0 is followed (its keys also move the follow view): its interpolator stays a node
    assert interpolators == {"A0_POS"}
    assert sorted(t[0] for t in header["linear"]) == sorted(f"A{k}" for k in range(1, n)) and {t[1] for t in header["linear"]} == {"translation"}
    assert [t[:2] for t in header["step"]] == [["A0_MAT", "diffuseColor"], ["A1_MAT", "diffuseColor"]]
    _, _, deltas, _, _ = read_back(header)
    first = [t[0] for t in header["linear"]].index("A1")
    before = sum(t[2] for t in header["linear"][:first])
    track = np.cumsum(deltas[before:before + header["linear"][first][2]], axis=0) * header["quantum"]
    assert np.linalg.norm(track[[0, -1]] - result.positions[[0, -1], 1], axis=1).max() < 0.0009  # its first and last keys are frames: off by the quantum alone
