"""Journeys: waypoints passed within their distance, waiting areas whose people stand at spots of
their own until released (at a time, after a wait, in batches), then the goal or the exits, chosen
or shared out; measured from the CSV `vrmlgen simulate` writes. Stages and journeys that cannot be
used are refused in one line."""

import csv
import io
import json

import numpy as np
import pytest
import shapely
import tomli_w

from vrmlgen.scenario import from_dict
from vrmlgen.sim import simulate

from .support import run_cli


def tracks(result) -> dict[str, np.ndarray]:
    """Each person's (t, x, z) rows as the CSV holds them."""
    rows: dict[str, list] = {}
    for row in csv.DictReader(io.StringIO(result.to_csv())):
        rows.setdefault(row["name"], []).append((float(row["t"]), float(row["x"]), float(row["z"])))
    return {name: np.array(r) for name, r in rows.items()}


def released_at(track, area) -> float | None:
    """The time a person last stood still (over a step) inside `area`: when it was let go."""
    t, x, z = track.T
    inside = shapely.contains_xy(area, x, z)
    still = np.flatnonzero((np.hypot(np.diff(x), np.diff(z)) < 1e-9) & inside[:-1] & inside[1:])
    return None if not len(still) else float(t[still[-1] + 1])


def gate(rule: dict, count=20, duration=30.0) -> dict:
    """`count` people standing in an 8 m x 6 m waiting area (0.2 m bodies: spots 0.8 m apart, more than
    enough for all), released by `rule`, then out by an exit line 6 m east of it."""
    return {"world": {"duration": duration},
            "exits": [{"name": "Out", "segment": [[10, -3], [10, 3]]}],
            "stages": [{"name": "Gate", "area": {"rectangle": [-4, 4, -3, 3]}} | rule],
            "groups": [{"name": "G", "area": {"rectangle": [-3.5, 3.5, -2.5, 2.5]}, "count": count, "seed": 2, "radius": 0.2, "max_speed": 1.3,
                        "sensor_radius": 1.0, "journey": ["Gate"], "exit": "Out"}]}


def test_one_person_through_two_waypoints_passes_within_the_distance_of_each_in_turn_and_arrives():
    data = {"world": {"duration": 25.0},
            "stages": [{"name": "A", "point": [3, 3], "distance": 0.3}, {"name": "B", "point": [6, -3], "distance": 0.4}],
            "agents": [{"name": "P", "start": [0, 0, 0], "goal": [9, 0, 0], "radius": 0.25, "max_speed": 1.2, "journey": ["A", "B"]}]}
    result = simulate(from_dict(data))
    t, x, z = tracks(result)["P"].T
    near_a, near_b = np.hypot(x - 3, z - 3), np.hypot(x - 6, z + 3)
    assert near_a.min() <= 0.3 and near_b.min() <= 0.4
    assert t[np.argmax(near_a <= 0.3)] < t[np.argmax(near_b <= 0.4)]  # A first
    # a detour, not the straight line (which passes 3 m from A and B)
    assert result.metrics[0].status == "arrived" and result.metrics[0].path_length > 9 + 3
    passed = {s["name"]: s for s in result.stages}
    assert passed["A"]["times"] == [pytest.approx(t[np.argmax(near_a <= 0.3)])] and passed["B"]["kind"] == "waypoint"


def test_a_gate_releases_batches_of_five_every_four_seconds_as_the_trajectories_show():
    # the first batch at 6 s, when everyone stands at a spot
    scenario = from_dict(gate({"every": 4, "batch": 5, "first": 6}))
    result = simulate(scenario)
    area = shapely.box(-4, -3, 4, 3)
    let_go = sorted(released_at(track, area) for track in tracks(result).values())
    # each batch walks off at its time (one held a step by the one ahead of it at most)
    for k, at in enumerate((6.0, 10.0, 14.0, 18.0)):
        assert at - 1e-9 <= let_go[5 * k] and let_go[5 * k + 4] <= at + 0.1 + 1e-9, let_go
    assert [m.status for m in result.metrics] == ["left"] * 20
    stage, = result.stages
    assert stage["times"] == [6.0] * 5 + [10.0] * 5 + [14.0] * 5 + [18.0] * 5 and stage["still"] == 0
    # everyone stepped in at the start (the group stands in the area): they go by their numbers
    first = {name: released_at(track, area) for name, track in tracks(result).items()}
    assert [first[a.name] for a in scenario.agents] == sorted(first.values())


