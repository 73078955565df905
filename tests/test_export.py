"""Exported worlds: valid to the X3D schema and to Castle's parser, deterministic, escaped, reduced."""

import gzip
import math
import re

import numpy as np
import pytest
from lxml import etree, html

import vrmlgen
from vrmlgen import ExportError
from vrmlgen.writers import export, render
from vrmlgen.writers.numbers import join
from vrmlgen.world import palette
from vrmlgen.world.names import Namer, identifier

from .support import EXAMPLES, run_cli
from .validators import castle_messages, xsd_errors

NASTY = 'A"1 ]]> </script><b>\\x & \'next\' \u00e9\U0001f600'


@pytest.fixture(scope="module")
def fig10():
    scenario = vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml")
    return scenario, vrmlgen.simulate(scenario)


@pytest.fixture(scope="module")
def worlds(fig10, tmp_path_factory):
    out = tmp_path_factory.mktemp("worlds")
    scenario, result = fig10
    files = {}
    for colors in ("baked", "live"):
        world = vrmlgen.build_world(scenario, result, colors=colors)
        for ext in ("wrl", "x3d", "x3dv", "wrz", "x3dz", "x3dvz", "html", "xite.html"):
            files[colors, ext] = export(world, out / f"fig10_{colors}.{ext}")
        files[colors, "x3d33"] = out / f"fig10_{colors}_33.x3d"
        files[colors, "x3d33"].write_text(render(world, "w.x3d", version="3.3"))
    return files


@pytest.mark.parametrize("colors", ["baked", "live"])
@pytest.mark.parametrize("ext", ["x3d", "x3d33"])
def test_x3d_validates_against_the_web3d_schema(worlds, colors, ext):
    assert xsd_errors(worlds[colors, ext]) == []


@pytest.mark.parametrize("colors", ["baked", "live"])
@pytest.mark.parametrize("ext", ["wrl", "x3d", "x3dv", "wrz", "x3dz", "x3dvz"])
def test_castle_parses_without_any_warning(worlds, colors, ext):
    code, stderr = castle_messages(worlds[colors, ext])
    assert (code, stderr) == (0, "")


@pytest.mark.parametrize("ext", ["wrz", "x3dz", "x3dvz"])
def test_gzip_formats_hold_their_encoding(worlds, ext, tmp_path):
    packed = worlds["baked", ext].read_bytes()
    assert packed[:2] == b"\x1f\x8b" and gzip.decompress(packed) == worlds["baked", ext[:-1].replace("wr", "wrl")].read_bytes()
    broken = tmp_path / f"broken.{ext}"  # Castle reads what is inside: a broken world in it makes it speak
    broken.write_bytes(gzip.compress(gzip.decompress(packed).replace(b"A1_POS", b"A1_PQS", 1)))
    assert castle_messages(broken)[1] != ""


def test_castle_reports_a_broken_world(tmp_path, worlds):
    """The check above can fail: a ROUTE to a missing field makes tovrmlx3d speak."""
    broken = tmp_path / "broken.wrl"
    broken.write_text(worlds["baked", "wrl"].read_text().replace("TO A1.set_translation", "TO A1.set_translaton"))
    assert castle_messages(broken)[1] != ""


def test_same_input_same_bytes(fig10, worlds, tmp_path):
    scenario, result = fig10
    world = vrmlgen.build_world(scenario, result)
    for ext in ("wrl", "x3d", "wrz", "x3dz", "html", "xite.html"):
        assert export(world, tmp_path / f"again.{ext}").read_bytes() == worlds["baked", ext].read_bytes()


def test_worlds_name_every_agent_and_obstacle(worlds):
    doc = etree.parse(str(worlds["baked", "x3d"]))
    defs = doc.xpath("//@DEF")
    assert len(defs) == len(set(defs))
    for name in ("A1", "B1", "C1", "D1", "Rock1", "Block1", "Patrol1"):
        assert doc.xpath(f"//Transform[@DEF='{name}']")
    for suffix in ("POS", "ROT", "COL"):
        assert doc.xpath(f"//*[@DEF='A1_{suffix}']")
    routes = {(r.get("fromNode"), r.get("toNode"), r.get("toField")) for r in doc.xpath("//ROUTE")}
    assert ("A1_POS", "A1", "set_translation") in routes and ("A1_COL", "A1_MAT", "set_diffuseColor") in routes
    assert ("Patrol1_POS", "Patrol1", "set_translation") in routes
    clock = doc.xpath("//TimeSensor[@DEF='CLOCK']")[0]
    assert float(clock.get("cycleInterval")) == 60 and clock.get("loop") == "true"
    assert doc.getroot().get("profile") == "Immersive" and doc.getroot().get("version") == "4.0"


