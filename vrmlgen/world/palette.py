"""The detection colours a world shows and which one an agent shows when.

The colours are the scenario's, unless one is too like a colour the scene already uses (an agent's
or an obstacle's own, or another detection colour), then the first of the Okabe-Ito colours, made
to stay apart for colour-blind viewers, that is not.

Likeness is the CIE 1976 colour difference (Delta E in CIELAB, D65): below MIN_DELTA_E two colours
pass for one at a glance.
"""

from __future__ import annotations

import numpy as np

MIN_DELTA_E = 30.0
OKABE_ITO = ((0.90, 0.62, 0.0), (0.34, 0.71, 0.91), (0.0, 0.62, 0.45), (0.94, 0.89, 0.26), (0.0, 0.45, 0.70), (0.84, 0.37, 0.0),
             (0.80, 0.47, 0.65))  # orange, sky blue, bluish green, yellow, blue, vermillion, reddish purple


def lab(rgb) -> np.ndarray:
    """CIELAB (D65) of sRGB colours in 0..1, (..., 3)."""
    c = np.asarray(rgb, float)
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    xyz = linear @ np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]).T
    xyz = xyz / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)


def delta_e(a, b) -> np.ndarray:
    return np.linalg.norm(lab(a) - lab(b), axis=-1)


OWN, SPD, SSD, AGENT = range(4)  # an agent's detection state: nothing, a plane-like object, a sphere-like one, another agent


def detection_colors(scenario) -> tuple[tuple, tuple, tuple]:
    """(SPD, SSD, agent) colours of the world: each the scenario's own unless it is within
    MIN_DELTA_E of a colour of the scene or of the others, then the first Okabe-Ito colour that is
    not (or, when none is, the one farthest from them)."""
    taken = [a.color for a in scenario.agents] + [o.color for o in scenario.obstacles]
    chosen = []
    response = scenario.response
    for wanted in (response.spd_color, response.ssd_color, response.agent_color):
        others = np.array(taken + chosen, float).reshape(-1, 3)
        candidates = np.array([wanted, *OKABE_ITO], float)
        apart = delta_e(candidates[:, None], others[None]).min(axis=1) if len(others) else np.full(len(candidates), np.inf)
        good = np.flatnonzero(apart >= MIN_DELTA_E)
        chosen.append(tuple(map(float, candidates[good[0] if len(good) else int(np.argmax(apart))])))
    return chosen[0], chosen[1], chosen[2]


def detection_states(result, agents_too: bool = True) -> np.ndarray:
    """(T, N) every agent's state in every frame (OWN, SPD, SSD, AGENT): the first that holds of
    SPD, another agent (from the detection events), SSD; without `agents_too`, SPD, then SSD of
    an obstacle (SSD's flag also holds for agents, so its events say which)."""
    if agents_too:
        return np.where(result.spd_detect, SPD, np.where(_seeing(result, True), AGENT, np.where(result.ssd_detect, SSD, OWN)))
    return np.where(result.spd_detect, SPD, np.where(result.ssd_detect & _seeing(result, False), SSD, OWN))


def _seeing(result, agents_seen: bool) -> np.ndarray:
    """(T, N) whether each agent detects some other agent (`agents_seen`) or some obstacle, in every frame."""
    agents = {name: k for k, name in enumerate(result.agent_names)}
    turns = {"detect_start": 1, "detect_end": -1}
    found = [e for e in result.events if e.kind in turns and (e.other in agents) == agents_seen]
    changes = np.zeros((len(result.times) + 1, len(agents)), int)
    frame = np.searchsorted(result.times, np.array([e.time for e in found], float))
    np.add.at(changes, (frame, np.array([agents[e.agent] for e in found], int)), np.array([turns[e.kind] for e in found], int))
    return np.cumsum(changes, axis=0)[:-1] > 0
