"""The bundled examples: listed, copied out, and taken by name wherever a scenario is (a file of
that name in the current folder winning)."""

from __future__ import annotations

import json

import pytest

import vrmlgen
from vrmlgen.scenario import examples

from .support import EXAMPLES, run_cli

SCENARIOS = sorted(p.stem for p in EXAMPLES.glob("*.toml"))


def test_the_list_names_every_example_with_its_first_sentence():
    done = run_cli("examples")
    assert done.returncode == 0
    rows = [line.split(None, 1) for line in done.stdout.splitlines()]
    assert [name for name, _ in rows] == SCENARIOS
    assert dict(rows)["doorway"] == "A room whose only door faces away from the goal"  # the header comment's first sentence
    assert dict(rows)["paper_fig10"].startswith("The paper's Fig. 10: agents A1-D1")  # "Fig." ends no sentence


def test_copied_out_examples_are_the_bundled_files_and_run_where_they_land(tmp_path):
    done = run_cli("examples", "--out", tmp_path / "ex")
    assert done.returncode == 0, done.stderr
    copied = sorted(p.relative_to(tmp_path / "ex").as_posix() for p in (tmp_path / "ex").rglob("*") if p.is_file())
    assert copied == sorted([f"{n}.toml" for n in SCENARIOS] + ["meshes/car.obj", "environments/town.x3d"])
    assert all((tmp_path / "ex" / name).read_bytes() == (EXAMPLES / name).read_bytes() for name in copied)
    some = run_cli("examples", "doorway", "u_trap.toml", "--out", tmp_path / "two")
    assert some.returncode == 0 and sorted(p.name for p in (tmp_path / "two").glob("*.toml")) == ["doorway.toml", "u_trap.toml"]
    assert len(vrmlgen.load_scenario(tmp_path / "ex" / "avoidance_road.toml").obstacles) > 0  # its mesh found beside it
    assert len(vrmlgen.load_scenario(tmp_path / "ex" / "town.toml").obstacles) == 42  # and the town its environment


@pytest.mark.parametrize("command", [["check"], ["simulate", "--out", "o"], ["export", "--out", "o", "--format", "x3d"],
                                     ["sweep", "--set", "field.tangential=0,1", "--out", "o", "--format", "x3d"],
                                     ["batch", "--out", "o", "--format", "x3d"]])
def test_every_command_taking_a_scenario_takes_a_name(command, tmp_path):
    done = run_cli(command[0], "ssd_demo", *command[1:], cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    if command[0] == "batch":
        entry, = json.loads((tmp_path / "o" / "manifest.json").read_text())["scenarios"]
        assert (tmp_path / "o" / entry["input"]).resolve() == (EXAMPLES / "ssd_demo.toml").resolve()


def test_a_file_of_that_name_wins_and_a_wrong_name_gets_a_hint(tmp_path):
    (tmp_path / "ssd_demo.toml").write_text((EXAMPLES / "ssd_demo.toml").read_text().replace('name = "Blue"', 'name = "Mine"'))
    for name in ("ssd_demo", "ssd_demo.toml"):
        here = run_cli("check", name, cwd=tmp_path)
        assert here.returncode == 0 and here.stdout.startswith(f"{name if name.endswith('.toml') else 'ssd_demo.toml'}: ok")
    mine = run_cli("simulate", "ssd_demo", "--out", "o", cwd=tmp_path)
    assert [a["name"] for a in json.loads((tmp_path / "o" / "ssd_demo.metrics.json").read_text())["agents"]] == ["Mine"]
    (tmp_path / "elsewhere").mkdir()
    bundled = run_cli("simulate", "ssd_demo", "--out", "b", cwd=tmp_path / "elsewhere")  # no such file there: the example
    assert bundled.returncode == 0 and bundled.stdout.splitlines()[1].split()[0] == "Blue"
    wrong = run_cli("export", "paper_fig1", "--out", "x", cwd=tmp_path)
    assert wrong.returncode == 2 and wrong.stderr == "vrmlgen: error: paper_fig1: no such file, nor a bundled example (did you mean 'paper_fig10'?)\n"
    assert not (tmp_path / "x").exists()
    elsewhere = run_cli("check", "scenes/paper_fig10.toml", cwd=tmp_path)  # a path is a path
    assert elsewhere.returncode == 2 and "cannot read" in elsewhere.stderr


def test_the_api_finds_examples_by_name():
    from vrmlgen.scenario.load import PARSERS

    assert examples.ENDINGS == tuple(PARSERS)
    assert vrmlgen.example("u_trap") == vrmlgen.example("u_trap.toml") == examples.FOLDER / "u_trap.toml"
    with pytest.raises(vrmlgen.ScenarioError, match="did you mean 'corridor'"):
        vrmlgen.example("coridor")