def test_position_keys_play_back_the_trajectory_within_tolerance(fig10, worlds):
    scenario, result = fig10
    doc = etree.parse(str(worlds["baked", "x3d"]))
    for a, name in enumerate(result.agent_names):
        node = doc.xpath(f"//PositionInterpolator[@DEF='{name}_POS']")[0]
        key = np.array(node.get("key").split(), float)
        value = np.array(node.get("keyValue").replace(",", " ").split(), float).reshape(-1, 3)
        assert len(key) < len(result.times) / 5
        fraction = result.times / result.times[-1]
        played = np.column_stack([np.interp(fraction, key, value[:, k]) for k in range(3)])
        assert np.abs(played - result.positions[:, a]).max() <= 1e-3 + 1e-4  # tolerance + 4-decimal rounding


def test_colour_keys_switch_exactly_at_the_events(fig10, worlds):
    scenario, result = fig10
    doc = etree.parse(str(worlds["baked", "x3d"]))
    node = doc.xpath("//ColorInterpolator[@DEF='A1_COL']")[0]
    key = np.array(node.get("key").split(), float)
    values = np.array(node.get("keyValue").replace(",", " ").split(), float).reshape(-1, 3)
    # A1's detections (Rock1, D1, Block1) start and end at distinct times: each is one colour switch
    events = {round(e.time, 4) for e in result.events if e.agent == "A1" and e.kind.startswith("detect")}
    assert {round(t, 4) for t in key[1:-1:2] * result.times[-1]} == events
    assert (np.diff(key) >= 0).all() and (key[1:-1:2] == key[2:-1:2]).all()  # paired keys: a switch, not a fade
    assert tuple(values[0]) == pytest.approx(scenario.agents[0].color, abs=1e-4)
    assert any(tuple(v) == pytest.approx(scenario.response.ssd_color, abs=1e-4) for v in values)
    assert any(tuple(v) == pytest.approx(scenario.response.spd_color, abs=1e-4) for v in values)
    assert any(tuple(v) == pytest.approx(palette.detection_colors(scenario)[2], abs=1e-4) for v in values)  # while A1 sees D1


def test_detection_states_by_hand(fig10):
    """The run's events: A1 detects Rock1 (SSD) 8.55-11.15 s, D1 (another agent) 14.2-15.15 s and
    Block1 (SPD) 28.05-31.9 s; D1 sees A1 over the same 14.2-15.15 s. The states switch on the
    frames of the events (an end's frame no longer detects)."""
    scenario, result = fig10
    events = [(e.time, e.other, e.kind) for e in result.events if e.agent == "A1" and e.kind.startswith("detect")]
    assert events == [(8.55, "Rock1", "detect_start"), (11.15, "Rock1", "detect_end"), (14.2, "D1", "detect_start"),
                      (15.15, "D1", "detect_end"), (28.05, "Block1", "detect_start"), (31.9, "Block1", "detect_end")]
    states = palette.detection_states(result)
    frame = lambda t: int(np.searchsorted(result.times, t))  # noqa: E731
    times = (8.5, 8.55, 11.1, 11.15, 14.15, 14.2, 15.1, 15.15, 30.0)
    assert [int(states[frame(t), 0]) for t in times] == [palette.OWN, palette.SSD, palette.SSD, palette.OWN, palette.OWN, palette.AGENT,
                                                         palette.AGENT, palette.OWN, palette.SPD]
    d1 = [a.name for a in scenario.agents].index("D1")
    assert [int(states[frame(t), d1]) for t in (14.15, 14.2, 15.1, 15.15)] == [palette.OWN, palette.AGENT, palette.AGENT, palette.OWN]
    assert not (states == palette.AGENT)[~result.ssd_detect].any()  # seeing an agent is an SSD detection
    agent = palette.detection_colors(scenario)[2]
    assert palette.delta_e(agent, scenario.agents[d1].color) >= palette.MIN_DELTA_E  # D1 is orange: the agent colour is another


