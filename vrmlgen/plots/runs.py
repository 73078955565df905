"""What a plot shows: runs (a label, the scenario, its result) from scenario files, saved results or
the folders `vrmlgen batch` and `vrmlgen sweep` write."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..batch import MANIFEST, RESULT_ENDING, read_manifest, sha256_file
from ..errors import ExportError
from ..scenario.load import load_scenario, read_data
from ..scenario.model import Scenario
from ..sim import SimResult, simulate
from ..sim.obstacles import ObstacleSet
from .. import sweep


@dataclass(frozen=True, eq=False)
class Run:
    label: str
    scenario: Scenario
    result: SimResult
    walkable: object | None = None  # a trajectory file's walkable area in the plan (shapely); else the scenario's


def load_runs(where, scenario=None) -> list[Run]:
    """A scenario file (simulated here), a saved `.npz` result (with `scenario` for its obstacles),
    another trajectory file (its walls for obstacles) or a batch / sweep folder (or its
    manifest.json): every finished scenario in it."""
    from ..trajectories import is_trajectory_file

    where = Path(where)
    if where.is_dir() or where.name == MANIFEST:
        return _from_folder(where if where.is_dir() else where.parent)
    if where.suffix.lower() == RESULT_ENDING:
        if scenario is None:
            raise ExportError(f"{where}: a saved result needs --scenario SCENARIO for its obstacles")
        return [Run(where.stem, *_matched(load_scenario(scenario), where))]
    if is_trajectory_file(where):
        return [imported_run(where)]
    loaded = load_scenario(where)
    return [Run(loaded.name, loaded, simulate(loaded))]


def without_field_run(path) -> Run:
    """The scenario file simulated with every repulsion off (the paper's Fig. 13b)."""
    path = Path(path)
    scenario = sweep.build(sweep.without_field(read_data(path), path), path)
    return Run(f"{scenario.name} without field", scenario, simulate(scenario))


def obstacle_distances(run: Run) -> np.ndarray:
    """(T, N, M): from each agent's centre to each obstacle's surface, moving obstacles where they were."""
    obstacles = ObstacleSet(run.scenario.obstacles, run.scenario.field.obstacle_repulsion)
    positions = run.result.positions
    track = np.repeat(obstacles.start[None], len(positions), axis=0)
    track[:, obstacles.dynamic] = run.result.obstacle_positions
    d = np.empty((*positions.shape[:2], len(obstacles)))
    for m in range(len(obstacles)):
        shifted = positions - (track[:, m] - obstacles.start[m])[:, None, :]
        d[:, :, m] = obstacles.surface_of(m, shifted.reshape(-1, 3)).reshape(positions.shape[:2])
    return d


def _matched(scenario: Scenario, path: Path) -> tuple[Scenario, SimResult]:
    return scenario, SimResult.load_npz(path, scenario)


def imported_run(path: Path, fps: float | None = None) -> Run:
    """A trajectory file as a run: its people, its walls as the obstacles, its walkable area;
    `fps` for a file that gives no frame rate."""
    from ..trajectories import read_trajectories
    from ..trajectories.geometry import walkable_of
    from ..trajectories.scene import scenario_of

    imported = read_trajectories(path, fps=fps)
    return Run(path.stem, scenario_of(imported), imported.result, walkable_of(imported))


def _from_folder(folder: Path) -> list[Run]:
    from ..trajectories import is_trajectory_file

    manifest = read_manifest(folder)
    if manifest is None:
        raise ExportError(f"{folder}: no {MANIFEST}: expected a folder written by `vrmlgen batch` or `vrmlgen sweep`")
    runs = []
    for entry in (e for e in manifest["scenarios"] if e["status"] == "ok"):
        source = folder / entry["input"]  # relative to the manifest's folder (an absolute path stays itself)
        if not source.is_file() or sha256_file(source) != entry["sha256"]:
            raise ExportError(f"{folder / MANIFEST}: {source} is missing or changed since the run; run it again")
        if is_trajectory_file(source):  # a batch exports trajectory files as they are: read them again
            runs.append(dataclasses.replace(imported_run(source), label=entry["name"]))
            continue
        variant = (("world.name", entry["name"]), *entry["set"].items()) if "set" in entry else ()  # as sweep.variants built it
        scenario = sweep.build(sweep.changed(read_data(source), source, variant), source)
        runs.append(Run(entry["name"], *_matched(scenario, folder / f"{entry['stem']}{RESULT_ENDING}")))
    if not runs:
        raise ExportError(f"{folder / MANIFEST}: no scenario finished")
    return runs
