"""The PedPy / Jülich archive text file: `#` comment lines (the header: `framerate`, the unit),
then one row a line, `ID FR X Y Z` (more columns are ignored), separated by white space.

The frame rate is the header's (`#framerate: 16`) or the caller's; coordinates are metres unless
the header says centimetres (`x/cm` or `in cm`), as PedPy's `load_trajectory_from_txt` reads them.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import ResultError
from . import DEFAULT_RADIUS
from .rows import Imported, from_rows

FRAME_RATE = re.compile(r"framerate\D*?([0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?)", re.IGNORECASE)
CENTIMETRES = re.compile(r"x/cm|in cm", re.IGNORECASE)


def looks_like_trajectories(path) -> bool:
    """Whether a text file starts as a trajectory file does: a `#` line, or a row of at least four
    numbers (a batch takes it then, and leaves other `.txt` files, notes, alone)."""
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as file:
            first = next((line for line in file if line.strip()), "")
    except OSError:
        return False
    if first.startswith("#"):
        return True
    try:
        return len([float(c) for c in first.split()[:4]]) == 4
    except ValueError:
        return False


def read_text(path, fps: float | None = None, radius: float = DEFAULT_RADIUS) -> Imported:
    """The people of a text trajectory file; ResultError naming the file and line of what is
    wrong (a missing frame rate, a row that is not numbers, NaN, frames out of order, an id twice
    in a frame)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise ResultError(f"{path}: cannot read as text: {getattr(error, 'strerror', None) or error}") from None
    header = list(_leading_comments(lines))
    found = next((float(m[1]) for line in header if (m := FRAME_RATE.search(line))), None)
    if found is not None and fps is not None and not np.isclose(found, fps):
        raise ResultError(f"{path}: the header's frame rate {found:g} differs from --fps {fps:g}")
    fps = found if found is not None else fps
    if fps is None:
        raise ResultError(f"{path}: no frame rate in the header (a '#framerate: 16' line); give it with --fps")
    scale = 0.01 if any(CENTIMETRES.search(line) for line in header) else 1.0
    numbers = [k for k, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]
    if not numbers:
        raise ResultError(f"{path}: no trajectory rows (lines of ID FR X Y Z)")
    rows = _parse(path, lines, numbers)
    where = lambda k: f"{path}" + ("" if k is None else f": line {numbers[k] + 1}")
    result = from_rows(path.stem, fps, rows[:, 1], rows[:, 0], rows[:, 2] * scale, rows[:, 3] * scale, where, radius=radius)
    return Imported(result, np.full(len(result.agent_names), float(radius)))


def _leading_comments(lines):
    for line in lines:
        if not line.startswith("#"):
            return
        yield line


def _parse(path: Path, lines: list[str], numbers: list[int]) -> np.ndarray:
    """(rows, 4): ID, FR, X, Y of the data lines; ResultError naming the first line that is not."""
    try:
        rows = np.loadtxt([lines[k] for k in numbers], usecols=(0, 1, 2, 3), ndmin=2)
    except ValueError as error:
        for k in numbers:  # the first bad line, named (the rare path: parse line by line)
            try:
                values = [float(c) for c in lines[k].split()[:4]]
            except ValueError:
                values = []
            if len(values) < 4:
                raise ResultError(f"{path}: line {k + 1}: expected ID FR X Y Z numbers, got {lines[k][:80]!r}") from None
        raise ResultError(f"{path}: not rows of ID FR X Y Z numbers ({error})") from None
    whole = rows[:, :2] == np.round(rows[:, :2])
    if not whole.all():
        k = int(np.flatnonzero(~whole.all(axis=1))[0])
        raise ResultError(f"{path}: line {numbers[k] + 1}: ID and FR must be whole numbers, got {lines[numbers[k]][:80]!r}")
    return rows


def write_text(result, file) -> None:
    """The text file of `result` (the rows of each agent present, its id its index + 1; Z is 0)
    into the binary file `file`, frame-major, in metres to the micrometre. The header is fixed
    text but for the frame rate (a name in it could read as a unit or a rate)."""
    from ..writers.numbers import cells

    frame, person = np.nonzero(result.present())
    fps = 1.0 / float(result.times[1] - result.times[0])
    head = ["# written by vrmlgen simulate", f"# framerate: {fps:.12g}", "# x/m, y/m, z/m", "# ID: the agent's index + 1, in the order of the run",
            "#ID\tFR\tX\tY\tZ"]
    file.write(("\n".join(head) + "\n").encode("utf-8"))
    columns = [cells(person + 1.0, 0), cells(frame + 0.0, 0), cells(result.positions[frame, person, 0], 6),
               cells(-result.positions[frame, person, 2], 6), cells(np.zeros(len(frame)), 0)]
    width = sum(c.shape[1] + 1 for c in columns)
    matrix = np.empty((len(frame), width), np.uint8)
    at = 0
    for k, column in enumerate(columns):
        matrix[:, at : at + column.shape[1]] = column
        matrix[:, at + column.shape[1]] = ord("\n" if k == len(columns) - 1 else "\t")
        at += column.shape[1] + 1
    file.write(matrix.tobytes().translate(None, b"\0"))
