"""Exit choice: people told only to leave spread over the exits by the least expected time (walk
plus queue over capacity), so that a room with two doors empties about as fast as half of it
through one."""

import csv
import io

import numpy as np
import pytest

from vrmlgen import ScenarioError
from vrmlgen.scenario import from_dict
from vrmlgen.sim import simulate
from vrmlgen.sim.choice import choose


NO_NEAREST = np.zeros(4, bool)


def test_each_person_takes_the_exit_it_expects_to_be_out_soonest_by_counting_those_decided_before_it():
    # walks (s) to exits A and B, both 1 person/s; decided in the order of the quickest walk:
    # p0 A (1 vs 3); p1 A (2 + 1 ahead = 3 vs 3: keeps A); p2 B (3 + 2 = 5 vs 4); p3 B (4 + 2 = 6 vs 4.5 + 1)
    walk = np.array([[4.0, 4.5], [1.0, 3.0], [3.0, 4.0], [2.0, 3.0]])
    order = [1, 3, 2, 0]  # p0..p3 above
    picked = choose(walk, np.ones(2), np.zeros(4, int), np.zeros(4), NO_NEAREST)
    assert picked[order].tolist() == [0, 0, 1, 1]
    # on its way to A, p2 keeps it unless B gains more than 1 s (4 vs 5: no); p3 then finds B 2.5 s sooner
    assert choose(walk, np.ones(2), np.zeros(4, int), np.ones(4), NO_NEAREST)[order].tolist() == [0, 0, 0, 1]
    # one who may only take B counts there (decided first, by its 0.5 s walk): p2 then finds B no
    # sooner (3 + 2 = 5 vs 4 + 1) and keeps to A; p3 takes B (4 + 3 = 7 vs 4.5 + 1)
    only_b = np.vstack([walk, [np.inf, 0.5]])
    assert choose(only_b, np.ones(2), np.array([0, 0, 0, 0, 1]), np.zeros(5), np.zeros(5, bool)).tolist() == [1, 0, 0, 0, 1]
    # A at 2 persons/s halves the wait in its queue: p2 stays with A (3 + 2/2 = 4 vs 4), p3 takes B (4 + 1.5 vs 4.5)
    assert choose(walk, np.array([2.0, 1.0]), np.zeros(4, int), np.zeros(4), NO_NEAREST)[order].tolist() == [0, 0, 0, 1]
    # choosing the nearest, everyone takes the exit of the shorter walk, whatever the queue: A for all
    # four; only p3 (the first row) choosing so, p2 still finds B sooner (3 + 2 = 5 vs 4), and p3
    # takes A (4 vs 4.5), where counting the queue it took B (4 + 3 = 7 vs 4.5 + 1)
    assert choose(walk, np.ones(2), np.zeros(4, int), np.zeros(4), np.ones(4, bool))[order].tolist() == [0, 0, 0, 0]
    assert choose(walk, np.ones(2), np.zeros(4, int), np.zeros(4), np.array([True, False, False, False]))[order].tolist() == [0, 0, 1, 0]


def hall(exit_, count=40, agents=None, **fields) -> dict:
    """An 8 m x 5 m hall (walls 0.2 m thick): door A (1 m) in the middle of the east wall, door B (1 m)
    in the north wall by the west corner; people placed in its east two-thirds, nearer A."""
    wall = {"type": "wall", "height": 2.0, "thickness": 0.2}
    walls = [wall | {"name": "W", "start": [-4, 0, -2.6], "end": [-4, 0, 2.6]}, wall | {"name": "S", "start": [-4.1, 0, 2.5], "end": [4.1, 0, 2.5]},
             wall | {"name": "E1", "start": [4, 0, -2.6], "end": [4, 0, -0.5]}, wall | {"name": "E2", "start": [4, 0, 0.5], "end": [4, 0, 2.6]},
             wall | {"name": "N1", "start": [-4.1, 0, -2.5], "end": [-3.5, 0, -2.5]}, wall | {"name": "N2", "start": [-2.5, 0, -2.5], "end": [4.1, 0, -2.5]}]
    data = {"world": {"duration": 16.0}, "obstacles": walls,
            "exits": [{"name": "A", "segment": [[4.4, -0.8], [4.4, 0.8]]}, {"name": "B", "segment": [[-3.8, -2.9], [-2.2, -2.9]]}]}
    if agents is not None:
        return data | {"agents": agents}
    return data | {"groups": [{"name": "H", "area": {"rectangle": [-1.5, 3.7, -2.2, 2.2]}, "count": count, "seed": 5, "radius": 0.21,
                               "max_speed": 1.25, "sensor_radius": 1.0, "exit": exit_, **fields}]}


