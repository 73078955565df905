"""Sources: people released over time into an area, each let in once its spot is free, hidden
before; sources that cannot release anyone are refused in one line."""

import csv
import io

import numpy as np
import pytest
import tomli_w
from lxml import etree

from vrmlgen import ScenarioError
from vrmlgen.scenario import from_dict
from vrmlgen.sim import simulate

from .support import run_cli

HIDDEN = 1e-4  # the scale of a person outside its frames
SPOT = {"center": [0, 0], "radius": 0.26}  # holds one body of radius 0.25: the spot at its centre


def source(**fields):
    return {"name": "S", "area": {"rectangle": [-2, 2, -1, 1]}, "radius": 0.2, "max_speed": 1.0, "sensor_radius": 1.0, "goal": [6, 0, 0]} | fields


def loaded(*sources, duration=20.0, **parts):
    return from_dict({"world": {"duration": duration}, "sources": list(sources)} | parts)


@pytest.mark.parametrize("fields, times", [
    ({"rate": 2.0, "start_time": 1.0, "count": 5}, [1.0, 1.5, 2.0, 2.5, 3.0]),
    ({"rate": 2.0, "start_time": 1.0, "end_time": 4.0}, [1.0, 1.5, 2.0, 2.5, 3.0, 3.5]),  # before the end time
    ({"rate": 0.3, "end_time": 10.0}, [0.0, 10 / 3, 20 / 3]),
    ({"schedule": [[3.0, 2], [1.0, 1]]}, [1.0, 3.0, 3.0]),  # in the order of release
])
def test_a_source_releases_its_people_in_order_named_after_it(fields, times):
    people = loaded(source(**fields)).agents
    assert [a.name for a in people] == [f"S-{k:04d}" for k in range(1, len(times) + 1)]
    assert [a.start_time for a in people] == pytest.approx(times, abs=1e-12)
    assert all(-2 + 0.2 <= a.start[0] <= 2 - 0.2 and -1 + 0.2 <= a.start[2] <= 1 - 0.2 for a in people)
    # the spots are taken in turn: people released one after another enter at different spots
    assert len({a.start for a in people}) == len(people)
    assert people == loaded(source(**fields)).agents  # deterministic


def test_a_released_person_waits_until_its_spot_is_free_and_is_hidden_until_then(tmp_path):
    # B stands on the source's one spot (the centre) until 3 s, then walks east at 1 m/s (0.05 m a
    # step): it clears the spot (0.25 + 0.25 + 0.001 m from it) after 11 steps, at frame 71. S-0001,
    # released at 0.5 s, enters then and walks west.
    import vrmlgen

    blocker = {"name": "B", "start": [0, 0, 0], "goal": [5, 0, 0], "radius": 0.25, "max_speed": 1.0, "sensor_radius": 1.0, "start_time": 3.0}
    scenario = from_dict({"world": {"duration": 6.0}, "agents": [blocker],
                          "sources": [source(area=SPOT, schedule=[[0.5, 1]], radius=0.25, goal=[-5, 0, 0])]})
    assert scenario.agents[1].start == pytest.approx((0, 0, 0), abs=1e-6)
    result = simulate(scenario)
    assert result.frames.tolist() == [[0, 120], [71, 120]]
    rows = [row for row in csv.DictReader(io.StringIO(result.to_csv())) if row["name"] == "S-0001"]
    assert rows[0]["t"] == "3.55" and len(rows) == 120 - 71 + 1
    present = result.present()
    gap = np.linalg.norm(result.positions[:, 0] - result.positions[:, 1], axis=1)
    assert (gap[present[:, 1]] >= 0.5).all()
    tree = etree.parse(str(vrmlgen.export(vrmlgen.build_world(scenario, result), tmp_path / "wait.x3d")), etree.XMLParser(no_network=True))
    node = tree.xpath("//PositionInterpolator[@DEF='S_0001_VIS']")[0]
    key, value = (np.array(node.get(k).replace(",", " ").split(), float) for k in ("key", "keyValue"))
    scale = np.interp(result.times / 6.0, key, value.reshape(-1, 3)[:, 0])
    assert np.array_equal(scale, np.where(np.arange(121) >= 71, 1.0, HIDDEN))


