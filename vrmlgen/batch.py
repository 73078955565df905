"""Batch runs: many scenarios simulated and exported on any `concurrent.futures.Executor`.

Workers only compute: `run_task` is a picklable top-level function that returns the files' bytes.
The parent writes every file atomically and rewrites `manifest.json` (atomically) after each
finished scenario, so a killed run leaves only complete files and the next run resumes: a scenario
whose input, meshes and options are unchanged and whose outputs are all there is skipped.
"""

from __future__ import annotations

import dataclasses
import glob
import hashlib
import json
import os
import warnings
from concurrent.futures import BrokenExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from . import __version__
from .atomic import safe_stem, write_files
from .errors import ExportError, LooksWrong, NotRead, ScenarioError, VrmlgenError, printable
from .scenario import examples
from .scenario.load import PARSERS, load_scenario, read_data
from .scenario.model import MeshObstacle, Scenario
from .sim import SimResult, simulate
from .export_options import ExportOptions
from .writers import FORMATS

MANIFEST = "manifest.json"
RESULT_ENDING = ".npz"  # every scenario's SimResult, beside its worlds: plots and reports read it


@dataclass(frozen=True)
class Input:
    """One scenario of a batch: a file, or a sweep's variant of one (`scenario` built, `assignments` set)."""

    source: Path
    name: str
    sha256: str
    scenario: Scenario | None = None
    assignments: tuple[tuple[str, object], ...] = ()
    error: str | None = None  # the file could not even be read


@dataclass(frozen=True)
class Task:
    """What a worker needs: everything picklable, no open files."""

    source: Path
    stem: str
    options: ExportOptions
    scenario: Scenario | None = None
    strict: bool = False  # a part of a world that cannot be read fails the scenario (`--strict`)


@dataclass(frozen=True)
class Outcome:
    files: dict[str, bytes] = field(default_factory=dict)
    metrics: list[dict] = field(default_factory=list)
    meshes: dict[str, str] = field(default_factory=dict)
    error: str | None = None
    warnings: tuple[tuple[str, str], ...] = ()  # (kind, message) of the worker's NotRead and LooksWrong warnings, said again by the caller


TOLD = {kind.__name__: kind for kind in (NotRead, LooksWrong)}  # the warnings a worker hands back


@dataclass(frozen=True)
class Report:
    """The manifest's entries in input order, with what this run did to each: ok, skipped or failed."""

    entries: list[dict]
    statuses: list[str]

    def count(self, status: str) -> int:
        return self.statuses.count(status)


