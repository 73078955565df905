"""Scenario files: the model, its schema and the loader."""

from .load import from_dict, load_scenario
from .model import Agent, Field, Motion, Obstacle, Response, Scenario, World

__all__ = ["load_scenario", "from_dict", "Scenario", "World", "Field", "Response", "Agent", "Obstacle", "Motion"]
