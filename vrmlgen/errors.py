"""One error family; the CLI maps each to an exit code and a one-line message."""


class VrmlgenError(Exception):
    """Base of every error a user can cause."""


class ScenarioError(VrmlgenError):
    """A scenario file is unreadable or invalid: names the file, the field and what was expected."""

    def __init__(self, message: str, file: str | None = None, field: str | None = None):
        self.file, self.field, self.reason = file, field, message
        super().__init__(": ".join(part for part in (file, field, message) if part))


class NotRead(ScenarioError, UserWarning):
    """A part of a world that cannot be read (an Inline whose file is missing): a warning, and the
    world is read without it; an error where warnings of this kind are errors (`--strict`)."""


class LooksWrong(ScenarioError, UserWarning):
    """A world read as written that looks wrong (lying on its side): a warning line, never an error."""


class ExportError(VrmlgenError):
    """A world cannot be written (unknown format, unwritable path, ...)."""


class ResultError(VrmlgenError):
    """A saved result (`.npz`) is unreadable, damaged, or not the scenario's."""


class MarkerError(VrmlgenError):
    """A marker image, camera file or calibration set is unusable."""


MESSAGE_LIMIT = 500


def printable(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """`text` as one printable line: control characters, lone surrogates and non-characters
    escaped (`\\n`, `\\x1b`, `\\ud800`), cut to `limit` characters with an ellipsis."""
    line = "".join(ch if ch.isprintable() or ch == " " else ascii(ch)[1:-1] for ch in text)
    return line if len(line) <= limit else line[: limit - 1] + "…"


def shown(value, limit: int = 80) -> str:
    """A user's value for a message: its repr, bounded in depth and length (never walking all of a
    huge nested value)."""
    import reprlib

    short = reprlib.Repr()
    short.maxlevel, short.maxdict, short.maxlist, short.maxtuple, short.maxlong = 2, 4, 4, 4, 40
    short.maxstring = short.maxother = limit
    return printable(short.repr(value), limit)
