"""The result files written fast: the CSV streamed in pieces and the metrics JSON byte for byte as
before, pinned on hand-made results; the NPZ archive round-trips and older archives still load."""

import io
import json
import os
import zipfile
from dataclasses import FrozenInstanceError, asdict, fields

import numpy as np
import pytest

import vrmlgen
from vrmlgen import SimResult
from vrmlgen.atomic import write_files
from vrmlgen.errors import ExportError
from vrmlgen.sim.result import NPZ_STORED_ABOVE, AgentMetrics, Event
from vrmlgen.writers import numbers

from .support import EXAMPLES, run_cli


def result(times, positions, names, events=(), metrics=(), headings=None) -> SimResult:
    times, positions = np.asarray(times, float), np.asarray(positions, float)
    count, n = positions.shape[:2]
    return SimResult(name="hand", times=times, positions=positions, headings=np.zeros((count, n)) if headings is None else headings,
                     agent_names=tuple(names), obstacle_names=("Rock",), dynamic_names=(), obstacle_positions=np.zeros((count, 0, 3)),
                     spd_detect=np.zeros((count, n), bool), ssd_detect=np.arange(count * n).reshape(count, n) % 3 == 0,
                     events=tuple(events), metrics=tuple(metrics))


METRICS = (AgentMetrics(name="A", radius=0.5, start=[0.0, 0.0, -1.0], goal=[2.0, 0.0, 1.0], final=[2.0, 0.0, 0.9999],
                        V=[2.0, 0.0, 1.9999], V_norm=2.8283, unit=[0.70712, 0.0, 0.70708], path_length=3.1,
                        arrival_time=1.5, reached=True, min_clearance={"obstacles": {"Rock": 0.25}, "agents": None}),
           AgentMetrics(name="Bé", radius=0.3, start=[1.0, 0.0, 0.0], goal=[5.0, 0.0, 0.0], final=[1.5, 0.0, 0.0],
                        V=[0.5, 0.0, 0.0], V_norm=0.5, unit=[1.0, 0.0, 0.0], path_length=0.5, arrival_time=None, reached=False,
                        min_clearance={"obstacles": {}, "agents": 1.2}, status="en route", final_distance=3.5))

# By hand: micrometres, no trailing zeros, no "-0", the names as they are.
HAND_CSV = """t,name,x,y,z
0,A,1.5,0,-2
0,Bé,12345.678901,-0.000001,0
0.1,A,1.25,0,-1.999999
0.1,Bé,-12345.5,0,100
0.2,A,0.333333,0,-0.666667
0.2,Bé,10,0.1,-0.1
"""
HAND_POSITIONS = [[[1.5, 0, -2], [12345.678901, -1e-6, -4e-7]],
                  [[1.25, 0, -1.9999990001], [-12345.5, 1e-9, 100]],
                  [[1 / 3, 0, -2 / 3], [10, 0.1, -0.1]]]
HAND_METRICS = """{
  "agents": [
    {
      "name": "A",
      "radius": 0.5,
      "start": [
        0.0,
        0.0,
        -1.0
      ],
      "goal": [
        2.0,
        0.0,
        1.0
      ],
      "final": [
        2.0,
        0.0,
        0.9999
      ],
      "V": [
        2.0,
        0.0,
        1.9999
      ],
      "V_norm": 2.8283,
      "unit": [
        0.70712,
        0.0,
        0.70708
      ],
      "path_length": 3.1,
      "arrival_time": 1.5,
      "reached": true,
      "min_clearance": {
        "obstacles": {
          "Rock": 0.25
        },
        "agents": null
      },
      "status": "arrived",
      "final_distance": 0.0,
      "exit": null
    },
    {
      "name": "B\\u00e9",
      "radius": 0.3,
      "start": [
        1.0,
        0.0,
        0.0
      ],
      "goal": [
        5.0,
        0.0,
        0.0
      ],
      "final": [
        1.5,
        0.0,
        0.0
      ],
      "V": [
        0.5,
        0.0,
        0.0
      ],
      "V_norm": 0.5,
      "unit": [
        1.0,
        0.0,
        0.0
      ],
      "path_length": 0.5,
      "arrival_time": null,
      "reached": false,
      "min_clearance": {
        "obstacles": {},
        "agents": 1.2
      },
      "status": "en route",
      "final_distance": 3.5,
      "exit": null
    }
  ]
}
"""


