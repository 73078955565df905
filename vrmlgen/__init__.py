"""vrmlgen: scenes of moving agents and obstacles, simulated with SPD/SSD detection and repulsive
fields, exported as animated VRML97 and X3D worlds."""

from .errors import ExportError, MarkerError, ScenarioError, VrmlgenError
from .scenario import load_scenario
from .sim import SimResult, simulate

__version__ = "0.1.0"
__all__ = ["load_scenario", "simulate", "SimResult", "VrmlgenError", "ScenarioError", "ExportError", "MarkerError"]
