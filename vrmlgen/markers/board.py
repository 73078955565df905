"""The ChArUco calibration board: its layout, its file, and OpenCV's board object."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from ..errors import MarkerError
from . import dictionaries


@dataclass(frozen=True)
class Board:
    squares: tuple[int, int] = (7, 5)  # chessboard squares across and down
    square_size: float = 0.03  # metres
    marker_size: float = 0.022  # metres, the ArUco marker inside each white square
    dictionary: str = "DICT_5X5_100"  # not the scene markers' dictionary, so the two never mix

    def __post_init__(self):
        sx, sy = self.squares
        if sx < 3 or sy < 3:
            raise MarkerError(f"board squares: expected at least 3x3, got {sx}x{sy}")
        if not 0 < self.marker_size < self.square_size:
            raise MarkerError(f"board: expected 0 < marker size < square size, got {self.marker_size} and {self.square_size}")
        object.__setattr__(self, "dictionary", dictionaries.canonical(self.dictionary))
        if sx * sy // 2 > dictionaries.capacity(self.dictionary):
            raise MarkerError(f"board: {sx}x{sy} squares need {sx * sy // 2} markers, {self.dictionary} has {dictionaries.capacity(self.dictionary)}")

    @property
    def name(self) -> str:
        return f"charuco_{self.squares[0]}x{self.squares[1]}"

    def opencv(self):
        import cv2

        return cv2.aruco.CharucoBoard(self.squares, self.square_size, self.marker_size, dictionaries.dictionary(self.dictionary))

    def to_json(self) -> str:
        return json.dumps(asdict(self) | {"squares": list(self.squares)}, indent=2) + "\n"


def load_board(path) -> Board:
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return Board((int(data["squares"][0]), int(data["squares"][1])), float(data["square_size"]), float(data["marker_size"]), str(data["dictionary"]))
    except OSError as error:
        raise MarkerError(f"{path}: cannot read the board file: {error.strerror}") from None
    except (ValueError, KeyError, TypeError, IndexError) as error:
        raise MarkerError(f"{path}: not a board file (expected squares, square_size, marker_size, dictionary): {error}") from None