def test_csv_and_metrics_text_pinned_by_hand(tmp_path):
    hand = result([0, 0.1, 0.2], HAND_POSITIONS, ["A", "Bé"], metrics=METRICS)
    assert hand.to_csv() == HAND_CSV
    assert hand.metrics_text() == HAND_METRICS == json.dumps(hand.metrics_json(), indent=2) + "\n"
    write_files(hand.files(tmp_path, "hand"))
    assert (tmp_path / "hand.csv").read_text(encoding="utf-8") == HAND_CSV
    assert (tmp_path / "hand.metrics.json").read_text(encoding="utf-8") == HAND_METRICS
    assert SimResult.load_npz(tmp_path / "hand.npz").metrics == METRICS
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand.csv", "hand.metrics.json", "hand.npz"]


def plain(x: float, decimals: int) -> str:
    """One number as the writers put it, in plain Python: rounded to `decimals` (the same product
    numpy rounds), trailing zeros and a lone point dropped, no -0."""
    q = round(x * 10.0**decimals)
    whole, frac = divmod(abs(q), 10**decimals)
    digits = f"{frac:0{decimals}d}".rstrip("0") if decimals else ""
    return ("-" if q < 0 else "") + str(whole) + (f".{digits}" if digits else "")


def reference_csv(r: SimResult) -> str:
    """The CSV row by row in plain Python."""
    rows = ["t,name,x,y,z\n"]
    for t, frame in zip(r.times, r.positions):
        rows += [f"{plain(t, 6)},{name},{','.join(plain(v, 6) for v in xyz)}\n" for name, xyz in zip(r.agent_names, frame)]
    return "".join(rows)


