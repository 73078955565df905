"""The input boundary: every user mistake is one printable line, exit 2 and nothing written; every
accepted input gives valid files; nothing is left behind by a failure, a signal or a kill.

One regression test per defect found by mutating scenario files (issue 10)."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest
from lxml import etree

from vrmlgen.cli import main
from vrmlgen.world.names import KEYWORDS  # noqa: F401 (the reserved words)

from .support import default_interrupt, run_cli
from .validators import castle_messages, xsd_errors

BASE = {
    "world": {"duration": 2.0, "time_step": 0.1, "ground": [20.0, 20.0]},
    "agents": [{"name": "A", "start": [-3.0, 0.5, 0.0], "goal": [3.0, 0.5, 0.0], "radius": 0.5}],
    "obstacles": [{"type": "box", "name": "B", "center": [0.0, 1.0, 4.0], "size": [1.0, 2.0, 1.0]}],
}


def scenario(**changes) -> dict:
    """BASE with `changes` applied: keys are dotted paths ("agents.0.radius")."""
    data = json.loads(json.dumps(BASE))
    for path, value in changes.items():
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node[int(key)] if isinstance(node, list) else node[key]
        node[int(last) if isinstance(node, list) else last] = value
    return data


def refused(capsys, tmp_path, args, expected: str):
    """Run the CLI in-process: exit 2, one printable line naming `expected`, nothing in --out."""
    out = tmp_path / "out"
    code = main([*map(str, args), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("vrmlgen: error: "), err
    assert err.isascii() or err.isprintable() or err[:-1].isprintable(), err
    assert expected in err, err
    assert not out.exists()
    return err


def write_json(tmp_path, data, name="scenario.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


# ---- refused in one line -------------------------------------------------------------------

REFUSED = {
    "type is a list": (scenario(**{"obstacles.0.type": ["box"]}), "obstacles[0].type: expected a type among"),
    "type is a table": (scenario(**{"obstacles.0.type": {"a": 1}}), "obstacles[0].type: expected a type among"),
    "integer beyond a float": (scenario(**{"agents.0.start.0": 10**400}), "agents[0].start[0]: expected a number"),
    "huge duration and step": (scenario(**{"world.duration": 1e308, "world.time_step": 1e308}), "world.duration"),
    "tiny radius": (scenario(**{"agents.0.radius": 5e-324}), "agents[0].radius: expected a number at least 0.001"),
    "huge speed": (scenario(**{"agents.0.max_speed": 1e308}), "agents[0].max_speed"),
    "huge arrival tolerance": (scenario(**{"field": {"arrival_tolerance": 1e300}}), "field.arrival_tolerance"),
    "tiny time step": (scenario(**{"world.duration": 1e-10, "world.time_step": 1e-10}), "world.time_step"),
    "huge jitter": (scenario(**{"field": {"jitter": 1e308}}), "field.jitter"),
    "far waypoint": (scenario(**{"obstacles.0.motion": {"waypoints": [[1e200, 1.0, 4.0]]}}), "obstacles[0].motion.waypoints[0][0]"),
    "huge ground": (scenario(**{"world.ground": [1e308, 1.0]}), "world.ground[0]"),
    "far coordinate": (scenario(**{"obstacles.0.center": [1e254, 1.0, 4.0]}), "obstacles[0].center[0]"),
    "tiny size": (scenario(**{"obstacles.0.size": [1e-7, 2.0, 1.0]}), "obstacles[0].size[0]: expected a number at least 0.001"),
    "sub-steps": (scenario(**{"agents.0.radius": 0.001, "agents.0.max_speed": 100.0, "agents.0.sensor_radius": 2.0}), "sub-steps"),
    "fast obstacle": (scenario(**{"obstacles.0.motion": {"waypoints": [[5.0, 1.0, 4.0]], "speed": 1e5}}), "sub-steps"),
    "lone surrogate": (scenario(**{"agents.0.name": "\ud800"}), "agents[0].name: expected text without"),
    "non-character": (scenario(**{"obstacles.0.name": "B\uffff"}), "obstacles[0].name: expected text without"),
    "newline in a name": (scenario(**{"agents.0.name": "A\nB"}), "agents[0].name: expected text without"),
    "escape in a key": ({**BASE, "wor\x1b[31mld": {}}, "unknown key 'wor\\x1b[31mld'"),
}


@pytest.mark.parametrize("name", REFUSED)
def test_bad_values_are_refused_in_one_line(capsys, tmp_path, name):
    data, expected = REFUSED[name]
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data), encoding="utf-8")  # ensure_ascii: surrogates travel as \ud800
    for command in ("check", "export"):
        if command == "check":
            assert main(["check", str(path)]) == 2
            err = capsys.readouterr().err
            assert expected in err and err.count("\n") == 1, err
        else:
            refused(capsys, tmp_path, ["export", path], expected)


def test_a_run_beyond_the_budgets_is_refused_before_it_starts(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("VRMLGEN_MEMORY_BUDGET", "1")  # 100 agents x 100 001 frames x 160 bytes: 1.5 GiB
    agents = [{"name": f"A{k}", "start": [k * 2.0 - 100, 0.5, 0.0], "goal": [k * 2.0 - 100, 0.5, 5.0]} for k in range(100)]
    long_run = scenario(**{"world.duration": 1e4, "world.time_step": 0.1, "world.ground": [300.0, 300.0], "agents": agents})
    err = refused(capsys, tmp_path, ["simulate", write_json(tmp_path, long_run)], "world.duration")
    assert "GiB" in err and "VRMLGEN_MEMORY_BUDGET" in err


def test_a_million_steps_are_refused_before_the_first(capsys, tmp_path):
    lone = scenario(**{"world.duration": 1e6, "world.time_step": 1.0, "agents": BASE["agents"][:1]})
    for command in ("simulate", "export"):  # at about 0.2 ms a step they would run for minutes
        refused(capsys, tmp_path, [command, write_json(tmp_path, lone)],
                "world.duration: expected at most 100000 steps (duration / time_step), got 1000000: shorten the duration or lengthen the time_step")


def test_a_yaml_alias_bomb_is_refused_quickly_and_not_echoed(capsys, tmp_path):
    levels = ["&a [x, x, x, x, x, x, x, x, x]"] + [f"&{c} [{', '.join([f'*{p}'] * 9)}]" for p, c in zip("abcdefgh", "bcdefghi")]
    path = tmp_path / "bomb.yaml"  # 9^9 leaves in the colour, in a few hundred bytes
    path.write_text(f"agents:\n  - {{name: A, start: [0, 0, 0], goal: [1, 0, 0], color: [{', '.join(levels)}]}}\n", encoding="utf-8")
    started = time.perf_counter()
    err = refused(capsys, tmp_path, ["export", path], "agents[0].color: expected a colour")
    assert time.perf_counter() - started < 10 and len(err) < 300


def test_a_yaml_syntax_error_is_one_line(capsys, tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("world:\n  duration: [1, 2\nagents: []\n", encoding="utf-8")
    refused(capsys, tmp_path, ["export", path], "not valid YAML")


def test_unreadable_scenario_paths(capsys, tmp_path):
    os.mkfifo(tmp_path / "pipe.toml")
    refused(capsys, tmp_path, ["export", tmp_path / "pipe.toml"], "not a regular file")
    (tmp_path / "folder.toml").mkdir()
    refused(capsys, tmp_path, ["export", tmp_path / "folder.toml"], "folder.toml: cannot read")
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(65 * 2**20)
    refused(capsys, tmp_path, ["export", big], "larger than")


def test_dev_zero_is_refused_at_once():
    done = subprocess.run([sys.executable, "-m", "vrmlgen", "check", "/dev/zero"], capture_output=True, text=True, timeout=30)
    assert done.returncode == 2 and "expected a scenario file" in done.stderr


def test_bad_saved_results(capsys, tmp_path):
    path = write_json(tmp_path, BASE)
    (tmp_path / "text.npz").write_text("hello")
    with zipfile.ZipFile(tmp_path / "nometa.npz", "w") as z:
        z.writestr("times.npy", b"")
    assert main(["simulate", str(path), "--out", str(tmp_path / "sim"), "--quiet"]) == 0
    good = (tmp_path / "sim" / "scenario.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(good[: len(good) // 2])
    (tmp_path / "dir.npz").mkdir()
    capsys.readouterr()
    for name in ("text.npz", "nometa.npz", "cut.npz", "missing.npz", "dir.npz"):
        refused(capsys, tmp_path, ["export", path, "--result", tmp_path / name], f"{name}: ")


def test_a_result_of_another_scenario_is_refused(capsys, tmp_path):
    """The same agent names are not enough: the result must be a run of this very scenario."""
    path = write_json(tmp_path, BASE)
    assert main(["simulate", str(path), "--out", str(tmp_path / "sim"), "--quiet"]) == 0
    saved = tmp_path / "sim" / "scenario.npz"
    same = {"world.name": "scenario"}  # the name the saved run has (its file's stem), so that only the change differs
    others = {"renamed": (scenario(**{"world.name": "other"}), "a run of scenario 'scenario', not of 'other'"),
              "finer": (scenario(**same, **{"world.time_step": 0.05}), "steps 0.1 s, the scenario's world.time_step is 0.05 s"),
              "moved": (scenario(**same, **{"agents.0.start": [-3.0, 0.5, 1.0]}), "'A' starts 1 m from its start in the scenario")}
    capsys.readouterr()
    for name, (data, expected) in others.items():
        refused(capsys, tmp_path, ["export", write_json(tmp_path, data, f"{name}.json"), "--result", saved], expected)


def test_out_naming_a_file(capsys, tmp_path):
    path = write_json(tmp_path, BASE)
    (tmp_path / "taken").write_text("mine")
    assert main(["export", str(path), "--out", str(tmp_path / "taken")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "taken" in err
    assert (tmp_path / "taken").read_text() == "mine"


def test_a_write_that_fails_midway_removes_the_folders_it_made(tmp_path, monkeypatch):
    from vrmlgen import atomic
    from vrmlgen.errors import ExportError

    def failing(out):
        out.write(b"part")
        raise OSError(28, "No space left on device")

    with pytest.raises(ExportError, match="No space left on device"):
        atomic.write_files({tmp_path / "new" / "deeper" / "a.txt": "whole", tmp_path / "new" / "b.txt": failing})
    assert list(tmp_path.iterdir()) == []


# ---- accepted input gives valid files ------------------------------------------------------

def test_keyword_names_export_valid_worlds(tmp_path):
    names = ["DEF", "USE", "ROUTE", "TO", "IS", "PROTO", "NULL", "TRUE", "FALSE", "field", "eventIn", "initializeOnly", "COMPONENT"]
    agents = [{"name": n, "start": [-8.0 + 1.3 * k, 0.5, -3.0], "goal": [-8.0 + 1.3 * k, 0.5, 3.0]} for k, n in enumerate(names)]
    path = write_json(tmp_path, scenario(agents=agents, **{"world.name": "keywords"}))
    assert main(["export", str(path), "--out", str(tmp_path / "out"), "--format", "wrl,x3d", "--quiet"]) == 0
    defs = {e.get("DEF") for e in etree.parse(str(tmp_path / "out" / "keywords.x3d")).iter() if e.get("DEF")}
    assert defs and not defs & KEYWORDS
    assert not xsd_errors(tmp_path / "out" / "keywords.x3d")
    code, messages = castle_messages(tmp_path / "out" / "keywords.wrl")
    assert code == 0 and not messages.strip(), messages


def test_a_scenario_named_like_a_format(tmp_path, capsys):
    path = write_json(tmp_path, scenario(**{"world.name": "demo.xite"}))
    assert main(["export", str(path), "--out", str(tmp_path / "out"), "--format", "wrl,x3d,html,xite", "--quiet"]) == 0
    made = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert made == ["demo.xite.html", "demo.xite.wrl", "demo.xite.x3d", "demo.xite.xite.html"]
    assert "x3dom" in (tmp_path / "out" / "demo.xite.html").read_text()


def test_a_long_name_gives_legal_file_names(tmp_path):
    for length in (232, 237, 300):
        path = write_json(tmp_path, scenario(**{"world.name": "n" * length}))
        out = tmp_path / f"out{length}"
        assert main(["export", str(path), "--out", str(out), "--quiet"]) == 0
        assert main(["simulate", str(path), "--out", str(out), "--quiet"]) == 0
        assert all(len(p.name.encode()) <= 255 for p in out.iterdir()) and len(list(out.iterdir())) == 6


def test_metrics_are_strict_json_and_the_csv_is_rfc_4180(tmp_path):
    names = ['A,1', 'B "quoted"', "=HYPERLINK(\"http://x\")", "+1", "@sum"]
    agents = [{"name": n, "start": [-8.0 + 3 * k, 0.5, -3.0], "goal": [-8.0 + 3 * k, 0.5, 3.0]} for k, n in enumerate(names)]
    path = write_json(tmp_path, scenario(agents=agents, obstacles=[], **{"world.name": "cells"}))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    json.loads((tmp_path / "out" / "cells.metrics.json").read_text(), parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))
    with open(tmp_path / "out" / "cells.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    width = len(rows[0])
    assert all(len(r) == width for r in rows)
    agent = rows[0].index("name")
    seen = {r[agent] for r in rows[1:]}
    assert seen == {"A,1", 'B "quoted"', "'=HYPERLINK(\"http://x\")", "'+1", "'@sum"}


# ---- nothing left behind -------------------------------------------------------------------

def _slow_export(tmp_path):
    agents = [{"name": f"A{k}", "start": [k * 1.5 - 75.0, 0.5, -20.0], "goal": [75.0 - k * 1.5, 0.5, 20.0], "radius": 0.5} for k in range(100)]
    path = write_json(tmp_path, scenario(agents=agents, obstacles=[], **{"world.duration": 400.0, "world.ground": [200.0, 200.0]}))
    return [sys.executable, "-m", "vrmlgen", "export", str(path), "--out", str(tmp_path / "out"), "--tolerance", "0", "--quiet"]


def _signalled_while_writing(tmp_path, sig):
    """Run the slow export and send `sig` once its temporary files exist: (the process, its stderr),
    or None when it finished before the signal could land (a loaded machine: try again)."""
    out = tmp_path / "out"
    process = subprocess.Popen(_slow_export(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_interrupt)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None and not (out.exists() and any(out.glob(".*.tmp"))):
        time.sleep(0.005)
    assert process.poll() is None, process.communicate()
    process.send_signal(sig)
    _, err = process.communicate(timeout=60)
    finished = out.exists() and sorted(p.name for p in out.iterdir()) == ["scenario.html", "scenario.wrl", "scenario.x3d"]
    return None if finished and process.returncode in (0, -sig) else (process, err)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_a_signal_leaves_no_temporary_file(tmp_path, sig):
    for _ in range(3):
        if (signalled := _signalled_while_writing(tmp_path, sig)) is not None:
            break
        shutil.rmtree(tmp_path / "out")
    assert signalled is not None, "the export finished before every signal"
    process, err = signalled
    if sig == signal.SIGKILL:  # nothing can run at a kill: the next write of the same files removes what it left
        subprocess.run(_slow_export(tmp_path)[:-3] + ["--quiet"], check=True, capture_output=True, timeout=300)
    else:
        assert process.returncode == 130 and "Traceback" not in err, err
    left = list((tmp_path / "out").iterdir()) if (tmp_path / "out").exists() else []
    assert not [p for p in left if p.name.startswith(".")], left


def test_cli_in_a_fresh_process_reports_one_line(tmp_path):
    done = run_cli("export", tmp_path / "missing.toml", "--out", tmp_path / "out")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and not (tmp_path / "out").exists()


def test_numbers_outside_the_encodings_are_refused_by_the_writers():
    from vrmlgen.errors import ExportError
    from vrmlgen.writers import numbers

    with pytest.raises(ExportError):
        numbers.join(np.array([1e300]), 4, " ", " ")
    with pytest.raises(ExportError):
        numbers.join(np.array([np.nan]), 4, " ", " ")
