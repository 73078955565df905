"""JuPedSim as a peer for the crowd scenes of `crowd_scenes.py`.

`jupedsim_run` runs a `CrowdScene` in JuPedSim (imported only when called, so this module loads
without it) and hands back the trajectories on the scene's frames, person k of the scene in
column k.
"""

from __future__ import annotations

import time

import numpy as np

DT = 0.01  # JuPedSim's own default iteration step (s)

# model name -> JuPedSim model class, and the agent parameters that carry a body of radius r
_MODELS = {
    "cfsm": ("CollisionFreeSpeedModel", lambda r: {"radius": r}),
    "avm": ("AnticipationVelocityModel", lambda r: {"radius": r}),
    "sfm": ("SocialForceModel", lambda r: {"radius": r}),
    "gcfm": ("GeneralizedCentrifugalForceModel", lambda r: {"a_min": r, "b_max": r, "b_min": 0.8 * r}),
}


def _model(jps, name: str):
    """The JuPedSim model `name`, its agent parameters class and the body's parameters of a radius."""
    if name not in _MODELS:
        raise ValueError(f"unknown JuPedSim model {name!r}; expected one of {', '.join(_MODELS)}")
    cls, body = _MODELS[name]
    seed = {"rng_seed": 0} if name == "avm" else {}
    return getattr(jps, cls)(**seed), getattr(jps, cls + "AgentParameters"), body


def jupedsim_run(scene, model: str = "cfsm") -> tuple[np.ndarray, np.ndarray, float]:
    """Run `scene` in JuPedSim; return (times (T,), xy (T, N, 2), wall seconds of the loop).

    Frames are every `scene.time_step` of simulated time (rounded to a whole number of JuPedSim's
    0.01 s iterations) from 0 to `scene.duration`; xy[:, k] is scene person k, NaN once it has
    reached its exit and been removed. The run stops as soon as nobody is left; later frames are
    all NaN. The wall time covers the iterations and the reading of positions, not the set-up.

    Each exit is one journey of a single exit stage; every person targets its exit's stage
    directly, JuPedSim routing it through the walkable area. Models and what takes the scene's
    radius r and desired speed v (every other parameter, of the model and of the agents, is
    JuPedSim's default):
      "cfsm": CollisionFreeSpeedModel, agents' radius = r, desired_speed = v.
      "avm":  AnticipationVelocityModel(rng_seed=0) (its default seed is drawn when jupedsim is
              imported, so runs would not repeat), agents' radius = r, desired_speed = v.
      "sfm":  SocialForceModel, agents' radius = r, desired_speed = v.
      "gcfm": GeneralizedCentrifugalForceModel, agents are ellipses: a_min = b_max = r (a circle of
              radius r when standing), b_min = 0.8 r (the shoulders narrowing to 0.8 r at full
              speed, the 0.20 / 0.25 m of Chraibi et al. 2010), a_v = 1 (default), desired_speed = v;
              JuPedSim requires b_min >= 0.1 m, so r >= 0.125 m.
    Raises ValueError for any other model name.
    """
    import jupedsim as jps

    jps_model, parameters, body = _model(jps, model)
    sim = jps.Simulation(model=jps_model, geometry=scene.walkable, dt=DT)
    journeys = []
    for polygon in scene.exits:
        stage = sim.add_exit_stage(polygon)
        journeys.append((sim.add_journey(jps.JourneyDescription([stage])), stage))
    person_of = {}  # JuPedSim agent id -> scene person
    for k, (start, r, v, e) in enumerate(zip(scene.starts, scene.radius, scene.speed, scene.exit_of)):
        journey, stage = journeys[e]
        person = parameters(position=(float(start[0]), float(start[1])), journey_id=journey, stage_id=stage,
                            desired_speed=float(v), **body(float(r)))
        person_of[sim.add_agent(person)] = k

    per_frame = max(1, round(scene.time_step / DT))
    frames = int(np.floor(scene.duration / (per_frame * DT) + 1e-9)) + 1
    times = np.arange(frames) * per_frame * DT
    xy = np.full((frames, len(scene.starts), 2), np.nan)
    t0 = time.perf_counter()
    for f in range(frames):
        if f:
            sim.iterate(per_frame)
        if sim.agent_count() == 0:
            break
        for agent in sim.agents():
            xy[f, person_of[agent.id]] = agent.position
    return times, xy, time.perf_counter() - t0