def walk(count: int, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    positions = np.cumsum(rng.normal(0, 0.3, (count, n, 3)), axis=0) + rng.uniform(-500, 500, (1, n, 3))
    positions[:, :, 1] = 0.0  # on the ground, as most results are
    positions[count // 2 :, ::3] = positions[count // 2, ::3]  # some arrived and stopped
    return positions


@pytest.mark.parametrize("rows", [1, 7, 100, 1 << 18])
def test_csv_in_pieces_of_whole_frames_is_the_whole_text(rows):
    r = result(np.round(np.arange(41) * 0.05, 9), walk(41, 13), [f"agent {k}" for k in range(12)] + ["Ünïcode"])
    chunks = list(r.csv_chunks(rows))
    assert b"".join(chunks).decode("utf-8") == r.to_csv() == reference_csv(r)
    assert all(chunk.endswith(b"\n") for chunk in chunks)
    assert len(chunks) == 1 + -(-41 // max(1, rows // 13))  # the header, then pieces of whole frames


def test_csv_names_are_quoted_and_never_formulas():
    import csv
    import io

    r = result([0, 0.5, 1], walk(3, 5), ["a\0b", "c,d", 'e "f"', "=1+1", "-x"])
    rows = list(csv.reader(io.StringIO(r.to_csv(), newline="")))
    assert [row[1] for row in rows[1:6]] == ["a\ufffdb", "c,d", 'e "f"', "'=1+1", "'-x"]
    assert all(len(row) == 5 for row in rows) and len(rows) == 16


def test_csv_streams_into_its_file(tmp_path):
    r = result(np.round(np.arange(301) * 0.1, 9), walk(301, 40, seed=3), [f"a{k}" for k in range(40)])
    write_files({tmp_path / "r.csv": r.write_csv})
    assert (tmp_path / "r.csv").read_text() == reference_csv(r)


@pytest.mark.parametrize("decimals", range(0, 10))
def test_bulk_numbers_match_plain_python(decimals):
    rng = np.random.default_rng(decimals)
    values = np.concatenate([rng.normal(0, scale, 400) for scale in (1e-6, 1e-3, 0.7, 30, 900, 4e4)])
    values = values[np.abs(values) * 10.0**decimals < 2**62]
    values[:12] = [0, -0.0, 1, -1, 0.5, -0.5, 10, 1e-12, -1e-12, 9.9999999999, -0.0999999999, 123.0]
    text = numbers.join(values.reshape(-1, 2), decimals, ",", "\n")
    assert text == "\n".join(",".join(plain(v, decimals) for v in pair) for pair in values.reshape(-1, 2))
    assert numbers.cells(values, decimals, spare=2)[:, :-2].tobytes().translate(None, b"\0").decode() == "".join(plain(v, decimals) for v in values)


@pytest.mark.parametrize("decimals", (0, 4, 6, 10, 12))
def test_numbers_of_many_values_at_once_are_those_of_each(decimals):
    rng = np.random.default_rng(decimals)
    values = [rng.normal(0, 50, (k, 3)).round(rng.integers(0, 8)) for k in (0, 1, 5, 11, 40, 0, 2)] + [np.array([[-0.0, 1e-9, -4e-5]])]
    assert numbers.join_all(values, decimals, " ", ", ") == [numbers.join(v, decimals, " ", ", ") for v in values]
    flat = [v.ravel() for v in values]
    assert numbers.join_all(flat, decimals) == [numbers.join(v, decimals) for v in flat]
    assert numbers.join_all([np.zeros(0)], decimals) == [""]


def test_bulk_numbers_refuse_nan():
    for values in (np.r_[np.zeros(100), np.nan], np.r_[np.zeros(3), np.inf], np.r_[np.zeros(100), 1e13]):
        with pytest.raises(ExportError, match="cannot write the number"):
            numbers.join(values, 4)


def events(n: int) -> list[Event]:
    return [Event(time=round(0.1 * k, 9), agent=f"a{k % n}", other="Rock" if k % 2 else f"a{(k + 1) % n}",
                  kind=("detect_start", "detect_end")[k % 2], method="SSD") for k in range(3 * n)]


def test_npz_round_trips_stores_large_floats_and_deflates_the_rest(tmp_path):
    n = 700  # positions over NPZ_STORED_ABOVE, headings under it
    count = NPZ_STORED_ABOVE // (24 * n) + 2
    r = result(np.round(np.arange(count) * 0.1, 9), walk(count, n), [f"a{k}" for k in range(n)], events=events(n),
               metrics=METRICS, headings=np.random.default_rng(1).uniform(-3, 3, (count, n)))
    assert r.positions.nbytes > NPZ_STORED_ABOVE > r.headings.nbytes
    r.save_npz(tmp_path / "r.npz")
    data = (tmp_path / "r.npz").read_bytes()
    assert data == r.to_npz()  # deterministic, written straight to the file or to bytes
    loaded = SimResult.load_npz(tmp_path / "r.npz")
    for key in ("times", "positions", "headings", "obstacle_positions", "spd_detect", "ssd_detect"):
        assert np.array_equal(getattr(loaded, key), getattr(r, key)) and getattr(loaded, key).dtype == getattr(r, key).dtype
    assert loaded.events == r.events and loaded.metrics == r.metrics and loaded.agent_names == r.agent_names
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        kinds = {info.filename: info.compress_type for info in archive.infolist()}
        assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}
    assert kinds.pop("positions.npy") == zipfile.ZIP_STORED
    assert set(kinds.values()) == {zipfile.ZIP_DEFLATED}
    with np.load(tmp_path / "r.npz") as raw:  # plain numpy reads it, the metadata as JSON bytes
        assert raw["positions"].shape == (count, n, 3) and raw["meta"].dtype.kind == "S"
        meta = json.loads(raw["meta"].item())
    assert meta["events"] == [asdict(e) for e in r.events] and meta["metrics"] == [asdict(m) for m in METRICS]


def old_npz(r: SimResult) -> bytes:
    """An archive as vrmlgen wrote them before: every entry deflated at the default level, the metadata a text array."""
    meta = {"name": r.name, "agent_names": r.agent_names, "obstacle_names": r.obstacle_names, "dynamic_names": r.dynamic_names,
            "events": [asdict(e) for e in r.events], "metrics": [asdict(m) for m in r.metrics]}
    arrays = {k: getattr(r, k) for k in ("times", "positions", "headings", "obstacle_positions", "spd_detect", "ssd_detect")}
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, array in (arrays | {"meta": np.array(json.dumps(meta, sort_keys=True))}).items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.asanyarray(array), allow_pickle=False)
            archive.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), entry.getvalue(), zipfile.ZIP_DEFLATED)
    return buffer.getvalue()


