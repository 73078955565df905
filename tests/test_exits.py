"""Exits: who reaches one leaves the simulation (frames, CSV, worlds, metrics), costs nothing and
meets nobody after; exits that cannot be used are refused in one line."""

import csv
import io
import json
import re

import numpy as np
import pytest
import tomli_w
from lxml import etree

from vrmlgen.scenario import from_dict
from vrmlgen.sim import simulate
from vrmlgen.sim.obstacles import ObstacleSet

from .support import run_cli

HIDDEN = 1e-4  # the scale of a person outside its frames
DOOR = {"name": "Door", "segment": [[5, -1], [5, 1]]}


def walker(name="A", **fields):
    """A body of radius 0.23 m at 1 m/s: at 0.05 m a step it walks x = 0.05·k along its way."""
    return {"name": name, "start": [0, 0, 0], "radius": 0.23, "max_speed": 1.0, "sensor_radius": 1.0} | fields


def straight_run(duration=6.0):
    """One walker from the origin to the door line x = 5: its body reaches it (x >= 4.77) at step 96, x = 4.80."""
    return from_dict({"world": {"duration": duration}, "exits": [DOOR], "agents": [walker(exit="Door")]})


def room(count: int, duration: float) -> dict:
    """A 6 m x 6 m room (walls 0.2 m thick), a 1.2 m door in its east wall, and `count` people told to leave by the line 0.4 m past it."""
    wall = {"type": "wall", "height": 2.0, "thickness": 0.2}
    walls = [wall | {"name": "W", "start": [-3, 0, -3.1], "end": [-3, 0, 3.1]}, wall | {"name": "N", "start": [-3.1, 0, -3], "end": [3.1, 0, -3]},
             wall | {"name": "S", "start": [-3.1, 0, 3], "end": [3.1, 0, 3]}, wall | {"name": "E1", "start": [3, 0, -3.1], "end": [3, 0, -0.6]},
             wall | {"name": "E2", "start": [3, 0, 0.6], "end": [3, 0, 3.1]}]
    return {"world": {"duration": duration}, "exits": [{"name": "Door", "segment": [[3.5, -1], [3.5, 1]]}], "obstacles": walls,
            "groups": [{"name": "R", "area": {"rectangle": [-2.8, 2.0, -2.8, 2.8]}, "count": count, "seed": 3, "radius": 0.22,
                        "max_speed": 1.2, "sensor_radius": 1.0, "exit": "Door"}]}


def test_an_exit_is_the_goal_of_who_names_it_at_its_middle_or_centroid():
    data = {"exits": [DOOR, {"name": "Yard", "area": {"rectangle": [6, 8, -1, 1]}},
                      {"name": "Cup", "area": {"polygon": [[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]]}}],
            "agents": [walker("A", exit="Door"), walker("B", exit="Yard", start=[0, 0.5, 0], motion="free"), walker("C", exit="Cup", start=[-3, 0, 0])]}
    loaded = from_dict(data)
    # the cup's centroid (1.5, 1.3) lies in its gap, so its nearest point of the cup, on the gap's floor z = 1, is taken
    assert [a.goal for a in loaded.agents] == [(5.0, 0.0, 0.0), (7.0, 0.5, 0.0), (1.5, 0.0, 1.0)]


def test_who_reaches_the_door_line_leaves_at_that_frame_and_the_result_ends_there():
    result = simulate(straight_run())
    assert result.frames.tolist() == [[0, 96]]
    assert np.allclose(result.positions[96:, 0], [4.80, 0, 0])  # held where it left
    m = result.metrics[0]
    assert (m.status, m.exit, m.arrival_time, m.reached) == ("left", "Door", 4.8, True)
    assert json.loads(result.metrics_text())["exits"] == [{"name": "Door", "left": 1, "first": 4.8, "last": 4.8, "times": [4.8]}]
    rows = list(csv.DictReader(io.StringIO(result.to_csv())))
    assert len(rows) == 97 and rows[-1]["t"] == "4.8" and float(rows[-1]["x"]) == pytest.approx(4.8)
    assert not result.spd_detect[97:].any() and not result.ssd_detect[97:].any()


