"""Who has reached its exit: a body whose centre comes within its radius of the exit's line or area
(on the ground, x-z) has left."""

from __future__ import annotations

import numpy as np

from ..scenario.exits import capacity, names, point, shape


class Exits:
    """The scenario's exits, which of them each agent may leave by (`choices`) and which it heads
    for now (`of`: index, -1 for none)."""

    def __init__(self, scenario):
        self.names = tuple(e.name for e in scenario.exits)
        self.shapes = [shape(e, f"exits[{k}]") for k, e in enumerate(scenario.exits)]
        self.points = np.array([point(s) for s in self.shapes], float).reshape(-1, 2)  # (E, 2) x, z of each exit's point
        self._bounds = np.array([s.bounds for s in self.shapes], float).reshape(-1, 4)  # (E, 4) min x, min z, max x, max z
        self.capacity = np.array([capacity(e, s) for e, s in zip(scenario.exits, self.shapes)], float)  # (E,) persons/s
        self.choices = np.zeros((len(scenario.agents), len(self.names)), bool)  # (N, E)
        self.of = np.full(len(scenario.agents), -1)  # the first named, whose point the goal is until a choice
        for a, agent in enumerate(scenario.agents):
            if agent.exit is not None:
                listed = [self.names.index(name) for name in names(agent.exit)]
                self.choices[a, listed], self.of[a] = True, listed[0]
        self.any = bool((self.of >= 0).any())
        self.choosing = self.choices.sum(axis=1) > 1  # (N,) left to choose among several

    def reached(self, positions, radius, candidates) -> np.ndarray:
        """Those of `candidates` (agent indices) whose body reaches its exit at `positions` (measured
        only for those within reach of the exit's bounding box)."""
        import shapely

        out = []
        xz, reach = positions[candidates][:, [0, 2]], radius[candidates][:, None] + 1e-9
        bounds = self._bounds[self.of[candidates]]
        inside = ((xz >= bounds[:, :2] - reach) & (xz <= bounds[:, 2:] + reach)).all(axis=1)
        near, xz = candidates[inside], xz[inside]
        for k, geometry in enumerate(self.shapes):
            mine = self.of[near] == k
            if mine.any():
                d = shapely.distance(geometry, shapely.points(xz[mine]))
                out.append(near[mine][d <= radius[near[mine]]])
        return np.sort(np.concatenate(out)) if out else np.empty(0, int)