def test_older_archives_still_load(tmp_path):
    r = result([0, 0.1, 0.2], HAND_POSITIONS, ["A", "Bé"], events=events(2), metrics=METRICS)
    (tmp_path / "old.npz").write_bytes(old_npz(r))
    loaded = SimResult.load_npz(tmp_path / "old.npz")
    assert np.array_equal(loaded.positions, r.positions) and loaded.events == r.events and loaded.metrics == r.metrics
    with np.load(tmp_path / "old.npz") as old, np.load(io.BytesIO(r.to_npz())) as new:  # the same arrays, the same metadata as bytes
        assert sorted(old.files) == sorted(new.files) and all(np.array_equal(old[k], new[k]) for k in old.files if k != "meta")
        assert old["meta"].item().encode("ascii") == new["meta"].item()


def test_npz_metadata_is_the_json_numpy_would_write():
    odd = [Event(time=0.1, agent="A", other='Ro"ck\\ é', kind="detect_start", method="SPD"),
           Event(time=np.float64(0.30000000000000004), agent="Bé", other="A", kind="contact_start", method="SSD"),
           Event(time=2, agent="A", other="Bé", kind="pushed", method="SSD"), Event(time=float("nan"), agent="A", other="B", kind="x", method="y")]
    floats = [Event(time=t, agent="A", other="B", kind="detect_end", method="SSD") for t in (0.0, -0.0, np.float64(0.1), 0.1, float("inf"), 1e-7)]
    for events in (odd, floats, odd + floats):
        assert_meta_as_json_writes_it(events)


def assert_meta_as_json_writes_it(events) -> None:
    r = result([0, 0.1, 0.2], HAND_POSITIONS, ["A", "Bé"], events=events, metrics=METRICS)
    meta = {"name": r.name, "agent_names": r.agent_names, "obstacle_names": r.obstacle_names, "dynamic_names": r.dynamic_names,
            "events": [asdict(e) for e in r.events], "metrics": [asdict(m) for m in r.metrics]}
    assert r.meta_text() == json.dumps(meta, sort_keys=True)
    expected = io.BytesIO()
    np.lib.format.write_array(expected, np.array(json.dumps(meta, sort_keys=True).encode("ascii")), allow_pickle=False)
    with zipfile.ZipFile(io.BytesIO(r.to_npz())) as archive:
        assert archive.read("meta.npy") == expected.getvalue()


def test_events_made_of_columns_are_those_made_one_by_one():
    made = events(3)
    columns = [[getattr(e, f.name) for e in made] for f in fields(Event)]
    again = Event.of_columns(*columns)
    assert again == tuple(made) and list(map(repr, again)) == list(map(repr, made)) and list(map(hash, again)) == list(map(hash, made))
    assert [asdict(e) for e in again] == [asdict(e) for e in made]
    with pytest.raises(FrozenInstanceError):
        again[0].time = 1.0
    assert Event.of_columns([], [], [], [], []) == ()


def test_a_failing_writer_leaves_nothing_behind(tmp_path):
    (tmp_path / "kept.csv").write_text("before")

    def broken(file):
        file.write(b"half of it")
        raise RuntimeError("disk gone")

    with pytest.raises(RuntimeError, match="disk gone"):
        write_files({tmp_path / "kept.csv": lambda file: file.write(b"after"), tmp_path / "new.npz": broken})
    assert os.listdir(tmp_path) == ["kept.csv"] and (tmp_path / "kept.csv").read_text() == "before"
    r = result([0, 1], [[[np.nan, 0, 0]], [[0, 0, 0]]], ["A"])
    with pytest.raises(ExportError):  # a NaN is found while streaming: nothing is written either
        write_files(r.files(tmp_path, "nan"))
    assert os.listdir(tmp_path) == ["kept.csv"]


def test_simulate_writes_what_the_result_gives(tmp_path):
    done = run_cli("simulate", EXAMPLES / "ssd_demo.toml", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    here = vrmlgen.simulate(vrmlgen.load_scenario(EXAMPLES / "ssd_demo.toml"))
    stem = next(p.stem for p in tmp_path.glob("*.csv"))
    assert (tmp_path / f"{stem}.csv").read_text(encoding="utf-8") == here.to_csv() == reference_csv(here)
    assert (tmp_path / f"{stem}.metrics.json").read_text(encoding="utf-8") == json.dumps(here.metrics_json(), indent=2) + "\n"
    assert (tmp_path / f"{stem}.npz").read_bytes() == here.to_npz()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left