def test_nobody_leaves_the_area_before_its_until_time_and_everyone_after():
    result = simulate(from_dict(gate({"until": 10})))
    area = shapely.box(-4, -3, 4, 3)
    for name, (t, x, z) in ((n, tr.T) for n, tr in tracks(result).items()):
        inside = shapely.contains_xy(area, x, z)
        assert inside[t <= 10].all(), name
        assert not inside[-1]
    # standing, they keep apart and stand still at their spots
    frame = int(round(9.0 / 0.05))
    p = result.positions[frame][:, [0, 2]]
    gaps = np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(20, 1)]
    assert gaps.min() >= 0.4 and np.abs(result.positions[frame] - result.positions[frame - 20]).max() < 1e-9


def test_each_waits_its_while_after_stepping_in():
    # the group starts 6 m west of the area and walks in; each stands 3 s from the step in
    data = gate({"wait": 3})
    data["groups"][0]["area"] = {"rectangle": [-14, -8, -2.5, 2.5]}
    result = simulate(from_dict(data))
    sim = result.stages[0]
    assert sim["reached"] == sim["passed"] == 20 and sim["waited"] == pytest.approx([3.0, 3.0])
    assert [m.status for m in result.metrics] == ["left"] * 20


def test_who_is_still_waiting_at_the_end_is_on_its_journey_and_the_metrics_say_so(tmp_path):
    path = tmp_path / "late.toml"
    path.write_text(tomli_w.dumps(gate({"until": 40}, count=6, duration=8.0)))
    done = run_cli("simulate", path, "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    metrics = json.loads((tmp_path / "out" / "late.metrics.json").read_text())
    assert [a["status"] for a in metrics["agents"]] == ["on journey"] * 6 and not any(a["reached"] for a in metrics["agents"])
    assert metrics["stages"] == [{"name": "Gate", "kind": "waiting", "reached": 6, "passed": 0, "first": None, "last": None, "times": [],
                                  "still": 6, "waited": None}]
    assert "released from Gate: 0 of 6; 6 still there at the end" in done.stdout
    checked = run_cli("check", path)
    assert checked.returncode == 0 and checked.stdout.splitlines()[1] == (
        f"{path}: stage 'Gate': a waiting area of 76 spots (4 radii apart), released until 40 s; on the journeys of 6 of group 'G' ('G-0001', ...)")


def test_shares_send_three_in_four_by_the_first_exit_in_turn_by_number():
    data = gate({"until": 1}, count=40)
    data["exits"].append({"name": "North", "segment": [[-1, -8], [1, -8]]})
    data["groups"][0] |= {"exit": ["Out", "North"], "exit_shares": [3, 1], "count": 40}
    scenario = from_dict(data)
    assert [a.exit for a in scenario.agents[:8]] == ["Out", "Out", "North", "Out", "Out", "Out", "North", "Out"]
    result = simulate(scenario)
    assert {name: len(times) for name, times in result.departures().items()} == {"Out": 30, "North": 10}
    assert [m.exit for m in result.metrics] == [a.exit for a in scenario.agents]


def test_after_a_waypoint_people_told_only_to_leave_choose_their_exit_then():
    # the waypoint lies by the north exit: from there it is the quicker one, though the east one is nearer their starts
    data = {"world": {"duration": 30.0},
            "exits": [{"name": "East", "segment": [[6, -1], [6, 1]]}, {"name": "North", "segment": [[-1, -9], [1, -9]]}],
            "stages": [{"name": "Post", "point": [0, -6], "distance": 0.5}],
            "groups": [{"name": "G", "area": {"rectangle": [-2, 2, -2, 2]}, "count": 6, "radius": 0.2, "max_speed": 1.3, "sensor_radius": 1.0,
                        "journey": ["Post"], "exit": ["East", "North"]}]}
    result = simulate(from_dict(data))
    assert [m.exit for m in result.metrics] == ["North"] * 6


BAD = [
    (lambda d: d["groups"][0].update(journey=["Gte"]), "groups[0].journey: no stage named 'Gte' (did you mean 'Gate'?)"),
    (lambda d: d["stages"].append({"name": "Hall", "area": {"rectangle": [3, 6, -1, 1]}}),
     "stages[1].area: stage 'Hall': its area overlaps the area of stage 'Gate'"),
    (lambda d: d["exits"][0].update(segment=[[3, -4], [3, 4]]), "stages[0].area: stage 'Gate': its area overlaps exit 'Out' (who stood there would leave)"),
    (lambda d: d["exits"][0].update(segment=[[-10, -4], [-10, 4]]),
     "groups[0].area: group 'G': its area overlaps exit 'Out' (its people would leave as they appear)"),
    (lambda d: d.update(sources=[{"name": "In", "area": {"center": [0, -9], "radius": 1.5}, "rate": 1, "count": 3, "exit": ["Out", "Out2"]}]),
     "sources[0].area: source 'In': its area overlaps exit 'Out2' (its people would leave as they appear)"),
    (lambda d: d["stages"][0].update(every=4, until=3), "stages[0].every: stage 'Gate': expected one release rule of until, wait, every, got until and every"),
    (lambda d: d["stages"][0].update(every=None, wait=2, batch=3), "stages[0].batch: stage 'Gate': `batch` belongs to batches: give `every` too"),
    (lambda d: d["stages"].append({"name": "Post", "point": [8, 0], "wait": 2}), "stages[1].wait: stage 'Post': a waypoint is passed, not waited at: `wait` needs an area"),
    (lambda d: d["stages"][0].update(area=None), "stages[0].point: stage 'Gate': expected either a point (a waypoint) or an area (a waiting area)"),
    (lambda d: d["groups"][0].update(exit=["Out", "Out2"], exit_shares=[1, 2, 3]), "groups[0].exit_shares: expected a share for each of the 2 exits of `exit`, got 3"),
    (lambda d: d["groups"][0].update(journey=["Gate", "Post"]) or d["stages"].append({"name": "Post", "point": [8, 2.5]})
     or d["obstacles"].append({"type": "box", "name": "Pillar", "center": [8, 0.5, 2.5], "size": [2, 2, 2]}),
     "stages[1].point: stage 'Post': the waypoint lies inside obstacle 'Pillar': no body of radius 0.2 m comes within 0.5 m of (8, 2.5)"),
    (lambda d: d["obstacles"].append({"type": "box", "name": "Kiosk", "center": [0, 1, 0], "size": [8, 2, 6]}),
     "stages[0].area: stage 'Gate': the area holds no spot for a body of radius 0.2 m clear of obstacles (of groups[0])"),
]


def walled(data: dict, walls) -> dict:
    return data | {"obstacles": data.get("obstacles", []) + [{"type": "wall", "name": f"W{k}", "start": [a[0], 0, a[1]], "end": [b[0], 0, b[1]]}
                                                             for k, (a, b) in enumerate(walls)]}


ENCLOSED = [((-4.5, -3.5), (4.5, -3.5)), ((4.5, -3.5), (4.5, 3.5)), ((4.5, 3.5), (-4.5, 3.5)), ((-4.5, 3.5), (-4.5, -3.5))]  # round the gate


@pytest.mark.parametrize("change, message", BAD + [
    (lambda d: d.update(walled(d, ENCLOSED)), "groups[0].journey: no way leads 20 of group 'G' ('G-0001', ...) from their starts to stage 'Gate' "
                                              "(enclosed, or behind a gap narrower than the body)"),
    (lambda d: d.update(walled(d, [((7, -5), (7, 5)), ((7, 5), (13, 5)), ((13, 5), (13, -5)), ((13, -5), (7, -5))])),
     "groups[0].exit: stage 'Gate': no way leads from it to exit 'Out' (enclosed, or behind a gap narrower than a body of radius 0.2 m)"),
])
def test_a_stage_or_journey_that_cannot_be_used_is_one_line_exit_2_and_nothing_written(tmp_path, change, message):
    data = gate({"every": 4})
    data["groups"][0]["area"] = {"rectangle": [-14, -8, -2.5, 2.5]}
    data["exits"].append({"name": "Out2", "segment": [[-1, -9], [1, -9]]})
    data["obstacles"] = []
    change(data)
    for stage in data["stages"]:
        for key in [k for k, v in stage.items() if v is None]:
            del stage[key]
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    for command in (["check"], ["simulate", "--out", tmp_path / "out"]):
        done = run_cli(*command, path)
        assert done.returncode == 2 and done.stderr == f"vrmlgen: error: {path}: {message}\n", done.stderr
    assert not (tmp_path / "out").exists()


def test_the_report_measures_in_a_waiting_area_that_anyone_stepped_into():
    from vrmlgen.trajectories.geometry import walkable_area
    from vrmlgen.trajectories.places import find_places

    scenario = from_dict(gate({"until": 2}, count=6, duration=12.0))
    places = find_places(simulate(scenario), walkable_area(scenario), scenario.exits, scenario.stages)
    queue, = [p for p in places if p.name == "stage Gate"]
    assert queue.line is None and queue.area.equals(shapely.box(-4, -3, 4, 3))  # in the plan, (x, -z)