def test_forty_told_only_to_leave_use_both_doors_and_empty_the_hall_within_one_and_a_half_times_twenty_through_one():
    scenario = from_dict(hall(["A", "B"]))
    result = simulate(scenario)
    out = result.departures()
    assert [m.status for m in result.metrics] == ["left"] * 40
    assert sorted(out) == ["A", "B"] and min(len(out["A"]), len(out["B"])) >= 10
    # 20 of them (every other one, from the same places) through A alone
    half = [{"name": a.name, "start": list(a.start), "radius": a.radius, "max_speed": a.max_speed, "sensor_radius": 1.0, "exit": "A"}
            for a in scenario.agents[::2]]
    alone = simulate(from_dict(hall(None, agents=half))).departures()
    assert len(alone["A"]) == 20
    assert max(out["A"][-1], out["B"][-1]) <= 1.5 * alone["A"][-1]
    # each person's CSV rows end at its exit time
    last = {}
    for row in csv.DictReader(io.StringIO(result.to_csv())):
        last[row["name"]] = float(row["t"])
    assert last == {m.name: m.arrival_time for m in result.metrics}


def test_people_choosing_the_nearest_exit_take_the_shorter_route_whatever_the_queue():
    scenario = from_dict(hall(["A", "B"], exit_choice="nearest") | {"world": {"duration": 40.0}})  # most queue at A: longer than 16 s
    result = simulate(scenario)
    assert [m.status for m in result.metrics] == ["left"] * 40
    left_by = {m.name: m.exit for m in result.metrics}
    # the hall is convex: the way to an exit runs straight to its door's middle, then 0.4 m on
    start = np.array([a.start for a in scenario.agents])[:, [0, 2]]
    to_a = np.hypot(*(start - (4.0, 0.0)).T) + 0.4
    to_b = np.hypot(*(start - (-3.0, -2.5)).T) + 0.4
    clear = np.abs(to_a - to_b) > 0.5  # a door's width leaves no doubt which is nearer
    assert clear.sum() >= 30
    assert [left_by[a.name] for a, c in zip(scenario.agents, clear) if c] == ["A" if a < b else "B" for a, b, c in zip(to_a, to_b, clear) if c]
    quickest = simulate(from_dict(hall(["A", "B"]))).departures()
    assert len(quickest["B"]) > len(result.departures()["B"])  # counting the queue at A sends more to B


@pytest.mark.parametrize("exit_, message", [
    ([], "groups[0].exit: expected an exit's name or a list of one or more"),
    (["A", "C"], "groups[0].exit: no exit named 'C'; exits: A, B"),
    (["A", "A"], "groups[0].exit: expected each exit once, got 'A' twice"),
    (["A", 3], "groups[0].exit[1]: expected a non-empty string, got int 3"),
    ((["A", "B"], {"exit_choice": "nearest", "exit_shares": [1, 1]}),
     "groups[0].exit_choice: expected either exit_shares or exit_choice = 'nearest': shared out, people do not choose"),
    ((["A", "B"], {"exit_choice": "shortest"}), "groups[0].exit_choice: expected one of 'quickest', 'nearest', got 'shortest'"),
])
def test_a_choice_of_exits_that_cannot_be_made_is_refused_naming_the_field(exit_, message):
    exit_, fields = exit_ if isinstance(exit_, tuple) else (exit_, {})
    with pytest.raises(ScenarioError) as caught:
        from_dict(hall(exit_, **fields))
    assert str(caught.value) == message
