"""Who has reached its exit: a body whose centre comes within its radius of the exit's line or area
(on the ground, x-z) has left."""

from __future__ import annotations

import numpy as np

from ..scenario.exits import shape


class Exits:
    """The scenario's exits and which of them each agent leaves by (`of`: index, -1 for none)."""

    def __init__(self, scenario):
        names = [e.name for e in scenario.exits]
        self.names = tuple(names)
        self.shapes = [shape(e, f"exits[{k}]") for k, e in enumerate(scenario.exits)]
        self.of = np.array([names.index(a.exit) if a.exit is not None else -1 for a in scenario.agents], int)
        self.any = bool((self.of >= 0).any())

    def reached(self, positions, radius, candidates) -> np.ndarray:
        """Those of `candidates` (agent indices) whose body reaches its exit at `positions`."""
        import shapely

        out = []
        for k, geometry in enumerate(self.shapes):
            mine = candidates[self.of[candidates] == k]
            if len(mine):
                d = shapely.distance(geometry, shapely.points(positions[mine][:, [0, 2]]))
                out.append(mine[d <= radius[mine]])
        return np.sort(np.concatenate(out)) if out else np.empty(0, int)
