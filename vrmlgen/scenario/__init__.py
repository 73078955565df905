"""Scenario files: the model, its schema, the loader and the bundled examples.

The names load on first use, so that the command line can find an example without numpy.
"""

from importlib import import_module

_LAZY = {"load_scenario": ".load", "from_dict": ".load", "example": ".examples", "Scenario": ".model", "World": ".model",
         "Field": ".model", "Response": ".model", "Agent": ".model", "Exit": ".model", "Obstacle": ".model", "Motion": ".model"}
_RENAMED = {"example": "find"}
__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), _RENAMED.get(name, name))
    raise AttributeError(f"module 'vrmlgen.scenario' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
