"""vrmlgen: scenes of moving agents and obstacles, simulated with SPD/SSD detection and repulsive
fields, exported as animated VRML97 and X3D worlds.

The heavy parts load on first use, so that `vrmlgen --help` stays quick.
"""

from importlib import import_module

from .errors import ExportError, MarkerError, ScenarioError, VrmlgenError

__version__ = "0.1.0"

_LAZY = {"load_scenario": "vrmlgen.scenario", "example": "vrmlgen.scenario", "simulate": "vrmlgen.sim", "SimResult": "vrmlgen.sim", "Simulation": "vrmlgen.sim",
         "build_world": "vrmlgen.world", "export": "vrmlgen.writers"}
__all__ = [*_LAZY, "VrmlgenError", "ScenarioError", "ExportError", "MarkerError"]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'vrmlgen' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