def test_a_person_who_left_is_hidden_after_its_exit_in_the_x3d_and_the_wrl(tmp_path):
    path = tmp_path / "leave.toml"
    path.write_text(tomli_w.dumps({"world": {"duration": 6.0}, "exits": [DOOR], "agents": [walker(exit="Door")]}))
    done = run_cli("export", path, "--out", tmp_path / "out", "--format", "x3d,wrl")
    assert done.returncode == 0, done.stderr
    tree = etree.parse(str(tmp_path / "out" / "leave.x3d"), etree.XMLParser(no_network=True))
    node = tree.xpath("//PositionInterpolator[@DEF='A_VIS']")[0]
    assert tree.xpath("//ROUTE[@fromNode='A_VIS'][@toNode='A'][@toField='set_scale']")
    x3d = [np.array(node.get(k).replace(",", " ").split(), float) for k in ("key", "keyValue")]
    wrl = re.search(r"DEF A_VIS PositionInterpolator \{\s*key \[([^\]]*)\]\s*keyValue \[([^\]]*)\]", (tmp_path / "out" / "leave.wrl").read_text())
    assert wrl and "ROUTE A_VIS.value_changed TO A.set_scale" in (tmp_path / "out" / "leave.wrl").read_text()
    for key, value in (x3d, [np.array(g.replace(",", " ").split(), float) for g in wrl.groups()]):
        value = value.reshape(-1, 3)
        for frame in range(121):  # frames 0..96 shown, 97..120 hidden
            scale = np.interp(frame * 0.05 / 6.0, key, value[:, 0])
            assert scale == (1.0 if frame <= 96 else HIDDEN), frame


def test_nobody_meets_a_person_after_it_left():
    # B walks later through the spot where A left; it walks exactly as it does alone, while an A
    # standing there (sent to that point, not out) turns it aside
    crossing = walker("B", start=[4.8, 0, -4], goal=[4.8, 0, 4], start_time=6.0)
    runs = {kind: simulate(from_dict({"world": {"duration": 16.0}, "exits": [DOOR], "agents": agents}))
            for kind, agents in (("left", [walker(exit="Door"), crossing]), ("alone", [crossing]),
                                 ("standing", [walker(goal=[4.8, 0, 0]), crossing]))}
    assert np.array_equal(runs["left"].positions[:, 1], runs["alone"].positions[:, 0])
    assert np.abs(runs["standing"].positions[:, 1, 0] - 4.8).max() > 0.1
    # A and B nearest while both in: A at the door (4.8, 0), B waiting at (4.8, -4): 4 - 0.46 m
    assert runs["left"].metrics[1].min_clearance["agents"] == pytest.approx(3.54, abs=1e-9)
    assert not [e for e in runs["left"].events if "A" in (e.agent, e.other) and e.time > 4.8]


def test_a_room_of_twenty_with_one_exit_empties_with_no_overlap_and_nobody_in_a_wall(tmp_path):
    import vrmlgen

    scenario = from_dict(room(20, 40.0))
    result = simulate(scenario)
    assert [m.status for m in result.metrics] == ["left"] * 20
    out = json.loads(result.metrics_text())["exits"][0]
    assert out["left"] == 20 and out["times"] == sorted(m.arrival_time for m in result.metrics) and out["last"] < 40
    assert np.array_equal(result.frames[:, 1], np.round(np.array([m.arrival_time for m in result.metrics]) / 0.05))
    present = result.present()
    for f in range(0, len(result.times), 5):
        p = result.positions[f, present[f]][:, [0, 2]]
        gap = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(len(p)) * 9
        assert (gap >= 2 * 0.22 - 1e-9).all(), f
    # each person's CSV rows end at its exit time, and the exported world hides it from the next frame on
    last = {}
    for row in csv.DictReader(io.StringIO(result.to_csv())):
        last[row["name"]] = float(row["t"])
    assert last == {m.name: m.arrival_time for m in result.metrics}
    tree = etree.parse(str(vrmlgen.export(vrmlgen.build_world(scenario, result), tmp_path / "room.x3d")), etree.XMLParser(no_network=True, huge_tree=True))
    for m in result.metrics:
        node = tree.xpath(f"//PositionInterpolator[@DEF='{m.name.replace('-', '_')}_VIS']")[0]
        key, value = (np.array(node.get(k).replace(",", " ").split(), float) for k in ("key", "keyValue"))
        scale = np.interp(result.times / 40.0, key, value.reshape(-1, 3)[:, 0])
        assert np.array_equal(scale, np.where(result.times <= m.arrival_time, 1.0, HIDDEN)), m.name
    walls = ObstacleSet(scenario.obstacles, 1.0)
    _, _, d, _ = walls.within(result.positions[present], walls.start, 0.22)
    assert (d >= 0.22 - 1e-9).all()  # no body inside a wall


