"""Simulation: detection (SPD, SSD), avoidance (repulsive fields) and the engine that composes them.

Each name loads its module on first use, so that reading a result or a scenario does not load the
engine and its compiled loops."""

from importlib import import_module

_LAZY = {"Simulation": "engine", "simulate": "run", "SimResult": "result", "Event": "result", "AgentMetrics": "result"}
__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
