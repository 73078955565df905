"""Atomic writes: a file appears whole under its final name or not at all, and nothing else is left.

Each file is first written to a hidden `.NAME.PID.XXXXXXXX.tmp` beside it, then all are renamed.
On any error (Ctrl-C and SIGTERM included) the temporary files and the folders made for them are
removed; those of a killed process are removed by the next write of the same file.
"""

from __future__ import annotations

import os
import re
import secrets
from pathlib import Path

from .errors import ExportError

_UMASK = os.umask(0)
os.umask(_UMASK)
_FILE_MODE = 0o666 & ~_UMASK
MAX_STEM = 200  # bytes: the longest ending (.metrics.json, .xite.html) still fits a 255-byte name


def write_files(files: dict) -> None:
    """Write `{path: bytes, str or writer}`: every file goes to a temporary file first, then all are
    renamed; on any error none is, and no temporary file or folder made for them is left. A writer is
    a function called with the temporary file (open for binary writing) that writes the content
    itself, so that large content streams to disk instead of being held whole. A file that cannot
    be written is an ExportError naming it."""
    staged, made, done = [], [], False
    path = None
    try:
        by_folder: dict[Path, list[Path]] = {}  # each folder is made and cleaned once
        for path in map(Path, files):
            by_folder.setdefault(path.parent, []).append(path)
        for folder, paths in by_folder.items():
            path = paths[0]  # the file an error names
            _make_folders(folder, made)
            _remove_stale(folder, {p.name[:MAX_STEM] for p in paths})
        for path, data in files.items():
            path = Path(path)
            fd = _create_staged(path, staged)
            os.chmod(staged[-1][0], _FILE_MODE)
            with os.fdopen(fd, "wb") as out:
                if callable(data):
                    data(out)
                else:
                    out.write(data.encode("utf-8") if isinstance(data, str) else data)
        for temporary, path in staged:
            os.replace(temporary, path)
        done = True
    except OSError as error:
        raise ExportError(f"{path}: cannot write: {error.strerror or error}") from None
    finally:
        for temporary, _ in staged:
            if os.path.exists(temporary):
                os.unlink(temporary)
        if not done:
            for folder in reversed(made):
                try:
                    folder.rmdir()
                except OSError:
                    break


def _create_staged(path: Path, staged: list) -> int:
    """Create `path`'s hidden temporary file, open for writing: its name goes into `staged` before
    the file exists, so that a signal at any moment leaves nothing the clean-up does not know of."""
    while True:
        temporary = str(path.parent / f".{path.name[:MAX_STEM]}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
        staged.append((temporary, path))
        try:
            return os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o600)
        except FileExistsError:  # another's: not ours to remove
            staged.pop()


def write_bytes(path, data) -> None:
    write_files({path: data})


def safe_stem(name: str) -> str:
    """A file stem from a user's name that stays inside its folder: no separators, no leading dot,
    at most MAX_STEM characters."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).lstrip(".")[:MAX_STEM]
    return stem or "scenario"


def _make_folders(folder: Path, made: list) -> None:
    """Create `folder` and its missing parents, adding each to `made` as it is created."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    for created in reversed(missing):
        created.mkdir()
        made.append(created)


_TEMPORARY = re.compile(r"\.(?P<name>.+)\.(?P<pid>\d+)\.[^.]+\.tmp")


def _remove_stale(folder: Path, names: set[str]) -> None:
    """Delete the temporary files in `folder` of the files `names` (cut to MAX_STEM) that a process
    no longer running left (killed mid-write): one scan of the folder."""
    with os.scandir(folder) as entries:
        for entry in entries:
            match = _TEMPORARY.fullmatch(entry.name)
            if match and match["name"] in names and not _running(int(match["pid"])):
                try:
                    os.unlink(entry.path)
                except FileNotFoundError:  # another process removed it first
                    pass


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):  # another user's process, or not a process id at all
        return True
    return True
