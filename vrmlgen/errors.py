"""One error family; the CLI maps each to an exit code and a one-line message."""


class VrmlgenError(Exception):
    """Base of every error a user can cause."""


class ScenarioError(VrmlgenError):
    """A scenario file is unreadable or invalid: names the file, the field and what was expected."""

    def __init__(self, message: str, file: str | None = None, field: str | None = None):
        self.file, self.field, self.reason = file, field, message
        super().__init__(": ".join(part for part in (file, field, message) if part))


class ExportError(VrmlgenError):
    """A world cannot be written (unknown format, unwritable path, ...)."""


class MarkerError(VrmlgenError):
    """A marker image, camera file or calibration set is unusable."""