def test_one_whose_spot_stays_taken_is_still_waiting_at_the_end_and_the_report_says_so(tmp_path):
    stays = {"name": "B", "start": [0, 0, 0], "goal": [0, 0, 0], "radius": 0.25}
    path = tmp_path / "taken.toml"
    path.write_text(tomli_w.dumps({"world": {"duration": 3.0}, "agents": [stays],
                                   "sources": [source(area=SPOT, schedule=[[0.5, 2]], radius=0.25, goal=[-5, 0, 0])]}))
    done = run_cli("simulate", path, "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "still waiting to enter at the end: 2 ('S-0001', ...)"
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out" / "taken.csv").read_text())))
    assert [(row["t"], row["name"]) for row in rows if row["name"] != "B"] == [("3", "S-0001"), ("3", "S-0002")]  # the last frame only


def test_a_stream_released_faster_than_it_walks_off_never_overlaps_and_everyone_gets_out():
    # 4 persons/s into a 1.2 m x 1.2 m area next to an exit 3 m away: people wait for their spots
    scenario = loaded(source(area={"rectangle": [-0.6, 0.6, -0.6, 0.6]}, rate=4.0, count=16, goal=None, exit="Out"),
                      duration=24.0, exits=[{"name": "Out", "segment": [[3, -1], [3, 1]]}])
    result = simulate(scenario)
    first = result.frames[:, 0]
    released = np.round(np.array([a.start_time for a in scenario.agents]) / 0.05)
    assert (first >= released).all() and (first > released).any()  # some waited
    assert [m.status for m in result.metrics] == ["left"] * 16
    present = result.present()
    for f in range(len(result.times)):
        p = result.positions[f, present[f]][:, [0, 2]]
        gap = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(len(p)) * 9
        assert (gap >= 0.4 - 1e-9).all(), f


@pytest.mark.parametrize("fields, message", [
    ({"rate": 0.0, "count": 3}, "sources[0].rate: expected a number greater than 0"),
    ({"rate": 1.0}, "sources[0].count: source 'S': expected either count or end_time with the rate"),
    ({"rate": 1.0, "count": 3, "schedule": [[1, 2]]}, "sources[0].rate: source 'S': expected either a schedule or a rate, got both"),
    ({"schedule": [[1, 0]]}, "sources[0].schedule[0]: source 'S': expected a time of at least 0 s and at least 1 person, got [1, 0]"),
    ({"rate": 1.0, "count": 30}, "sources[0].count: source 'S': expected every release before the run ends (world.duration 20 s), got the last at 29 s"),
    ({"rate": 1.0, "count": 3, "area": {"rectangle": [-0.1, 0.1, -1, 1]}},
     "sources[0].area: source 'S': expected an area that holds a body of radius 0.2 m, got a narrower one"),
    ({"rate": 1.0, "count": 3, "area": {"rectangle": [9, 11, -1, 1]}}, "sources[0].area: source 'S': the area lies inside obstacle 'Block'"),
])
def test_a_source_that_cannot_release_anyone_is_refused_naming_it(fields, message):
    block = {"type": "box", "name": "Block", "center": [10, 0, 0], "size": [4, 2, 4]}
    with pytest.raises(ScenarioError) as caught:
        loaded(source(**fields), obstacles=[block])
    assert str(caught.value).startswith(message), str(caught.value)


def test_a_faulty_source_stops_the_command_in_one_line_writing_nothing(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps({"sources": [source(rate=-2.0, count=3)]}))
    done = run_cli("simulate", path, "--out", tmp_path / "out")
    assert done.returncode == 2 and done.stderr == f"vrmlgen: error: {path}: sources[0].rate: expected a number greater than 0 1/s, got -2.0\n"
    assert not (tmp_path / "out").exists()