def test_people_leaving_cost_less_per_step_as_they_go():
    # not a timing: the pairs the engine handles fall to none once everyone is out
    from vrmlgen.sim.engine import Simulation

    sim = Simulation(from_dict(room(20, 40.0)))
    counts = []
    for _ in range(800):
        sim.step()
        counts.append(len(sim._present(sim.search.pairs(sim._in_play(), sim.reach), 0, 1)[0]))
    assert sim.gone.all() and counts[0] > 0 and counts[-1] == 0
    assert len(sim.search.pairs(sim._in_play(), sim.reach)[0]) == 0  # parked apart: the search itself finds none


@pytest.mark.parametrize("change, message", [
    (lambda d: d["groups"][0].update(exit="Dor"), "groups[0].exit: no exit named 'Dor' (did you mean 'Door'?)"),
    (lambda d: d["exits"][0].update(segment=[[2.9, -2], [3.1, -2]]), "groups[0].exit: exit 'Door' lies inside obstacle 'E1': its point (3, -2) is "),
    (lambda d: d["exits"][0].update(segment=[[3.5, 1], [3.5, 1]]), "exits[0].segment: exit 'Door': expected two ends at least 0.001 m apart"),
    (lambda d: d["exits"][0].update(segment=None, area={"rectangle": [4, 4, 0, 1]}), "exits[0].area.rectangle: expected xmin < xmax and zmin < zmax"),
    (lambda d: d["groups"][0].update(goal=[9, 0, 0]), "groups[0].goal: expected either a goal or an exit"),
])
def test_an_exit_that_cannot_be_used_is_refused_in_one_line_and_nothing_is_written(tmp_path, change, message):
    data = room(20, 10.0)
    change(data)
    data["exits"][0] = {k: v for k, v in data["exits"][0].items() if v is not None}
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    done = run_cli("simulate", path, "--out", tmp_path / "out")
    assert done.returncode == 2 and done.stderr.startswith(f"vrmlgen: error: {path}: {message}") and done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "out").exists()


def test_the_evacuation_curve_counts_people_out_against_time():
    from vrmlgen.plots import Run, evacuation_figure, figures

    scenario = from_dict({"world": {"duration": 8.0}, "exits": [DOOR], "agents": [walker(exit="Door"), walker("B", start=[-2, 0, 0], exit="Door")]})
    run = Run("two", scenario, simulate(scenario))
    line = evacuation_figure(run).axes[0].lines[0]
    # A leaves at step 96 (x = 4.80); B, 2 m behind it all along (out of each other's reach), at step 136
    assert list(line.get_xdata()) == [0.0, 4.8, 6.8, 8.0] and list(line.get_ydata()) == [0, 1, 2, 2]
    assert "two-evacuation.png" in figures([run], ("png",))
    nobody_leaves = from_dict({"world": {"duration": 2.0}, "agents": [walker(goal=[3, 0, 0])]})
    assert "stay-evacuation.png" not in figures([Run("stay", nobody_leaves, simulate(nobody_leaves))], ("png",))
