"""The encoding-neutral World and its builder."""

from .build import build_world
from .model import Node, Route, Script, ScriptField, Value, World

__all__ = ["build_world", "World", "Node", "Route", "Script", "ScriptField", "Value"]
