"""Trajectories in and out: JuPedSim SQLite (versions 1-3), PedPy text and our CSV/NPZ become worlds
whose interpolators replay every frame and hide each person outside its frames; `simulate
--format sqlite,pedpy-txt` files that PedPy reads.

The files are written here from the published schemas (JuPedSim's sqlite_serialization.py,
PedPy's ped_data_archive_loader.py); JuPedSim and PedPy themselves where installed. The worlds
are read back by independent parsers: lxml for .x3d, Castle's tovrmlx3d (to XML, then lxml) for .wrl.
"""

import math
import sqlite3
import subprocess

import numpy as np
import pytest
from lxml import etree

from tests.validators import require_tool, xsd_errors
from vrmlgen.cli import main

FPS = 10.0
FRAMES = 30
RADIUS = 0.2
AREA = "GEOMETRYCOLLECTION (POLYGON ((0 0, 10 0, 10 6, 0 6, 0 0), (4 2, 6 2, 6 4, 4 4, 4 2)))"


def known_paths():
    """{id: {frame: (x, y)}}: person 1 walks +x all along, 5 walks +y in frames 10-20 only, 7 circles from frame 5."""
    paths = {1: {f: (1 + 0.1 * f, 1.0) for f in range(FRAMES)},
             5: {f: (8.0, 1 + 0.2 * (f - 10)) for f in range(10, 21)},
             7: {f: (2 + math.cos(f / 5), 5 + math.sin(f / 5)) for f in range(5, FRAMES)}}
    return paths


def write_jupedsim(path, version=2, paths=None, wkt=AREA, fps=FPS, frame_offset=0, frames=FRAMES):
    """A JuPedSim trajectory file of schema `version`, as JuPedSim writes it (1: geometry(wkt);
    2: geometry(hash, wkt) + frame_data; 3: as 2 without ori_x, ori_y)."""
    paths = known_paths() if paths is None else paths
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL)")
    db.executemany("INSERT INTO metadata VALUES(?, ?)", (("version", str(version)), ("fps", str(fps))))
    orientation = version < 3
    db.execute("CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, pos_x REAL NOT NULL, pos_y REAL NOT NULL"
               + (", ori_x REAL NOT NULL, ori_y REAL NOT NULL)" if orientation else ")"))
    if version == 1:
        db.execute("CREATE TABLE geometry(wkt TEXT NOT NULL)")
        db.execute("INSERT INTO geometry VALUES(?)", (wkt,))
    else:
        db.execute("CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL)")
        db.execute("INSERT INTO geometry VALUES(?, ?)", (12345, wkt))
        db.execute("CREATE TABLE frame_data(frame INTEGER NOT NULL, geometry_hash INTEGER NOT NULL)")
        db.executemany("INSERT INTO frame_data VALUES(?, ?)", ((f + frame_offset, 12345) for f in range(frames)))
    rows = [(f + frame_offset, pid, x, y, 0.0, 1.0) for pid, track in paths.items() for f, (x, y) in track.items()]
    db.executemany(f"INSERT INTO trajectory_data VALUES({', '.join('?' * (6 if orientation else 4))})", [r if orientation else r[:4] for r in rows])
    db.commit()
    db.close()
    return path


def run(*args) -> int:
    """`vrmlgen ARGS` in this process (the imports paid once): its exit code."""
    return main([str(a) for a in args])


# --- reading worlds back, by parsers that are not ours ---

def x3d_tree(path):
    return etree.parse(str(path), etree.XMLParser(no_network=True, load_dtd=False, resolve_entities=False))


def wrl_tree(path):
    """A .wrl as Castle's tovrmlx3d re-encodes it in X3D XML (it keeps DEF names, keys and ROUTEs)."""
    tool = require_tool("tovrmlx3d")
    done = subprocess.run([tool, "--encoding", "xml", str(path)], capture_output=True, timeout=120)
    assert done.returncode == 0 and not done.stderr, done.stderr
    return etree.fromstring(done.stdout, etree.XMLParser(no_network=True, load_dtd=False, resolve_entities=False)).getroottree()


def numbers(text):
    return np.array(text.replace(",", " ").split(), float)


def interpolator(tree, name):
    """(key, keyValue (K, 3)) of the PositionInterpolator DEF'd `name`, or None."""
    found = tree.xpath(f"//PositionInterpolator[@DEF='{name}']")
    if not found:
        return None
    return numbers(found[0].get("key")), numbers(found[0].get("keyValue")).reshape(-1, 3)


def routed(tree, from_node, to_node, to_field):
    return bool(tree.xpath(f"//ROUTE[@fromNode='{from_node}'][@toNode='{to_node}'][@toField='{to_field}']"))


def played(keys, values, fraction):
    """What a PositionInterpolator gives at `fraction` (linear between the keys about it)."""
    return np.array([np.interp(fraction, keys, values[:, d]) for d in range(3)])


HIDDEN = 1e-4  # the scale of a person outside its frames: a 0.2 m body drawn 20 micrometres


def check_world(tree, paths, duration, within=0.02):
    """Every person's interpolators replay each of its frames within `within` m (plan (x, y) is
    (x, radius, -y)) and hide it (scale 1e-4: out of sight) in every other frame; the routes drive them."""
    for pid, track in paths.items():
        name = f"P{pid}"
        keys, values = interpolator(tree, f"{name}_POS")
        assert routed(tree, f"{name}_POS", name, "set_translation")
        visibility = interpolator(tree, f"{name}_VIS")
        always = len(track) == FRAMES
        assert (visibility is None) == always
        if not always:
            assert routed(tree, f"{name}_VIS", name, "set_scale") and routed(tree, "CLOCK", f"{name}_VIS", "set_fraction")
        for frame in range(FRAMES):
            fraction = frame / FPS / duration
            scale = np.ones(3) if visibility is None else played(*visibility, fraction)
            if frame in track:
                x, y = track[frame]
                assert np.linalg.norm(played(keys, values, fraction) - (x, RADIUS, -y)) <= within, (name, frame)
                assert np.array_equal(scale, [1, 1, 1]), (name, frame)
            else:
                assert np.allclose(scale, HIDDEN, rtol=1e-6, atol=0), (name, frame)
        transform = tree.xpath(f"//Transform[@DEF='{name}']")[0]
        hidden_at_start = 0 not in track
        assert (transform.get("scale") is not None and np.allclose(numbers(transform.get("scale")), HIDDEN, rtol=1e-6, atol=0)) == hidden_at_start