def test_without_the_agent_response_a_body_keeps_its_colour_while_it_sees_another(fig10):
    """`response.agents = false`: A1 seeing D1 (14.2-15.15 s) stays in its own colour, its SSD of
    Rock1 and SPD of Block1 still show; the live script is given no other agent to detect."""
    import dataclasses

    scenario, result = fig10
    states = palette.detection_states(result, agents_too=False)
    frame = lambda t: int(np.searchsorted(result.times, t))  # noqa: E731
    assert [int(states[frame(t), 0]) for t in (8.5, 8.55, 11.15, 14.2, 15.1, 30.0)] == [palette.OWN, palette.SSD, palette.OWN, palette.OWN, palette.OWN, palette.SPD]
    fed = {}
    for agents in (True, False):
        world = vrmlgen.build_world(dataclasses.replace(scenario, response=dataclasses.replace(scenario.response, agents=agents)), result, colors="live")
        tree = etree.fromstring(render(world, "w.x3d").encode(), etree.XMLParser(no_network=True))
        fed[agents] = set(tree.xpath("//ROUTE[@toNode='A1_SCRIPT']/@fromNode"))
    assert fed[True] - fed[False] == {"B1_POS", "C1_POS", "D1_POS"} and "A1_POS" in fed[False]


def test_reduced_files_are_a_tenth_of_unreduced(fig10, tmp_path):
    scenario, result = fig10
    full = render(vrmlgen.build_world(scenario, result, position_tolerance=0, heading_tolerance=0), "w.x3d")
    reduced = render(vrmlgen.build_world(scenario, result), "w.x3d")
    assert len(reduced) * 10 <= len(full)


def test_stats_count_keys_before_and_after(fig10):
    world = vrmlgen.build_world(*fig10)
    before, after = world.stats["position_keys"]
    assert before == 5 * 1201 and 0 < after < before / 10  # four agents and one dynamic obstacle


def test_numbers_format():
    assert join([1.5, -0.00001, 2, -3.25, 100.0001, 0.1, -10, 0], 4) == "1.5, 0, 2, -3.25, 100.0001, 0.1, -10, 0"
    assert join([[1, 2, 3], [4.5, -6, 7e-5]], 4) == "1 2 3, 4.5 -6 0.0001"
    assert join([0.99999, -0.00004, 12345678.9], 4) == "1, 0, 12345678.9"
    values = np.random.default_rng(1).uniform(-1000, 1000, 5000)
    parsed = np.array(join(values, 4).split(", "), float)
    assert np.abs(parsed - values).max() <= 5e-5 + 1e-9
    assert not re.search(r"-0(?![.\d])|e", join(values, 4))
    with pytest.raises(ExportError):
        join([math.nan], 3)


def test_identifiers_and_unique_names():
    assert identifier("A1") == "A1" and identifier("3 cars") == "_3_cars" and identifier('a"b]]>') == "a_b___"
    namer = Namer(["CLOCK"])
    assert [namer.base(n) for n in ("CLOCK", "A", "A", "A_POS", "x-y", "x_y")] == ["CLOCK_2", "A", "A_2", "A_POS_2", "x_y", "x_y_2"]  # A_POS is A's interpolator
    # a name whose suffixed names are taken moves aside
    assert Namer(["B_POS"]).base("B") == "B_2"
    # the crowd pages' InstancedShapes and Materials are nobody's name; names like them otherwise are
    assert [Namer().base(n) for n in ("CROWD_0", "CROWD_12_MAT", "CROWD_x", "CROWD")] == ["CROWD_0_2", "CROWD_12_MAT_2", "CROWD_x", "CROWD"]


@pytest.fixture(scope="module")
def nasty(tmp_path_factory):
    """A scenario whose names and title hold quotes, CDATA and script terminators, a backslash and
    characters beyond ASCII."""
    folder = tmp_path_factory.mktemp("nasty")
    text = (EXAMPLES / "ssd_demo.toml").read_text().replace('name = "Blue"', f"name = '''{NASTY}'''")
    text = text.replace("[world]", f"[world]\nname = '''{NASTY} world'''")
    path = folder / "nasty.toml"
    path.write_text(text, encoding="utf-8")
    scenario = vrmlgen.load_scenario(path)
    result = vrmlgen.simulate(scenario)
    files = {}
    for colors in ("baked", "live"):
        world = vrmlgen.build_world(scenario, result, colors=colors)
        for ext in ("wrl", "x3d", "html", "xite.html"):
            files[colors, ext] = export(world, folder / f"{colors}.{ext}")
    return files


