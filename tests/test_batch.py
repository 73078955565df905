"""`vrmlgen batch`: failures recorded, atomic outputs, the manifest, resuming, names, executors."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from lxml import etree, html

from vrmlgen import batch
from vrmlgen.export_options import ExportOptions
from vrmlgen.cli import main

from .support import EXAMPLES, default_interrupt, run_cli

WALK = """[world]
name = "{name}"
duration = {duration}
[[agents]]
name = "A"
start = [0, 0, 0]
goal = [{goal}, 0, 0]
"""
CROSSING = """[world]
duration = 30
[[agents]]
name = "A"
start = [0, 0, 0]
goal = [20, 0, {k}]
[[agents]]
name = "B"
start = [20, 0, 0]
goal = [0, 0, {k}]
[[obstacles]]
type = "sphere"
name = "Rock"
center = [10, 0, 3]
radius = 1
"""
ENDINGS = (".wrl", ".x3d", ".html", ".npz")


def walk(name, goal=2, duration=8):
    return WALK.format(name=name, goal=goal, duration=duration)


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def manifest(out):
    return json.loads((out / "manifest.json").read_text(encoding="utf-8"))


def visible(out):
    return sorted(p.name for p in out.iterdir() if not p.name.startswith("."))


def assert_complete(out, stem, agent="A"):
    """Each output parses on its own: the VRML header, X3D as XML, the page as HTML, the npz with numpy."""
    assert (out / f"{stem}.wrl").read_text(encoding="utf-8").startswith("#VRML V2.0 utf8")
    assert etree.parse(str(out / f"{stem}.x3d")).getroot().tag == "X3D"
    assert html.parse(str(out / f"{stem}.html")).xpath(f"//x3d//transform[@def='{agent}']")
    with np.load(out / f"{stem}.npz") as data:
        assert data["positions"].ndim == 3 and len(data["positions"]) == len(data["times"])


@pytest.fixture
def folder(tmp_path):
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    (scenarios / "good.toml").write_text(walk("good"))
    (scenarios / "other.json").write_text(json.dumps({"world": {"duration": 8}, "agents": [{"name": "B", "start": [0, 0, 0], "goal": [0, 0, 1.5]}]}))
    (scenarios / "bad.toml").write_text(walk("bad").replace('name = "A"', 'name = "A"\nradius = -1'))
    (scenarios / "broken.toml").write_text("[world\n")
    (scenarios / "notes.txt").write_text("not a scenario")
    return scenarios


def test_batch_records_failures_and_writes_only_whole_outputs(folder, tmp_path):
    out = tmp_path / "out"
    (out).mkdir()
    gone = subprocess.Popen(["true"])  # a process id no longer running
    gone.wait()
    (out / f".good.wrl.{gone.pid}.k3j9x0ab.tmp").write_text("half a file from a killed run")
    (out / ".mine.tmp").write_text("not ours")
    result = run_cli("batch", folder, "--out", out, "--jobs", "2")
    assert result.returncode == 1, result.stderr
    assert result.stderr == ""  # no progress bar off a terminal, no traceback
    lines = result.stdout.splitlines()
    assert [line.split()[:3] for line in lines[1:5]] == [["failed", "-", "bad"], ["failed", "-", "broken"], ["ok", "1/1", "good"],
                                                          ["ok", "1/1", "other"]]
    assert "bad.toml: agents[0].radius: expected a number at least 0.001 m, got -1.0" in lines[1]
    assert "broken.toml: not valid TOML" in lines[2]
    assert lines[-1] == "4 scenarios: 2 ok, 0 skipped, 2 failed"
    assert visible(out) == ["good.html", "good.npz", "good.wrl", "good.x3d", "manifest.json",
                            "other.html", "other.npz", "other.wrl", "other.x3d"]
    assert sorted(p.name for p in out.glob(".*")) == [".mine.tmp"]  # the stale temporary file of an output is gone
    assert_complete(out, "good")
    assert_complete(out, "other", agent="B")

    data = manifest(out)
    assert set(data) == {"vrmlgen", "options", "scenarios"} and data["options"]["formats"] == ["wrl", "x3d", "html"]
    entries = {e["name"]: e for e in data["scenarios"]}
    # inputs relative to the manifest's folder: out/ and scenarios/ are siblings
    assert [e["input"] for e in data["scenarios"]] == [f"../scenarios/{n}" for n in ("bad.toml", "broken.toml", "good.toml", "other.json")]
    for entry in data["scenarios"]:
        assert entry["sha256"] == sha256(folder / entry["input"].rsplit("/", 1)[1])
    assert entries["bad"]["status"] == "failed" and "outputs" not in entries["bad"] and "radius" in entries["bad"]["error"]
    good = entries["good"]
    assert good["outputs"] == {f"good{e}": sha256(out / f"good{e}") for e in (".html", ".npz", ".wrl", ".x3d")}
    (metrics,) = good["metrics"]
    # straight to the goal 2 m away: 1 m at 1 m/s (20 steps of 0.05 s), then within the 1 m slowdown the
    # speed is the distance, so each step keeps 95 % of the gap until it is below the 0.05 m tolerance
    steps = int(np.ceil(np.log(0.05) / np.log(0.95)))
    assert metrics["arrival_time"] == pytest.approx(1 + steps * 0.05) and metrics["reached"]
    assert metrics["V_norm"] == pytest.approx(2 - 0.95**steps, abs=1e-6) and metrics["path_length"] == metrics["V_norm"]
    assert metrics["min_clearance_obstacles"] is None and metrics["min_clearance_agents"] is None


def test_rerun_skips_what_is_unchanged_and_redoes_what_changed(folder, tmp_path):
    out = tmp_path / "out"
    assert run_cli("batch", folder, "--out", out).returncode == 1
    first = manifest(out)
    stamps = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}

    again = run_cli("batch", folder, "--out", out)
    assert again.returncode == 1 and again.stdout.splitlines()[-1] == "4 scenarios: 0 ok, 2 skipped, 2 failed"
    assert manifest(out) == first
    assert all(stamps[p.name] == p.stat().st_mtime_ns for p in out.iterdir() if p.name != "manifest.json")

    (folder / "good.toml").write_text(walk("good", goal=3))
    (folder / "bad.toml").unlink()
    (folder / "broken.toml").unlink()
    changed = run_cli("batch", folder, "--out", out)
    assert changed.returncode == 0
    assert [line.split()[0] for line in changed.stdout.splitlines()[1:3]] == ["ok", "skipped"]
    assert manifest(out)["scenarios"][0]["metrics"][0]["V_norm"] == pytest.approx(3.0, abs=0.05)

    assert run_cli("batch", folder, "--out", out, "--format", "x3d").stdout.splitlines()[-1] == "2 scenarios: 2 ok, 0 skipped, 0 failed"
    assert run_cli("batch", folder, "--out", out, "--format", "x3d", "--force").stdout.splitlines()[-1] == "2 scenarios: 2 ok, 0 skipped, 0 failed"


def test_a_rerun_removes_the_files_it_no_longer_writes_unless_changed_since(folder, tmp_path):
    out = tmp_path / "out"
    (folder / "bad.toml").unlink()
    (folder / "broken.toml").unlink()
    assert run_cli("batch", folder, "--out", out, "--format", "wrl,x3d,xite", "--self-contained").returncode == 0
    assert (out / "x_ite").is_dir() and visible(out) == sorted(["good.npz", "good.wrl", "good.x3d", "good.xite.html", "other.npz", "other.wrl",
                                                                "other.x3d", "other.xite.html", "manifest.json", "x_ite"])
    (out / "other.wrl").write_text("#VRML V2.0 utf8\n# edited by hand\n")
    (out / "notes.txt").write_text("mine")
    (folder / "good.toml").unlink()
    assert run_cli("batch", folder, "--out", out, "--format", "x3d").returncode == 0
    assert visible(out) == ["manifest.json", "notes.txt", "other.npz", "other.wrl", "other.x3d"]  # good's, the page and its runtime gone
    assert (out / "other.wrl").read_text().endswith("# edited by hand\n")


def test_a_changed_mesh_redoes_its_scenario(tmp_path):
    scenarios, out = tmp_path / "scenarios", tmp_path / "out"
    (scenarios / "meshes").mkdir(parents=True)
    (scenarios / "meshes" / "car.obj").write_bytes((EXAMPLES / "meshes" / "car.obj").read_bytes())
    (scenarios / "park.toml").write_text(walk("park") + '[[obstacles]]\ntype = "mesh"\nname = "Car"\nfile = "meshes/car.obj"\ncenter = [1, 0, 6]\n')
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").returncode == 0
    (entry,) = manifest(out)["scenarios"]
    assert entry["meshes"] == {"meshes/car.obj": sha256(scenarios / "meshes" / "car.obj")}
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").stdout.splitlines()[1].startswith("skipped")
    (scenarios / "meshes" / "car.obj").write_text((EXAMPLES / "meshes" / "car.obj").read_text().replace("2.00000000", "2.50000000"))
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").stdout.splitlines()[1].startswith("ok")


@pytest.mark.parametrize("how", ["SIGKILL", "SIGINT"])
def test_a_stopped_run_leaves_whole_files_and_resumes(tmp_path, how):
    scenarios, out, reference = tmp_path / "scenarios", tmp_path / "out", tmp_path / "reference"
    scenarios.mkdir()
    for k in range(10):
        (scenarios / f"s{k}.toml").write_text(CROSSING.format(k=k + 1))
    process = subprocess.Popen([sys.executable, "-m", "vrmlgen", "batch", str(scenarios), "--out", str(out), "--jobs", "1"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=default_interrupt)
    deadline = time.monotonic() + 60
    while not ((out / "manifest.json").exists() and len(manifest(out)["scenarios"]) >= 2) and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(process.pid, getattr(signal, how))
    _, stderr = process.communicate(timeout=60)
    done = manifest(out)["scenarios"]
    assert 2 <= len(done) < 10, "the run was not stopped mid-way"
    if how == "SIGINT":  # Ctrl-C: exit 130 and a word on how to go on, no traceback
        assert process.returncode == 130 and stderr.strip().endswith("run the same command again to resume") and "Traceback" not in stderr
    for entry in done:
        assert entry["status"] == "ok"
        assert all(sha256(out / name) == digest for name, digest in entry["outputs"].items())
    for stem in {p.name.split(".")[0] for p in out.iterdir() if not p.name.startswith((".", "manifest"))}:
        assert_complete(out, stem)  # whatever has its final name is whole, listed in the manifest or not

    resumed = run_cli("batch", scenarios, "--out", out, "--jobs", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert resumed.stdout.splitlines()[-1] == f"10 scenarios: {10 - len(done)} ok, {len(done)} skipped, 0 failed"
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    assert run_cli("batch", scenarios, "--out", reference, "--jobs", "2").returncode == 0
    assert visible(out) == visible(reference)
    assert all((out / name).read_bytes() == (reference / name).read_bytes() for name in visible(reference))


def test_names_stay_inside_out_and_never_overwrite_each_other(tmp_path):
    scenarios, out = tmp_path / "deep" / "scenarios", tmp_path / "deep" / "out"
    scenarios.mkdir(parents=True)
    (scenarios / "a.toml").write_text(walk("../../etc/x", goal=1))
    (scenarios / "b.toml").write_text(walk("../../etc/x", goal=2))
    (scenarios / "c.toml").write_text(walk("../../ETC/X", goal=3))
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").returncode == 0
    stems = [e["stem"] for e in manifest(out)["scenarios"]]
    assert stems == ["_.._etc_x", "_.._etc_x-2", "_.._ETC_X-3"]  # unique even where case is ignored
    assert not (tmp_path / "etc").exists() and not (tmp_path / "deep" / "etc").exists()
    goals = [json.loads(np.load(out / f"{s}.npz")["meta"].item())["metrics"][0]["goal"][0] for s in stems]
    assert goals == [1.0, 2.0, 3.0]


def test_unique_stems_compare_the_files_they_claim():
    endings = [".html", ".xite.html"]
    # "a" claims a.xite.html, which "a.xite" would write as its .html page
    assert batch.unique_stems(["a", "a.xite", "A", "a"], endings) == ["a", "a.xite-2", "A-2", "a-3"]
    assert batch.unique_stems(["/etc/passwd", ".hidden", "", "x y"], [".wrl"]) == ["_etc_passwd", "hidden", "scenario", "x_y"]


def test_any_executor_and_dask_on_a_local_cluster(folder, tmp_path):
    from distributed import LocalCluster

    (folder / "bad.toml").unlink()
    inputs = batch.file_inputs(batch.find_scenarios(str(folder), tmp_path / "threads"))
    with ThreadPoolExecutor(2) as pool:
        report = batch.run_batch(inputs, tmp_path / "threads", ExportOptions(), pool)
    assert report.statuses == ["failed", "ok", "ok"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                      worker_dashboard_address=None) as cluster:
        result = run_cli("batch", folder, "--out", tmp_path / "dask", "--executor", "dask", "--scheduler", cluster.scheduler_address)
    assert result.returncode == 1 and result.stdout.splitlines()[-1] == "3 scenarios: 2 ok, 0 skipped, 1 failed"
    assert visible(tmp_path / "dask") == visible(tmp_path / "threads")
    assert all((tmp_path / "dask" / n).read_bytes() == (tmp_path / "threads" / n).read_bytes() for n in visible(tmp_path / "threads"))


@pytest.mark.parametrize("extra, message", [
    (["--format", "wrl,obj"], "--format: expected some of wrl, x3d, x3dv, wrz, x3dz, x3dvz, html, xite, got 'wrl,obj'"),
    (["--tolerance", "-1"], "--tolerance and --heading-tolerance: expected finite numbers of at least 0"),
    (["--executor", "dask"], "--executor dask: expected --scheduler ADDRESS"),
    (["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler: needs --executor dask"),
])
def test_bad_arguments_exit_2_and_write_nothing(folder, tmp_path, capsys, extra, message):
    out = tmp_path / "out"
    assert main(["batch", str(folder), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vrmlgen: error: {message}") and err.count("\n") == 1
    assert not out.exists()


def test_bad_sources_and_outputs_exit_2(folder, tmp_path, capsys):
    assert main(["batch", str(tmp_path / "missing"), "--out", str(tmp_path / "out")]) == 2
    assert main(["batch", str(folder / "*.txt"), "--out", str(tmp_path / "out")]) == 2
    (tmp_path / "file").write_text("")
    assert main(["batch", str(folder / "good.toml"), "--out", str(tmp_path / "file")]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"vrmlgen: error: {tmp_path / 'missing'}: no such folder or file",
        f"vrmlgen: error: {folder / '*.txt'}: expected scenario files (.toml, .json, .yaml, .yml) or trajectory files, found none",
        f"vrmlgen: error: --out {tmp_path / 'file'}: expected a folder, this is a file"]
    assert not (tmp_path / "out").exists()
    with pytest.raises(SystemExit) as stop:
        main(["batch", str(folder), "--out", str(tmp_path / "out"), "--jobs", "0"])
    assert stop.value.code == 2 and "--jobs: expected a whole number of at least 1" in capsys.readouterr().err


def test_progress_bar_when_forced(folder, tmp_path):
    result = run_cli("batch", folder / "good.toml", "--out", tmp_path / "out", "--progress")
    final = result.stderr.replace("\r", "\n").strip().splitlines()[-1]
    assert "1/1" in final and "ok 1, failed 0, left 0, skipped 0" in final


def test_a_changed_environment_or_a_file_it_inlines_redoes_its_scenario(tmp_path):
    scenarios, out = tmp_path / "scenarios", tmp_path / "out"
    (scenarios / "world").mkdir(parents=True)
    (scenarios / "world" / "shed.wrl").write_text('#VRML V2.0 utf8\nDEF Shed Transform { translation 1 0 6 children Shape { geometry Box { size 1 1 1 } } }\n')
    (scenarios / "world" / "yard.x3d").write_text('<X3D><Scene><Inline url=\'"shed.wrl"\'/></Scene></X3D>')
    (scenarios / "park.toml").write_text(walk("park").replace("[world]\n", '[world]\nenvironment = "world/yard.x3d"\n'))
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").returncode == 0
    (entry,) = manifest(out)["scenarios"]
    assert sorted(entry["meshes"]) == ["world/shed.wrl", "world/yard.x3d"]
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").stdout.splitlines()[1].startswith("skipped")
    (scenarios / "world" / "shed.wrl").write_text((scenarios / "world" / "shed.wrl").read_text().replace("1 0 6", "2 0 6"))
    assert run_cli("batch", scenarios, "--out", out, "--format", "x3d").stdout.splitlines()[1].startswith("ok")


def test_a_world_part_not_read_in_a_worker_is_said_as_the_commands_say_it_and_strict_fails_that_scenario(tmp_path):
    folder, out = tmp_path / "in", tmp_path / "out"
    folder.mkdir()
    (folder / "w.wrl").write_text('#VRML V2.0 utf8\nShape { geometry Box { } }\nInline { url "/nowhere/gate.wrl" }\n')
    (folder / "s.toml").write_text('[world]\nduration = 1\nenvironment = "w.wrl"\n[[agents]]\nname = "A"\nstart = [5, 0, 0]\ngoal = [6, 0, 0]\n')
    (folder / "t.toml").write_text('[world]\nduration = 1\n[[agents]]\nname = "B"\nstart = [0, 0, 0]\ngoal = [1, 0, 0]\n')
    fact = f"{folder / 'w.wrl'}: Inline (line 3): file not found: url '/nowhere/gate.wrl' (looked for /nowhere/gate.wrl, {folder / 'gate.wrl'})"
    read = run_cli("batch", folder, "--out", out, "--format", "x3d", "--quiet")
    assert read.returncode == 0 and read.stderr == f"vrmlgen: warning: {fact}; read without it (--strict refuses it)\n"
    strict = run_cli("batch", folder, "--out", tmp_path / "strict", "--format", "x3d", "--strict")
    assert strict.returncode == 1 and strict.stderr == ""
    entries = {e["name"]: e for e in json.loads((tmp_path / "strict" / "manifest.json").read_text())["scenarios"]}
    assert entries["s"]["status"] == "failed" and entries["s"]["error"] == fact and entries["t"]["status"] == "ok"