def run_task(task: Task) -> Outcome:
    """`_run_task` in a worker: its NotRead and LooksWrong warnings come back in the outcome (for the
    caller to say where its user sees them), a NotRead fails the scenario if `task.strict`."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if task.strict:
            warnings.simplefilter("error", NotRead)
        outcome = _run_task(task)
    told = []
    for said in caught:
        if said.category.__name__ in TOLD:
            told.append((said.category.__name__, str(said.message)))
        else:
            warnings.showwarning(said.message, said.category, said.filename, said.lineno)
    return dataclasses.replace(outcome, warnings=tuple(told))


def _run_task(task: Task) -> Outcome:
    """Load (unless given), simulate and render one scenario, or read and render one trajectory file;
    any failure comes back as its message."""
    try:
        if task.scenario is None and is_trajectory_input(task.source):
            scenario, result, world, walkable = _imported_world(task)
        else:
            scenario = task.scenario or load_scenario(task.source)
            result, walkable = simulate(scenario), None
            world = task.options.world(scenario, result)
        rendered = task.options.render(world, task.stem)
        files = {name: data.encode("utf-8") if isinstance(data, str) else data for name, data in rendered.items()}
        if task.options.trajectories:
            from .trajectories.write import in_memory

            files |= in_memory(result, scenario, task.stem, task.options.trajectories, walkable)
        files[f"{task.stem}{RESULT_ENDING}"] = result.to_npz()
        return Outcome(files=files, metrics=key_metrics(result), meshes=_mesh_hashes(scenario))
    except Exception as error:  # one bad scenario never stops the others: its message is its record
        return Outcome(error=describe(error))


def is_trajectory_input(path) -> bool:
    """Whether a batch input is a trajectory file: a JuPedSim SQLite database, a text file that
    starts as trajectories do (`.txt`; not notes), a Vadere or Viswalk file; never a `.csv` or
    `.npz`, which a batch writes itself."""
    from .trajectories import is_trajectory_file
    from .trajectories.text import looks_like_trajectories

    ending = Path(path).suffix.lower()
    if ending in (".csv", RESULT_ENDING) or not is_trajectory_file(path):
        return False
    return ending != ".txt" or looks_like_trajectories(path)


def _imported_world(task: Task) -> tuple:
    """(scenario, result, world, walkable area) of a trajectory file, with `vrmlgen export`'s
    defaults for one."""
    import dataclasses

    from .trajectories import read_trajectories
    from .trajectories.geometry import walkable_of
    from .trajectories.scene import floor_of, scenario_of

    imported = read_trajectories(task.source)
    options = task.options if task.options.sensors is not None else dataclasses.replace(task.options, sensors=False)
    scenario = scenario_of(imported)
    return scenario, imported.result, options.world(scenario, imported.result, floor_of(imported)), walkable_of(imported)


def key_metrics(result: SimResult) -> list[dict]:
    """Per agent: reached, how the run ended, arrival, |V|, path length, the final distance from the
    goal and the smallest gaps to obstacles and to agents (m)."""
    return [{"agent": m.name, "reached": m.reached, "status": m.status, "arrival_time": m.arrival_time, "V_norm": m.V_norm,
             "path_length": m.path_length, "final_distance": m.final_distance,
             "min_clearance_obstacles": min(m.min_clearance["obstacles"].values(), default=None),
             "min_clearance_agents": m.min_clearance["agents"]} for m in result.metrics]


def describe(error: Exception) -> str:
    """One printable line: a user error as it reads, anything else with its type."""
    text = str(error) if isinstance(error, VrmlgenError) else f"{type(error).__name__}: {error}"
    return printable(" ".join(text.split()))


def sha256_file(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _mesh_hashes(scenario: Scenario) -> dict[str, str]:
    """The files a scenario reads besides itself (meshes; an environment and every file it reads),
    relative to it, with their SHA-256."""
    base = scenario.source.parent if scenario.source else Path.cwd()
    files = [a.mesh for a in scenario.agents if a.mesh] + [o.file for o in scenario.obstacles if isinstance(o, MeshObstacle) and not o.from_environment]
    if scenario.loaded_environment is not None:
        files += [Path(os.path.relpath(f, base.resolve())).as_posix() for f in scenario.loaded_environment.files]
    return {name: sha256_file(base / name) for name in sorted(set(files))}


def find_scenarios(where: str, out: Path) -> list[Path]:
    """Scenario files of a folder (not its subfolders), a glob (`**` recurses), one file or a bundled example, sorted."""
    path = Path(where)
    if path.is_dir():
        found = [p for p in path.iterdir() if p.is_file()]
    elif glob.has_magic(where):
        found = [Path(p) for p in glob.glob(where, recursive=True) if Path(p).is_file()]
    elif path.is_file() or path.parent == Path("."):  # one file, or a bundled example's name
        found = [examples.locate(where)]
    else:
        raise ExportError(f"{where}: no such folder or file")
    manifest = (Path(out) / MANIFEST).resolve()
    files = sorted(p for p in found if (p.suffix.lower() in PARSERS or is_trajectory_input(p)) and p.resolve() != manifest)
    if not files:
        raise ExportError(f"{where}: expected scenario files ({', '.join(PARSERS)}) or trajectory files, found none")
    return files


def file_inputs(paths) -> list[Input]:
    """Each file's hash and name (the scenario's `world.name`, else its stem); unreadable ones carry their error."""
    inputs = []
    for path in paths:
        digest = ""
        try:
            digest = sha256_file(path)
            world = {} if is_trajectory_input(path) else read_data(path).get("world")
        except (OSError, ScenarioError) as error:
            inputs.append(Input(source=path, name=path.stem, sha256=digest, error=describe(error)))
            continue
        name = world.get("name") if isinstance(world, dict) else None
        inputs.append(Input(source=path, name=name if isinstance(name, str) and name.strip() else path.stem, sha256=digest))
    return inputs


def unique_stems(names, endings) -> list[str]:
    """Safe stems, one per name in order; a stem whose files another already claims (ignoring case) gets `-2`, `-3`, ..."""
    taken, stems = set(), []
    for name in names:
        base = stem = safe_stem(name)
        k = 1
        while any(f"{stem}{e}".casefold() in taken for e in endings):
            k += 1
            stem = f"{base}-{k}"
        taken.update(f"{stem}{e}".casefold() for e in endings)
        stems.append(stem)
    return stems


def read_manifest(out: Path) -> dict | None:
    path = Path(out) / MANIFEST
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(manifest.get("scenarios"), list):
            raise ValueError("no list of scenarios")
        return manifest
    except (OSError, ValueError, AttributeError) as error:
        raise ExportError(f"{path}: not a vrmlgen manifest ({error}); remove it or run with --force") from None


def run_batch(inputs: list[Input], out, options: ExportOptions, executor, *, force: bool = False, strict: bool = False, progress=None) -> Report:
    """Run every input not already done on `executor`; write outputs and the manifest as each finishes.

    `progress(entry, status)` is called once per input: status "skipped", "ok" or "failed"."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out}: expected a folder, this is a file")
    header = _header(options)
    previous = None if force else read_manifest(out)
    done = {_identity(e.get("input"), e.get("set", {})): e for e in previous["scenarios"]} if previous and _same_settings(previous, header) else {}
    endings = [FORMATS[f] for f in options.formats] + [RESULT_ENDING]
    stems = unique_stems([i.name for i in inputs], endings)
    entries, statuses, lines, todo = [None] * len(inputs), [None] * len(inputs), [None] * len(inputs), []

    def record(k: int, entry: dict, status: str) -> None:
        entries[k], statuses[k], lines[k] = entry, status, json.dumps(entry)

    for k, (item, stem) in enumerate(zip(inputs, stems)):
        old = done.get(_identity(manifest_path(item.source, out), dict(item.assignments)))
        if item.error:
            record(k, _entry(item, stem, Outcome(error=item.error), out), "failed")
        elif old and _unchanged(old, item, stem, out):
            record(k, old, "skipped")
        else:
            todo.append(k)

    def save() -> None:
        write_files({out / MANIFEST: _manifest_text(header, [line for line in lines if line is not None])})

    save()
    for entry, status in zip(entries, statuses):
        if entry is not None and progress:
            progress(entry, status)
    futures = {}
    try:
        for k in todo:
            futures[executor.submit(run_task, Task(inputs[k].source, stems[k], options, inputs[k].scenario, strict))] = k
        for future in as_completed(futures):
            k = futures[future]
            outcome = _written(out, _outcome(future))
            for kind, message in outcome.warnings:
                warnings.warn(TOLD[kind](message))
            record(k, _entry(inputs[k], stems[k], outcome, out), "failed" if outcome.error else "ok")
            save()
            if progress:
                progress(entries[k], statuses[k])
    except BaseException as error:  # Ctrl-C: what is finished is on disk and in the manifest; drop what waits
        for future in futures:
            future.cancel()
        if isinstance(error, BrokenExecutor):  # the pool broke before it took every task
            raise ExportError(f"the workers cannot run: {describe(error)}") from None
        raise
    _remove_stale(out, previous, entries)
    return Report(entries, statuses)