@pytest.mark.parametrize("colors", ["baked", "live"])
def test_user_text_cannot_break_any_file(nasty, colors):
    assert xsd_errors(nasty[colors, "x3d"]) == []
    assert castle_messages(nasty[colors, "wrl"]) == (0, "")
    assert castle_messages(nasty[colors, "x3d"]) == (0, "")
    doc = etree.parse(str(nasty[colors, "x3d"]))
    assert doc.xpath("//WorldInfo/@title")[0] == NASTY + " world"
    for ext in ("html", "xite.html"):
        page = html.fromstring(nasty[colors, ext].read_bytes())
        assert page.findtext(".//title") == NASTY + " world"
        scripts = page.xpath("//script")
        assert len(scripts) == 2 and all(s.get("type") is None for s in scripts)  # the viewer and the player


def test_pages_without_scripting_bake_the_live_colours(fig10, worlds):
    _, result = fig10
    detecting = (result.spd_detect | result.ssd_detect).any(axis=0)  # an agent that never detects keeps its colour
    assert detecting.sum() == 3
    page = html.fromstring(worlds["live", "html"].read_bytes())
    assert not page.xpath("//script[not(@src)]//field") and len(page.xpath("//colorinterpolator")) == detecting.sum()
    routes = {(r.get("fromnode"), r.get("tonode")) for r in page.xpath("//route")}
    assert ("A1_COL", "A1_MAT") in routes and not [r for r in routes if "SCRIPT" in r[0] + r[1]]
    live = etree.parse(str(worlds["live", "x3d"]))
    assert not live.xpath("//ColorInterpolator") and live.xpath("//Script[@DEF='A1_SCRIPT']")


def test_unknown_ending_lists_the_known_ones(fig10, tmp_path):
    world = vrmlgen.build_world(*fig10)
    with pytest.raises(ExportError, match=r"unknown file ending; known: \.wrl, \.x3d, \.x3dv, \.wrz, \.x3dz, \.x3dvz, \.html, \.xite\.html"):
        export(world, tmp_path / "w.obj")
    assert not (tmp_path / "w.obj").exists()


def test_cli_export_writes_the_formats_and_reports_keys(tmp_path):
    out = tmp_path / "out"
    done = run_cli("export", EXAMPLES / "paper_fig10.toml", "--out", out, "--format", "wrl,x3d,html")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["paper_fig10.html", "paper_fig10.wrl", "paper_fig10.x3d"]
    assert re.search(r"position keys: 6005 -> \d+", done.stdout)
    bad = run_cli("export", EXAMPLES / "paper_fig10.toml", "--out", tmp_path / "bad", "--format", "wrl,obj")
    assert bad.returncode == 2 and bad.stderr == "vrmlgen: error: --format: expected some of wrl, x3d, x3dv, wrz, x3dz, x3dvz, html, xite, got 'wrl,obj'\n"
    assert not (tmp_path / "bad").exists()


def test_cli_export_from_a_saved_result(tmp_path):
    assert run_cli("simulate", EXAMPLES / "ssd_demo.toml", "--out", tmp_path).returncode == 0
    direct = run_cli("export", EXAMPLES / "ssd_demo.toml", "--out", tmp_path / "a", "--format", "x3d")
    saved = run_cli("export", EXAMPLES / "ssd_demo.toml", "--out", tmp_path / "b", "--format", "x3d", "--result", tmp_path / "ssd_demo.npz")
    assert direct.returncode == saved.returncode == 0
    assert (tmp_path / "a" / "ssd_demo.x3d").read_bytes() == (tmp_path / "b" / "ssd_demo.x3d").read_bytes()
    wrong = run_cli("export", EXAMPLES / "spd_demo.toml", "--out", tmp_path / "c", "--result", tmp_path / "ssd_demo.npz")
    assert wrong.returncode == 2 and "is a run of scenario 'ssd_demo', not of 'spd_demo'" in wrong.stderr


@pytest.mark.parametrize("example", ["corridor", "doorway", "evacuation", "u_trap", "city_blocks"])
def test_the_real_world_examples_export_valid_worlds(tmp_path, example):
    """The examples of walls, doors, crowds and city blocks export like the paper's: X3D valid against
    the Web3D schema, VRML97 and X3D read by Castle without a message."""
    done = run_cli("export", EXAMPLES / f"{example}.toml", "--out", tmp_path, "--format", "wrl,x3d")
    assert done.returncode == 0, done.stderr
    assert xsd_errors(tmp_path / f"{example}.x3d") == []
    for ext in ("wrl", "x3d"):
        assert castle_messages(tmp_path / f"{example}.{ext}") == (0, "")