@pytest.mark.parametrize("version", [1, 2, 3])
def test_a_jupedsim_file_of_each_version_becomes_worlds_that_replay_every_frame_and_hide_absent_people(tmp_path, version):
    source = write_jupedsim(tmp_path / "walk.sqlite", version)
    assert run("export", source, "--out", tmp_path / "out", "--format", "x3d,wrl", "--tolerance", "0.01", "-q") == 0
    duration = (FRAMES - 1) / FPS
    x3d = x3d_tree(tmp_path / "out" / "walk.x3d")
    assert xsd_errors(tmp_path / "out" / "walk.x3d") == []
    check_world(x3d, known_paths(), duration)
    assert float(x3d.xpath("//TimeSensor[@DEF='CLOCK']")[0].get("cycleInterval")) == pytest.approx(duration)
    check_world(wrl_tree(tmp_path / "out" / "walk.wrl"), known_paths(), duration)
    # the walkable area: a floor of its 56 m2 (a 10 x 6 hall less a 2 x 2 pillar) and a wall along each of its 8 edges
    floor = x3d.xpath("//Transform[@DEF='GROUND']//IndexedFaceSet")[0]
    points = numbers(floor.xpath("Coordinate")[0].get("point")).reshape(-1, 3)
    faces = numbers(floor.get("coordIndex")).astype(int).reshape(-1, 4)[:, :3]
    (u, v), (s, t) = (points[faces[:, 1]] - points[faces[:, 0]])[:, [0, 2]].T, (points[faces[:, 2]] - points[faces[:, 0]])[:, [0, 2]].T
    assert np.sum(np.abs(u * t - v * s)) / 2 == pytest.approx(56.0)
    walls = x3d.xpath("//Transform[starts-with(@DEF, 'WALL')]/Shape/Box")
    assert len(walls) == 8 and {float(numbers(w.get("size"))[1]) for w in walls} == {2.0}


def test_a_trajectory_file_becomes_classic_encoded_and_gzipped_worlds_that_replay_it(tmp_path):
    """As every export: X3D's classic encoding and the gzipped formats (read back by Castle's tovrmlx3d, and gzip + lxml)."""
    import gzip

    source = write_jupedsim(tmp_path / "walk.sqlite")
    assert run("export", source, "--out", tmp_path / "out", "--format", "x3dv,x3dz,wrz", "-q") == 0
    duration = (FRAMES - 1) / FPS
    for name in ("walk.x3dv", "walk.wrz"):
        check_world(wrl_tree(tmp_path / "out" / name), known_paths(), duration)
    xml = gzip.decompress((tmp_path / "out" / "walk.x3dz").read_bytes())
    check_world(etree.fromstring(xml, etree.XMLParser(no_network=True, load_dtd=False, resolve_entities=False)).getroottree(), known_paths(), duration)


def test_the_wall_height_and_a_frame_offset_are_honoured(tmp_path):
    """Frames counted from 100 play from t = 0; --wall-height sets the walls' height."""
    source = write_jupedsim(tmp_path / "late.sqlite", 2, frame_offset=100)
    assert run("export", source, "--out", tmp_path, "--format", "x3d", "--wall-height", "3.5", "--radius", "0.25", "-q") == 0
    tree = x3d_tree(tmp_path / "late.x3d")
    keys, values = interpolator(tree, "P1_POS")
    assert keys[0] == 0 and np.allclose(values[0], (1.0, 0.25, -1.0))
    assert {float(numbers(w.get("size"))[1]) for w in tree.xpath("//Transform[starts-with(@DEF, 'WALL')]/Shape/Box")} == {3.5}


def test_the_reader_gives_the_rows_positions_headings_and_frames(tmp_path):
    from vrmlgen.trajectories import read_trajectories

    imported = read_trajectories(write_jupedsim(tmp_path / "walk.sqlite", 2))
    result = imported.result
    assert result.agent_names == ("P1", "P5", "P7")
    assert result.frames.tolist() == [[0, 29], [10, 20], [5, 29]]
    assert np.allclose(result.times, np.arange(FRAMES) / FPS)
    assert np.allclose(result.positions[12, 1], (8.0, RADIUS, -1.4))  # (x, radius, -y) of person 5 at frame 12
    assert np.allclose(result.positions[0, 1], (8.0, RADIUS, -1.0)) and np.allclose(result.positions[29, 1], (8.0, RADIUS, -3.0))  # held
    assert np.allclose(result.headings[:, 0], 0.0) and np.allclose(result.headings[:, 1], math.pi / 2)  # facing where they walk: +x, the plan's +y
    assert imported.geometry.area == pytest.approx(56.0)


def test_a_gap_in_a_persons_frames_is_interpolated(tmp_path):
    from vrmlgen.trajectories import read_trajectories

    paths = {1: {0: (0.0, 0.0), 1: (1.0, 0.0), 4: (4.0, 3.0)}, 2: {f: (0.0, 5.0) for f in range(5)}}
    result = read_trajectories(write_jupedsim(tmp_path / "gap.sqlite", 2, paths)).result
    assert np.allclose(result.positions[2:4, 0, [0, 2]], [[2.0, -1.0], [3.0, -2.0]])
    assert result.frames.tolist() == [[0, 4], [0, 4]]


