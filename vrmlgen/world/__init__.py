"""The encoding-neutral World and its builder (loaded on first use, so that the model alone stays
light: `vrmlgen --help` reads CROWD_AGENTS from it)."""

from importlib import import_module

from .model import Node, Route, Script, ScriptField, Value, World

__all__ = ["build_world", "World", "Node", "Route", "Script", "ScriptField", "Value"]


def __getattr__(name):
    if name == "build_world":
        return import_module(".build", __name__).build_world
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | {"build_world"})
