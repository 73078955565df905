"""Exit choice: a person who may leave by any of several exits heads for the one it expects to be
out soonest by: the length of its route there over its speed, plus the people ahead of it at that
exit over the exit's capacity (persons/s); or, choosing the nearest, the one of the shortest route.

People are decided in the order in which they could be out (their quickest walk), each counting as
ahead of it at an exit those decided for that exit before it, so that a crowd spreads over the
exits as their queues grow instead of all choosing the nearest one (or all switching at once).
The choice is made again every `EVERY` seconds as the crowd moves and leaves; someone already on
its way changes its mind only for an exit it expects to be out by `SWITCH` seconds sooner.
"""

from __future__ import annotations

import numpy as np

EVERY = 1.0  # s between two choices
SWITCH = 1.0  # s: the gain that makes someone on its way turn to another exit


def choose(walk, capacity, current, switch, nearest) -> np.ndarray:
    """The exit (index) of each person: `walk` (P, E) the time each needs to walk to each exit
    (+inf: not one of its exits, or no way there), `capacity` (E,) persons/s, `current` (P,) the
    exit each heads for now, which it keeps unless another is more than `switch` (P,) s sooner;
    those `nearest` (P,) count no queue (yet stand in the queues of the others)."""
    chosen = current.copy()
    ahead = np.zeros(walk.shape[1])
    for p in np.argsort(walk.min(axis=1), kind="stable"):
        expected = walk[p] if nearest[p] else walk[p] + ahead / capacity
        best = int(np.argmin(expected))
        if expected[best] < expected[chosen[p]] - switch[p]:
            chosen[p] = best
        ahead[chosen[p]] += 1
    return chosen


class ExitChoice:
    """The route lengths of the people who leave by exits (`navigation`'s travel times round
    static obstacles for ground agents, one field per exit for the smallest body and the widest
    sensor; straight lines otherwise) and their choices among their exits."""

    def __init__(self, exits, radius, sensor, max_speed, ground, nearest, navigation=None):
        leaving = exits.of >= 0
        self.exits, self.max_speed, self.ground, self.nearest, self.navigation = exits, max_speed, ground, nearest, navigation
        self.radius, self.sensor = float(radius[leaving].min()), float(sensor[leaving].max())

    def decide(self, who, positions, switch) -> np.ndarray:
        """The exit each of `who` (indices of people in the world who leave by an exit) heads for
        from `positions`; `switch` (P,) as `choose` takes it."""
        exits = self.exits
        walk = np.full((len(who), len(exits.names)), np.inf)
        for e, (x, z) in enumerate(exits.points):
            mine = np.flatnonzero(exits.choices[who, e])
            p = positions[who[mine]]
            length = np.hypot(p[:, 0] - x, p[:, 2] - z)
            if self.navigation is not None:
                routed = np.flatnonzero(self.ground[who[mine]])
                for y in np.unique(p[routed, 1]):
                    level = routed[p[routed, 1] == y]
                    length[level] = self.navigation.travel_time((x, y, z), self.radius, self.sensor, p[level])
            walk[mine, e] = length / self.max_speed[who[mine]]
        return choose(walk, exits.capacity, exits.of[who], switch, self.nearest[who])
