"""Benchmark: a large JuPedSim trajectory file to worlds (issue 24's scale: 1 000 people x 10 000
frames, a 25-minute JuPedSim run at its every-4th-frame output, in under 30 s and 2 GB).

Writes a JuPedSim version-2 SQLite file (the schema of JuPedSim's SqliteTrajectoryWriter) of
people who enter at random times, walk smooth curves through a 60 x 40 m hall for 2 to 20 minutes
and leave (`--whole`: all stay from the first frame to the last); then runs `vrmlgen export FILE --format ... --verbose` in a child process and reports
its wall time, CPU time, peak resident memory (the child's ru_maxrss) and the stage times it prints.

    python benchmarks/bench_trajectories.py                          # 1000 x 10000, wrl,x3d,html
    python benchmarks/bench_trajectories.py --whole                  # everyone all along: 10 million rows
    python benchmarks/bench_trajectories.py --people 200 --frames 2000 --formats x3d
"""

from __future__ import annotations

import argparse
import resource
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FPS = 10000 / (25 * 60)  # 10 000 frames in 25 minutes


def write_file(path: Path, people: int, frames: int, whole: bool = False, seed: int = 1) -> int:
    """The SQLite file (`whole`: everyone in every frame); returns its number of rows."""
    rng = np.random.default_rng(seed)
    length = np.full(people, frames) if whole else rng.integers(int(2 * 60 * FPS), min(frames, int(20 * 60 * FPS)) + 1, people)
    first = (rng.random(people) * (frames - length)).astype(int)
    phase, turn = rng.random(people) * 2 * np.pi, rng.uniform(0.005, 0.02, people)
    db = sqlite3.connect(path)
    db.execute("PRAGMA journal_mode=OFF")
    db.execute("CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, pos_x REAL NOT NULL, pos_y REAL NOT NULL, "
               "ori_x REAL NOT NULL, ori_y REAL NOT NULL)")
    db.execute("CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL)")
    db.executemany("INSERT INTO metadata VALUES(?, ?)", (("version", "2"), ("fps", repr(FPS))))
    db.execute("CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL)")
    db.execute("INSERT INTO geometry VALUES(1, 'GEOMETRYCOLLECTION (POLYGON ((0 0, 60 0, 60 40, 0 40, 0 0), (28 18, 32 18, 32 22, 28 22, 28 18)))')")
    db.execute("CREATE TABLE frame_data(frame INTEGER NOT NULL, geometry_hash INTEGER NOT NULL)")
    db.executemany("INSERT INTO frame_data VALUES(?, 1)", ((k,) for k in range(frames)))
    rows = 0
    for block in range(0, frames, 500):
        k = np.arange(block, min(block + 500, frames))[:, None]
        age = k - first
        inside = (age >= 0) & (age < length)
        angle = phase + turn * age  # a slow, steady turn: each person's path a circle's arc
        x = 30 + 20 * np.cos(angle) * np.cos(phase)
        y = 20 + 15 * np.sin(angle)
        f, p = np.nonzero(inside)
        db.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, ?, ?)",
                       zip((k[f, 0]).tolist(), (p + 1).tolist(), x[f, p].tolist(), y[f, p].tolist(), np.cos(angle[f, p]).tolist(),
                           np.sin(angle[f, p]).tolist()))
        rows += len(f)
    db.execute("CREATE INDEX frame_id_idx ON trajectory_data(frame, id)")
    db.commit()
    db.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--people", type=int, default=1000)
    parser.add_argument("--frames", type=int, default=10000)
    parser.add_argument("--formats", default="wrl,x3d,html")
    parser.add_argument("--whole", action="store_true", help="everyone in every frame (people x frames rows), not entering and leaving")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        source = Path(folder) / "large.sqlite"
        started = time.perf_counter()
        rows = write_file(source, args.people, args.frames, args.whole)
        print(f"wrote {source.name}: {args.people} people, {args.frames} frames, {rows} rows, {source.stat().st_size / 1e6:.0f} MB "
              f"in {time.perf_counter() - started:.1f} s")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "vrmlgen", "export", str(source), "--out", str(Path(folder) / "out"),
                               "--format", args.formats, "--verbose"], capture_output=True, text=True)
        wall = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode:
            sys.exit(f"export failed: {done.stderr}")
        sizes = {p.name: p.stat().st_size for p in (Path(folder) / "out").iterdir() if p.is_file()}
        print(done.stderr.strip())
        print(f"export --format {args.formats}: {wall:.1f} s wall, {after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime:.1f} s CPU, "
              f"peak {after.ru_maxrss / 2**20:.2f} GiB")
        print(", ".join(f"{name} {size / 1e6:.1f} MB" for name, size in sorted(sizes.items())))


if __name__ == "__main__":
    main()