def _remove_stale(out: Path, previous: dict | None, entries: list[dict]) -> None:
    """The files of the previous run that this one no longer writes (a format dropped, a scenario
    gone), where they are still as that run wrote them; and the folders that leaves empty."""
    kept = {name for entry in entries for name in entry.get("outputs", {})}
    stale = {name: digest for entry in (previous or {}).get("scenarios", []) for name, digest in entry.get("outputs", {}).items()
             if name not in kept}
    for name, digest in sorted(stale.items()):
        path = out / name
        try:
            if out.resolve() in path.resolve().parents and path.is_file() and sha256_file(path) == digest:
                path.unlink()
                for folder in path.parents:
                    if folder == out or any(folder.iterdir()):
                        break
                    folder.rmdir()
        except OSError:  # left as it is: it was the previous run's, and nothing depends on it
            continue


def _outcome(future) -> Outcome:
    try:
        return future.result()
    except Exception as error:  # the worker itself died (killed, out of memory) or the cluster failed it
        return Outcome(error=f"the worker failed: {describe(error)}")


def _written(out: Path, outcome: Outcome) -> Outcome:
    if outcome.error is None:
        try:
            write_files({out / name: data for name, data in outcome.files.items()})
        except ExportError as error:
            return Outcome(error=describe(error))
    return outcome


def manifest_path(source: Path, out: Path) -> str:
    """An input as the manifest names it: relative to the manifest's folder, so that the folder is
    read the same from anywhere (`vrmlgen plot OUT`)."""
    return Path(os.path.relpath(Path(source).resolve(), Path(out).resolve())).as_posix()


def _entry(item: Input, stem: str, outcome: Outcome, out: Path) -> dict:
    entry = {"input": manifest_path(item.source, out)}
    if item.assignments:
        entry["set"] = dict(item.assignments)
    entry |= {"sha256": item.sha256, "name": item.name, "stem": stem, "meshes": outcome.meshes,
              "status": "failed" if outcome.error else "ok"}
    if outcome.error:
        return entry | {"error": outcome.error}
    return entry | {"outputs": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(outcome.files.items())},
                    "metrics": outcome.metrics}


def _manifest_text(header: dict, lines: list[str]) -> str:
    """The manifest's JSON: the settings, then one scenario a line (each encoded once, when it finished)."""
    scenarios = ",\n".join(f"    {line}" for line in lines)
    return json.dumps(header, indent=2)[:-2] + f',\n  "scenarios": [\n{scenarios}\n  ]\n}}\n'


def _header(options: ExportOptions) -> dict:
    """The run's settings as the manifest records them (JSON types); a change of any redoes every scenario."""
    return json.loads(json.dumps({"vrmlgen": __version__, "options": dataclasses.asdict(options)}))


def _identity(input: str, assignments: dict) -> tuple:
    """What a manifest entry and an input are matched by: the file as the manifest names it, and the variant's settings."""
    return input, json.dumps(assignments, sort_keys=True)


def _same_settings(previous: dict, header: dict) -> bool:
    return {k: v for k, v in previous.items() if k != "scenarios"} == header


def _unchanged(entry: dict, item: Input, stem: str, out: Path) -> bool:
    if entry.get("status") != "ok" or entry.get("sha256") != item.sha256 or entry.get("stem") != stem:
        return False
    base = item.source.parent
    try:
        if any(sha256_file(base / name) != digest for name, digest in entry.get("meshes", {}).items()):
            return False
    except OSError:
        return False
    return all((out / name).is_file() for name in entry.get("outputs", {}))