def test_pedpy_text_with_its_header_and_with_fps(tmp_path):
    from vrmlgen.trajectories import read_trajectories

    lines = ["#description: bottleneck", "#framerate: 16", "#x/cm y/cm z/cm", "#ID\tFR\tX\tY\tZ"]
    lines += [f"{pid}\t{f}\t{100 * x:.4f}\t{100 * y:.4f}\t170.0" for pid, track in known_paths().items() for f, (x, y) in track.items()]
    text = tmp_path / "archive.txt"
    text.write_text("\n".join(lines) + "\n")
    result = read_trajectories(text).result
    assert np.allclose(result.times[:2], [0, 1 / 16]) and result.frames.tolist() == [[0, 29], [10, 20], [5, 29]]
    assert np.allclose(result.positions[12, 1], (8.0, RADIUS, -1.4))
    text.write_text("\n".join(lines[3:]) + "\n")
    assert run("export", text, "--out", tmp_path / "none", "--format", "x3d") == 2 and not (tmp_path / "none").exists()
    assert run("export", text, "--out", tmp_path / "out", "--format", "x3d", "--fps", "10", "-q") == 0
    check_world(x3d_tree(tmp_path / "out" / "archive.x3d"), {k: {f: (100 * x, 100 * y) for f, (x, y) in t.items()} for k, t in known_paths().items()},
                (FRAMES - 1) / 10, within=0.01)  # metres without the header's unit line: the cm numbers as metres


def test_pedpy_reads_the_text_file_as_we_do(tmp_path):
    pedpy = pytest.importorskip("pedpy")
    lines = ["#framerate: 10", "# x/m"] + [f"{pid} {f} {x:.6f} {y:.6f} 0" for pid, t in known_paths().items() for f, (x, y) in t.items()]
    text = tmp_path / "a.txt"
    text.write_text("\n".join(lines) + "\n")
    theirs = pedpy.load_trajectory_from_txt(trajectory_file=text).data.sort_values(["frame", "id"])
    from vrmlgen.trajectories import read_trajectories

    ours = read_trajectories(text).result
    column = {name: k for k, name in enumerate(ours.agent_names)}
    rows = ours.positions[theirs.frame.to_numpy(), [column[f"P{i}"] for i in theirs.id]]
    assert np.allclose(rows[:, 0], theirs.x) and np.allclose(-rows[:, 2], theirs.y)
    assert len(theirs) == ours.present().sum()


def test_a_real_jupedsim_run_with_an_exit_exports_each_person_within_its_frames(tmp_path):
    """JuPedSim's own simulation and SqliteTrajectoryWriter: people leave by an exit (their rows
    end), the world replays the rows and hides each after its last."""
    jps = pytest.importorskip("jupedsim")
    from shapely import Polygon

    area = Polygon([(0, 0), (12, 0), (12, 4), (0, 4)])
    output = tmp_path / "jps.sqlite"
    simulation = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=area,
                                trajectory_writer=jps.SqliteTrajectoryWriter(output_file=output, every_nth_frame=5))
    exit_ = simulation.add_exit_stage([(11, 1), (12, 1), (12, 3), (11, 3)])
    journey = simulation.add_journey(jps.JourneyDescription([exit_]))
    for start, speed in (((1.0, 2.0), 1.2), ((3.0, 1.0), 0.8), ((5.0, 3.0), 1.0)):
        simulation.add_agent(jps.CollisionFreeSpeedModelAgentParameters(journey_id=journey, stage_id=exit_, position=start, desired_speed=speed))
    while simulation.agent_count() > 0 and simulation.iteration_count() < 3000:
        simulation.iterate()
    del simulation  # the writer commits its rows
    with sqlite3.connect(output) as db:
        rows = db.execute("SELECT frame, id, pos_x, pos_y FROM trajectory_data").fetchall()
        frames = db.execute("SELECT MAX(frame) FROM trajectory_data").fetchone()[0] + 1
    paths = {}
    for frame, pid, x, y in rows:
        paths.setdefault(pid, {})[int(frame)] = (x, y)
    assert len(paths) == 3 and len({max(t) for t in paths.values()}) == 3  # each left at its own frame
    assert run("export", output, "--out", tmp_path / "out", "--format", "x3d", "-q") == 0
    tree = x3d_tree(tmp_path / "out" / "jps.x3d")
    global FRAMES, FPS
    saved = FRAMES, FPS
    FRAMES, FPS = frames, 100 / 5  # JuPedSim steps 0.01 s; every 5th frame is written
    try:
        check_world(tree, paths, (frames - 1) / FPS)
    finally:
        FRAMES, FPS = saved


# --- out: simulate --format sqlite,pedpy-txt ---

def csv_rows(path):
    """{(time index, name): (x, z)} of a `vrmlgen simulate` CSV, and its names in order."""
    import csv

    with open(path, newline="") as file:
        rows = list(csv.reader(file))[1:]
    times = sorted({float(r[0]) for r in rows})
    names = list(dict.fromkeys(r[1] for r in rows))
    return {(times.index(float(t)), name): (float(x), float(z)) for t, name, x, _, z in rows}, names, times


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """The bundled doorway example simulated into every trajectory format."""
    out = tmp_path_factory.mktemp("doorway")
    assert run("simulate", "doorway", "--out", out, "--format", "csv,npz,sqlite,pedpy-txt", "-q") == 0
    return out


