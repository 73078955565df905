"""A crowd scene (`crowd_scenes.CrowdScene`) run by vrmlgen: its walls, its people, its trajectories."""

from __future__ import annotations

import time

import numpy as np

from vrmlgen.scenario import from_dict
from vrmlgen.sim import Simulation

WALL, HEIGHT = 0.2, 2.0  # the walls round the walkable area: thickness and height (m)
SENSOR = 1.0  # the range D of eq. 6 for people (m), as in the bundled examples


def walls(walkable) -> list[dict]:
    """Walls round the walkable area, wholly outside it: every edge of its outline and of its holes
    a wall 0.2 m thick whose inner face is the edge (at a corner the inner faces meet, so no body
    passes)."""
    from shapely.geometry.polygon import orient

    out = []
    polygon = orient(walkable, 1.0)  # outline anticlockwise, holes clockwise: the walkable side is on the left
    for ring in [polygon.exterior, *polygon.interiors]:
        xy = np.asarray(ring.coords)
        for k, (p, q) in enumerate(zip(xy[:-1], xy[1:])):
            along = (q - p) / np.linalg.norm(q - p)
            out_of = np.array([along[1], -along[0]])  # to the right: out of the walkable area
            a, b = p + out_of * WALL / 2, q + out_of * WALL / 2
            out.append({"type": "wall", "name": f"W{len(out):03d}", "start": [a[0], 0.0, -a[1]], "end": [b[0], 0.0, -b[1]],
                        "height": HEIGHT, "thickness": WALL})
    return out


def scenario(scene, exits=False, **field):
    """The scene as a vrmlgen scenario: people walking to the point past their exit, or, with
    `exits`, leaving by the exit itself (an `[[exits]]` area), as the peers' people do."""
    people = [{"name": f"P{k:04d}", "start": [x, 0.0, -y], "radius": float(r), "sensor_radius": SENSOR, "max_speed": float(v),
               **({"exit": f"E{e}"} if exits else {"goal": [scene.beyond[e][0], 0.0, -scene.beyond[e][1]]})}
              for k, ((x, y), r, v, e) in enumerate(zip(scene.starts, scene.radius, scene.speed, scene.exit_of))]
    areas = [{"name": f"E{k}", "area": {"rectangle": [x0, x1, -y1, -y0]}} for k, (x0, y0, x1, y1) in enumerate(e.bounds for e in scene.exits)]
    return from_dict({"world": {"name": scene.name, "duration": scene.duration, "time_step": scene.time_step}, "field": field,
                      "agents": people, "obstacles": walls(scene.walkable), "exits": areas if exits else []})


def vrmlgen_run(scene, exits=False, **field):
    """Run the scene: (times (T,), plan positions (T, N, 2), NaN once a person has reached its exit,
    wall seconds of stepping alone). Once everyone has left by an exit the run stops (later frames
    are all NaN), as `crowd_peers.jupedsim_run` does."""
    import shapely

    sim = Simulation(scenario(scene, exits, **field))
    steps = int(round(scene.duration / scene.time_step))
    xz = np.empty((steps + 1, sim.n, 2))
    xz[0] = sim.positions[:, [0, 2]]
    began = time.perf_counter()
    for k in range(1, steps + 1):
        if sim.gone.all():  # nobody left: the run stops, as the peer's does
            xz[k:] = xz[k - 1]
            break
        sim.step()
        xz[k] = sim.positions[:, [0, 2]]
    wall = time.perf_counter() - began
    xy = np.stack([xz[..., 0], -xz[..., 1]], axis=-1)
    exit_of = np.array(scene.exits, dtype=object)[scene.exit_of]
    out = shapely.contains_xy(exit_of[None, :], xy[..., 0], xy[..., 1])
    out |= np.arange(steps + 1)[:, None] > np.where(sim.exit_step >= 0, sim.exit_step, steps + 1)  # left by its exit
    gone = np.cumsum(out, axis=0) > 0
    xy[gone] = np.nan
    return np.arange(steps + 1) * scene.time_step, xy, wall
