"""Simulation: detection (SPD, SSD), avoidance (repulsive fields) and the engine that composes them."""

from .engine import Simulation
from .result import AgentMetrics, Event, SimResult
from .run import simulate

__all__ = ["Simulation", "simulate", "SimResult", "Event", "AgentMetrics"]