def test_the_sqlite_file_has_jupedsims_version_2_schema_and_the_csvs_rows(simulated):
    rows, names, times = csv_rows(simulated / "doorway.csv")
    with sqlite3.connect(simulated / "doorway.sqlite") as db:
        tables = {name: [c[1] for c in db.execute(f"PRAGMA table_info({name})")] for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        meta = dict(db.execute("SELECT key, value FROM metadata"))
        data = db.execute("SELECT frame, id, pos_x, pos_y FROM trajectory_data").fetchall()
        frame_data = db.execute("SELECT COUNT(*), MIN(frame), MAX(frame) FROM frame_data").fetchone()
    assert tables["trajectory_data"] == ["frame", "id", "pos_x", "pos_y", "ori_x", "ori_y"]
    assert tables["geometry"] == ["hash", "wkt"] and tables["frame_data"] == ["frame", "geometry_hash"]
    assert meta["version"] == "2" and float(meta["fps"]) == pytest.approx(1 / (times[1] - times[0]))
    assert frame_data == (len(times), 0, len(times) - 1)
    assert len(data) == len(rows)
    for frame, pid, x, y in data:
        assert rows[frame, names[pid - 1]] == pytest.approx((x, -y), abs=1e-6)


def test_pedpy_and_jupedsim_read_the_sqlite_file_with_the_csvs_agents_and_frames(simulated):
    pedpy = pytest.importorskip("pedpy")
    rows, names, times = csv_rows(simulated / "doorway.csv")
    data = pedpy.load_trajectory_from_jupedsim_sqlite(trajectory_file=simulated / "doorway.sqlite")
    assert data.frame_rate == pytest.approx(1 / (times[1] - times[0]))
    assert sorted(data.data.id.unique()) == list(range(1, len(names) + 1))
    assert sorted(zip(data.data.frame, data.data.id)) == sorted((f, names.index(n) + 1) for f, n in rows)
    for frame, pid, x, y in zip(data.data.frame, data.data.id, data.data.x, data.data.y):
        assert rows[frame, names[pid - 1]] == pytest.approx((x, -y), abs=1e-6)
    area = pedpy.load_walkable_area_from_jupedsim_sqlite(trajectory_file=simulated / "doorway.sqlite")
    assert all(area.polygon.covers(p) for p in data.data.point)  # every person walks inside the walkable area
    text = pedpy.load_trajectory_from_txt(trajectory_file=simulated / "doorway.txt")
    assert text.frame_rate == data.frame_rate and sorted(zip(text.data.frame, text.data.id)) == sorted(zip(data.data.frame, data.data.id))
    assert np.allclose(text.data.sort_values(["frame", "id"]).x, data.data.sort_values(["frame", "id"]).x, atol=1e-6)
    jupedsim = pytest.importorskip("jupedsim")
    recording = jupedsim.Recording(str(simulated / "doorway.sqlite"))
    assert recording.num_frames == len(times) and recording.fps == pytest.approx(data.frame_rate)
    assert [a.id for a in recording.frame(0).agents] == list(range(1, len(names) + 1))


@pytest.mark.parametrize("ending", ["sqlite", "txt", "csv", "npz"])
def test_each_file_of_a_run_exports_a_world_of_the_runs_positions(simulated, tmp_path, ending):
    rows, names, times = csv_rows(simulated / "doorway.csv")
    assert run("export", simulated / f"doorway.{ending}", "--out", tmp_path, "--format", "x3d", "--tolerance", "0", "-q") == 0
    tree = x3d_tree(tmp_path / "doorway.x3d")
    for k, name in enumerate(names):
        own = name if ending in ("csv", "npz") else f"P{k + 1}"
        keys, values = interpolator(tree, f"{own}_POS")
        assert len(keys) == len(times)
        track = np.array([rows[f, name] for f in range(len(times))])
        assert np.allclose(values[:, [0, 2]], track, atol=1e-4)  # 4 decimals in the file


def test_a_result_with_frames_writes_csv_rows_and_npz_frames_of_the_agents_present(tmp_path):
    from vrmlgen.sim.result import SimResult

    result = write_result()
    text = result.to_csv().splitlines()
    assert text[1:] == ["0,A,0,0,0", "0.5,A,1,0,0", "0.5,B,5,0,-1", "1,B,6,0,-1"]  # B from frame 1, A to frame 1
    result.save_npz(tmp_path / "r.npz")
    assert SimResult.load_npz(tmp_path / "r.npz").frames.tolist() == [[0, 1], [1, 2]]


def write_result():
    """Two agents over three frames: A in frames 0-1, B in frames 1-2."""
    from vrmlgen.sim.result import SimResult

    positions = np.array([[[0, 0, 0], [5, 0, -1]], [[1, 0, 0], [5, 0, -1]], [[1, 0, 0], [6, 0, -1]]], float)
    flags = np.zeros((3, 2), bool)
    return SimResult(name="r", times=np.array([0.0, 0.5, 1.0]), positions=positions, headings=np.zeros((3, 2)), agent_names=("A", "B"),
                     obstacle_names=(), dynamic_names=(), obstacle_positions=np.zeros((3, 0, 3)), spd_detect=flags, ssd_detect=flags,
                     frames=np.array([[0, 1], [1, 2]]))


# --- bad input: one line naming the file and the table or line, exit 2, nothing written ---

def sqlite_file(path, statements):
    db = sqlite3.connect(path)
    for statement in statements:
        db.execute(statement)
    db.commit()
    db.close()
    return path


SCHEMA = ["CREATE TABLE metadata(key TEXT, value TEXT)", "INSERT INTO metadata VALUES('version', '2'), ('fps', '10')",
          "CREATE TABLE geometry(hash INTEGER, wkt TEXT)", f"INSERT INTO geometry VALUES(1, '{AREA}')",
          "CREATE TABLE trajectory_data(frame INTEGER, id INTEGER, pos_x REAL, pos_y REAL, ori_x REAL, ori_y REAL)",
          "INSERT INTO trajectory_data VALUES(0, 1, 1, 1, 1, 0), (1, 1, 2, 1, 1, 0), (0, 2, 3, 3, 1, 0)"]
BAD_FILES = {
    "no tables": (["CREATE TABLE other(a)"], "no table 'metadata'"),
    "unknown version": ([*SCHEMA, "UPDATE metadata SET value = '9' WHERE key = 'version'"], "table metadata: schema version 9 is not one vrmlgen reads"),
    "NaN position": ([*SCHEMA, "INSERT INTO trajectory_data VALUES(1, 2, NULL, 3, 1, 0)"], "table trajectory_data (frame 1, id 2): the position of person 2 in frame 1 is not a finite number"),
    "id twice in a frame": ([*SCHEMA, "INSERT INTO trajectory_data VALUES(1, 1, 2.5, 1, 1, 0)"], "table trajectory_data (frame 1, id 1): person 1 appears twice in frame 1"),
    "text for a position": ([*SCHEMA, "INSERT INTO trajectory_data VALUES(1, 2, 'far', 3, 1, 0)"], "table trajectory_data: a row that is not whole frame and id numbers"),
    "unreadable WKT": ([*SCHEMA, "UPDATE geometry SET wkt = 'POLYGON ((0 0, 1 0'"], "table geometry: unreadable WKT"),
    "no fps": ([*SCHEMA, "DELETE FROM metadata WHERE key = 'fps'"], "table metadata: no number 'fps'"),
}


def refused(capsys, *args) -> str:
    """The one line `vrmlgen ARGS` refuses with (exit 2, no traceback)."""
    assert run(*args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("case", BAD_FILES)
def test_a_bad_jupedsim_file_is_refused_in_one_line_and_nothing_is_written(tmp_path, capsys, case):
    statements, message = BAD_FILES[case]
    source = sqlite_file(tmp_path / "bad.sqlite", statements)
    err = refused(capsys, "export", source, "--out", tmp_path / "out", "--format", "x3d,wrl")
    assert err.startswith(f"vrmlgen: error: {source}: {message}")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("lines, message", [
    (["#framerate: 10", "1 0 0 0 0", "1 2 1 0 0", "1 1 2 0 0"], "line 4: frames out of order: person 1's frame 1 comes after its frame 2"),
    (["#framerate: 10", "1 0 0 0 0", "1 1 nan 0 0"], "line 3: the position of person 1 in frame 1 is not a finite number"),
    (["#framerate: 10", "1 0 0 0 0", "1 0 1 0 0"], "line 3: person 1 appears twice in frame 0"),
    (["#framerate: 10", "1 0 0 0 0", "1 one 1 0 0"], "line 3: expected ID FR X Y Z numbers"),
])
def test_a_bad_text_file_is_refused_naming_its_line(tmp_path, capsys, lines, message):
    source = tmp_path / "bad.txt"
    source.write_text("\n".join(lines) + "\n")
    assert message in refused(capsys, "export", source, "--out", tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_not_a_database_and_a_missing_pedpy_are_refused(tmp_path, capsys, monkeypatch):
    source = tmp_path / "noise.sqlite"
    source.write_bytes(b"not a database at all\n" * 10)
    assert f"{source}: not a readable JuPedSim SQLite file" in refused(capsys, "export", source, "--out", tmp_path / "out")
    monkeypatch.setitem(__import__("sys").modules, "pedpy", None)  # as if not installed
    vadere = tmp_path / "run.traj"
    vadere.write_text("pedestrianId simTime startX startY\n1 0 0 0\n")
    assert "pip install pedpy (or '.[pedpy]' in the source folder)" in refused(capsys, "export", vadere, "--out", tmp_path / "out", "--fps", "10")


def test_a_pathfinder_csv_comes_in_through_pedpys_loader(tmp_path):
    pytest.importorskip("pedpy")
    from vrmlgen.trajectories import read_trajectories

    source = tmp_path / "pathfinder.csv"
    source.write_text("id,t,x,y\n" + "".join(f"{pid},{k * 0.5},{0.3 * k},{pid}\n" for k in range(8) for pid in (1, 2) if pid == 1 or k >= 2))
    result = read_trajectories(source).result
    assert result.agent_names == ("P1", "P2") and result.frames.tolist() == [[0, 7], [2, 7]]
    assert np.allclose(result.times[1], 0.5) and np.allclose(result.positions[3, 1], (0.9, RADIUS, -2.0))


def test_vadere_and_viswalk_files_come_in_through_pedpys_loaders(tmp_path):
    """Vadere's events (a person at x = simTime - its start, every 0.4 s) resampled at --fps 10, and
    Viswalk's rows every 0.5 s, as PedPy's loaders read them."""
    pytest.importorskip("pedpy")
    from vrmlgen.trajectories import read_trajectories

    rows = ["pedestrianId simTime endTime-PID1 startX-PID1 startY-PID1 endX-PID1 endY-PID1"]
    rows += [f"{pid} {t0 + 0.4 * k:.1f} {t0 + 0.4 * (k + 1):.1f} {0.4 * k:.1f} {y} {0.4 * (k + 1):.1f} {y}" for pid, y, t0 in ((1, 1.0, 0.0), (2, 3.0, 0.4))
             for k in range(6)]
    (tmp_path / "run.traj").write_text("\n".join(rows) + "\n")
    vadere = read_trajectories(tmp_path / "run.traj", fps=10).result
    assert vadere.agent_names == ("P1", "P2") and vadere.frames.tolist() == [[0, 20], [4, 24]]
    assert np.allclose(vadere.positions[[5, 10], 0], [(0.5, RADIUS, -1.0), (1.0, RADIUS, -1.0)])  # between events, linearly
    assert np.allclose(vadere.positions[9, 1], (0.5, RADIUS, -3.0))
    lines = ["$VISION", "* Table: Pedestrians In Network", "*", "$PEDESTRIAN:SIMSEC;NO;COORDCENTX;COORDCENTY"]
    lines += [f"{k * 0.5:.1f};{pid};{0.25 * k:.2f};{pid}.0" for k in range(6) for pid in (1, 2) if pid == 1 or k >= 2]
    (tmp_path / "run.pp").write_text("\n".join(lines) + "\n")
    viswalk = read_trajectories(tmp_path / "run.pp").result
    assert viswalk.agent_names == ("P1", "P2") and viswalk.frames.tolist() == [[0, 5], [2, 5]]
    assert np.allclose(viswalk.times, np.arange(6) * 0.5) and np.allclose(viswalk.positions[:, 0, 0], 0.25 * np.arange(6))
    assert np.allclose(viswalk.positions[3, 1], (0.75, RADIUS, -2.0))


# --- PedPy's analyses ---

def test_report_gives_pedpys_n_t_flow_density_and_speed_of_a_file_of_known_walkers(tmp_path, capsys):
    """Ten people in a line 1 m apart walk +x at 1 m/s along a 2 m wide corridor: person k (x = k - 5
    at frame 0, 10 frames/s) passes x = 5 at frame 100 - 10k (PedPy counts it in the frame after);
    in a 4 m stretch wholly inside the line each Voronoi cell is 1 m x 2 m: 0.5 persons/m2, at 1 m/s."""
    pytest.importorskip("pedpy")
    import csv

    paths = {k + 1: {f: (-5 + f / 10 + k, 1.0) for f in range(110)} for k in range(10)}
    source = write_jupedsim(tmp_path / "corridor.sqlite", 2, paths, wkt="GEOMETRYCOLLECTION (POLYGON ((-10 0, 30 0, 30 2, -10 2, -10 0)))",
                            frames=110)
    assert run("report", source, "--out", tmp_path / "out", "--line", "5,0,5,2", "--area", "2,0,6,2", "-q") == 0
    with open(tmp_path / "out" / "corridor.n-t.csv") as file:
        n_t = [(int(r["frame"]), int(r["cumulative_pedestrians"])) for r in csv.DictReader(file)]
    steps = [frame for (frame, count), (_, before) in zip(n_t[1:], n_t) if count > before]
    assert steps == [100 - 10 * k + 1 for k in range(9, -1, -1)] and n_t[-1][1] == 10
    with open(tmp_path / "out" / "corridor.area.csv") as file:
        area = {int(r["frame"]): (float(r["density"]), float(r["speed"])) for r in csv.DictReader(file)}
    assert all(area[f] == pytest.approx((0.5, 1.0)) for f in range(25, 66))  # the stretch [2, 6] wholly inside the line (from x = 1.5 to 6.5)
    report = (tmp_path / "out" / "corridor.report.md").read_text()
    assert "| 10 | 1.1 s | 10.1 s |" in report and "| 0.5 1/m² |" in report
    for figure in ("n-t", "density", "speed", "fundamental-diagram"):
        assert (tmp_path / "out" / f"corridor.{figure}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "found no door" in refused(capsys, "report", source, "--out", tmp_path / "none")  # a corridor, and nobody leaves early
    assert "--line: expected two different ends" in refused(capsys, "report", source, "--out", tmp_path / "none", "--line", "1,1,1,1")
    assert not (tmp_path / "none").exists()


BOTTLENECK = [(0, 0), (10, 0), (10, 3.4), (12, 3.4), (12, 0), (20, 0), (20, 8), (12, 8), (12, 4.6), (10, 4.6), (10, 8), (0, 8)]
TWO_ROOMS = "POLYGON ((0 0, 6 0, 6 1.4, 6.2 1.4, 6.2 0, 12 0, 12 4, 6.2 4, 6.2 2.6, 6 2.6, 6 4, 0 4, 0 0))"  # a 1.2 m door in a 0.2 m wall


def door_lines(area):
    from vrmlgen.trajectories.places import _doors

    return [tuple(np.round(np.array(line.coords).ravel(), 3)) for _, _, line in _doors(area)]  # to the millimetre


def test_doors_are_the_passages_between_wider_parts_crossed_at_their_middle():
    """A 2 m deep, 1.2 m wide passage between two rooms (JuPedSim's bottleneck), a 1.2 m door in a
    thin wall, the doorway example's door; the 2 m gaps beside a pillar that split a room in two
    are doors, a 1 m gap between a pillar and a wall of one room, a corner and a corridor are not."""
    import shapely

    from vrmlgen.scenario.load import load_scenario
    from vrmlgen.trajectories.geometry import walkable_area

    assert door_lines(shapely.Polygon(BOTTLENECK, holes=[[(4, 3), (5, 3), (5, 5), (4, 5)]])) == [(11, 3.4, 11, 4.6)]
    assert door_lines(shapely.from_wkt(TWO_ROOMS)) == [(6.1, 1.4, 6.1, 2.6)]
    assert door_lines(walkable_area(load_scenario("examples/doorway.toml"))) == [(-4, -0.6, -4, 0.6)]  # its west wall's door, in the plan
    assert sorted(door_lines(shapely.from_wkt(AREA).geoms[0])) == [(5, 0, 5, 2), (5, 4, 5, 6)]
    assert door_lines(shapely.Polygon([(0, 0), (10, 0), (10, 6), (0, 6)], holes=[[(4, 1), (6, 1), (6, 2), (4, 2)]])) == []  # the 4 m way round it
    assert door_lines(shapely.box(0, 0, 40, 2)) == [] and door_lines(shapely.box(0, 0, 8, 6)) == []


def two_rooms_file(path):
    """Six people 0.4 s apart walk +x at 2 m/s through TWO_ROOMS' door (x = 6.1) and leave at x = 10:
    person k (from 0) is at x = 3 at frame 4k (10 frames/s), past the door at frame 4k + 16
    (x = 6.2), past x = 9.5 at frame 4k + 33 (x = 9.6); its last frame 4k + 35."""
    paths = {k + 1: {f: (3 + 0.2 * (f - 4 * k), 1.6 + 0.16 * k) for f in range(4 * k, 4 * k + 36)} for k in range(6)}
    return write_jupedsim(path, 2, paths, wkt=TWO_ROOMS, frames=56)


def test_exits_are_where_people_leave_before_the_end_and_lines_face_the_way_they_come(tmp_path):
    import shapely

    from vrmlgen.trajectories import read_trajectories
    from vrmlgen.trajectories.geometry import walkable_of
    from vrmlgen.trajectories.places import find_places

    imported = read_trajectories(two_rooms_file(tmp_path / "two.sqlite"))
    door, exit_ = find_places(imported.result, walkable_of(imported))
    assert door.name == "door 1" and np.allclose(door.line, (6.1, 1.4, 6.1, 2.6))
    assert shapely.equals_exact(shapely.normalize(door.area), shapely.normalize(shapely.box(4.1, 1.4, 6.1, 2.6)), 1e-9)  # 2 m on the side they come from
    # five leave early; the last one's frame ends the file where they left: 0.5 m before x = 10, 0.5 m past the outermost (y 1.6 to 2.4)
    assert exit_.name == "exit 1" and np.allclose(exit_.line, (9.5, 1.1, 9.5, 2.9))
    assert shapely.equals_exact(shapely.normalize(exit_.area), shapely.normalize(shapely.box(7.5, 1.1, 9.5, 2.9)), 1e-9)


def test_report_finds_the_door_and_the_exit_and_counts_each_crossing_by_pedpy(tmp_path):
    """PedPy counts a person in the frame of its first position past the line; Voronoi speeds are
    each person's 2 m/s."""
    pytest.importorskip("pedpy")
    import csv

    assert run("report", two_rooms_file(tmp_path / "two.sqlite"), "--out", tmp_path / "out", "-q") == 0
    with open(tmp_path / "out" / "two.n-t.csv") as file:
        rows = list(csv.DictReader(file))
    for place, after in (("door 1", 16), ("exit 1", 33)):
        counts = [int(r["cumulative_pedestrians"]) for r in rows if r["place"] == place]
        assert [f for f in range(1, len(counts)) if counts[f] > counts[f - 1]] == [4 * k + after for k in range(6)], place
    with open(tmp_path / "out" / "two.area.csv") as file:
        speeds = [float(r["speed"]) for r in csv.DictReader(file) if r["place"] == "door 1" and float(r["density"]) > 0]
    assert speeds and np.allclose(speeds, 2.0)
    report = (tmp_path / "out" / "two.report.md").read_text()
    assert "| door 1 | (6.1, 1.4) - (6.1, 2.6) | 6 | 1.6 s | 3.6 s |" in report and "| exit 1 | (9.5, 1.1) - (9.5, 2.9) | 6 | 3.3 s | 5.3 s |" in report
    assert sorted(p.name for p in (tmp_path / "out").glob("*.png")) == [f"two.{k}.png" for k in sorted(
        ("density", "flow", "fundamental-diagram", "measurement-setup", "n-t", "speed"))]


def test_report_of_a_scenario_measures_in_front_of_its_named_exit_parallel_to_it(tmp_path):
    pytest.importorskip("pedpy")
    import csv

    scenario = tmp_path / "out.toml"
    scenario.write_text('[world]\nduration = 8\ntime_step = 0.1\nground = [12, 6]\n[[exits]]\nname = "Out"\nsegment = [[3, -1.5], [4, 1.5]]\n'
                        + "".join(f'[[agents]]\nname = "{n}"\nstart = [-4, 0, {z}]\nexit = "Out"\nradius = 0.25\n' for n, z in (("A", -0.5), ("B", 0.5))))
    assert run("report", scenario, "--out", tmp_path / "out", "-q") == 0
    with open(tmp_path / "out" / "out.n-t.csv") as file:
        rows = [r for r in csv.DictReader(file)]
    assert {r["place"] for r in rows} == {"Out"} and rows[-1]["cumulative_pedestrians"] == "2"
    line = next(l for l in (tmp_path / "out" / "out.report.md").read_text().splitlines() if l.startswith("| Out |"))
    (x1, y1), (x2, y2) = (tuple(map(float, p.strip("() ").split(","))) for p in line.split("|")[2].split(" - "))
    assert abs(3 * (x2 - x1) + (y2 - y1)) < 0.02 * math.hypot(x2 - x1, y2 - y1)  # parallel to the exit's plan direction (1, -3)
    side = [1 * (y - 1.5) + 3 * (x - 3) for x, y in ((x1, y1), (x2, y2), (-4, 0.5))]  # (1, -3) x (x - 3, y - 1.5)
    assert np.sign(side).tolist() == [np.sign(side[2])] * 3  # in front of it, on the side they start


def test_batch_exports_a_folder_of_trajectory_files_environment_places_a_world_and_report_reads_the_folder(tmp_path):
    import json

    import shapely

    from vrmlgen.trajectories import read_trajectories

    folder = tmp_path / "runs"
    folder.mkdir()
    write_jupedsim(folder / "a.sqlite", 2)
    write_jupedsim(folder / "b.db", 3)
    (folder / "c.toml").write_text('[world]\nduration = 1\nground = [6, 4]\n[[agents]]\nname = "A"\nstart = [-1, 0.3, 0]\ngoal = [1, 0.3, 0]\nradius = 0.3\n')
    assert run("batch", folder, "--out", tmp_path / "out", "--format", "x3d", "--trajectories", "pedpy-txt,sqlite", "--jobs", "1", "-q") == 0
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert [(e["input"].split("/")[-1], e["status"]) for e in manifest["scenarios"]] == [("a.sqlite", "ok"), ("b.db", "ok"), ("c.toml", "ok")]
    for stem in ("a", "b"):
        check_world(x3d_tree(tmp_path / "out" / f"{stem}.x3d"), known_paths(), (FRAMES - 1) / FPS)
        assert read_trajectories(tmp_path / "out" / f"{stem}.sqlite").result.frames.tolist() == [[0, 29], [10, 20], [5, 29]]  # converted
    simulated = read_trajectories(tmp_path / "out" / "c.txt").result
    assert simulated.times[-1] == pytest.approx(1.0) and np.allclose(simulated.positions[0, 0, [0, 2]], (-1, 0))
    with sqlite3.connect(tmp_path / "out" / "c.sqlite") as db:
        wkt = db.execute("SELECT wkt FROM geometry").fetchone()[0]
    assert shapely.from_wkt(wkt).equals(shapely.box(-3, -2, 3, 2))  # the 6 x 4 m ground
    town = __import__("tests.support", fromlist=["EXAMPLES"]).EXAMPLES / "environments" / "town.x3d"
    assert run("export", folder / "a.sqlite", "--out", tmp_path / "placed", "--format", "x3d", "--environment", town, "-q") == 0
    tree = x3d_tree(tmp_path / "placed" / "a.x3d")
    assert tree.xpath("//Transform[@DEF='ENVIRONMENT']/Inline/@url")[0].endswith('town.x3d"')
    assert not tree.xpath("//Transform[starts-with(@DEF, 'WALL')]")
    check_world(tree, known_paths(), (FRAMES - 1) / FPS)
    pytest.importorskip("pedpy")
    assert run("report", tmp_path / "out", "--out", tmp_path / "report", "-q") == 0  # each file's doors and exit; the scenario has none
    assert sorted(p.name for p in (tmp_path / "report").glob("*.report.md")) == ["a.report.md", "b.report.md"]
    assert "| exit 1 |" in (tmp_path / "report" / "b.report.md").read_text()


def test_our_csv_reads_back_names_a_spreadsheet_guard_or_quotes_changed(tmp_path):
    import dataclasses

    from vrmlgen.trajectories import read_trajectories

    result = dataclasses.replace(write_result(), agent_names=("=A", "b,'c"))
    (tmp_path / "r.csv").write_bytes(result.to_csv().encode())
    back = read_trajectories(tmp_path / "r.csv").result
    assert back.agent_names == ("=A", "b,'c") and back.frames.tolist() == [[0, 1], [1, 2]]
    assert np.allclose(back.positions[:, 1], result.positions[:, 1]) and np.allclose(back.times, result.times)


def test_the_sqlite_and_text_files_are_deterministic_and_keep_only_the_frames_present(tmp_path):
    import io

    import shapely

    from vrmlgen.trajectories import jupedsim, read_trajectories, text

    result, area = write_result(), shapely.box(-1, -2, 8, 2)
    files = []
    for _ in range(2):
        out = io.BytesIO()
        jupedsim.write_sqlite(result, area, out)
        files.append(out.getvalue())
    assert files[0] == files[1]
    (tmp_path / "r.sqlite").write_bytes(files[0])
    with sqlite3.connect(tmp_path / "r.sqlite") as db:
        assert db.execute("SELECT frame, id, pos_x, pos_y FROM trajectory_data ORDER BY frame, id").fetchall() == [
            (0, 1, 0.0, 0.0), (1, 1, 1.0, 0.0), (1, 2, 5.0, 1.0), (2, 2, 6.0, 1.0)]
    out = io.BytesIO()
    text.write_text(result, out)
    rows = [line for line in out.getvalue().decode().splitlines() if not line.startswith("#")]
    assert rows == ["1\t0\t0\t0\t0", "1\t1\t1\t0\t0", "2\t1\t5\t1\t0", "2\t2\t6\t1\t0"]
    (tmp_path / "r.txt").write_bytes(out.getvalue())
    assert read_trajectories(tmp_path / "r.txt").result.frames.tolist() == [[0, 1], [1, 2]]


def test_plot_draws_a_trajectory_files_paths_distances_to_its_walls_and_pedpys_analyses_at_its_doors_and_exit(tmp_path, monkeypatch):
    """The file's area splits in two beside its pillar (two doors at x = 5); person 5 leaves early (an exit)."""
    pytest.importorskip("matplotlib")
    pytest.importorskip("pedpy")
    source = write_jupedsim(tmp_path / "walk.sqlite")
    assert run("plot", source, "--out", tmp_path / "fig", "--format", "svg", "-q") == 0
    kinds = ("clearance", "coordinates", "paths", "measurement-setup", "n-t", "flow", "density", "speed", "fundamental-diagram")
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == sorted(f"walk-{kind}.svg" for kind in kinds)
    paths = etree.parse(str(tmp_path / "fig" / "walk-paths.svg"))
    assert paths.xpath("//*[local-name()='text' and contains(., 'P5')]")  # the legend names the people
    n_t = etree.parse(str(tmp_path / "fig" / "walk-n-t.svg"))
    assert all(n_t.xpath(f"//*[local-name()='text' and contains(., '{name}')]") for name in ("door 1", "door 2", "exit 1"))
    monkeypatch.setitem(__import__("sys").modules, "pedpy", None)  # as if not installed: the figures of its own
    assert run("plot", source, "--out", tmp_path / "without", "--format", "svg", "-q") == 0
    assert sorted(p.name for p in (tmp_path / "without").iterdir()) == ["walk-clearance.svg", "walk-coordinates.svg", "walk-paths.svg"]
