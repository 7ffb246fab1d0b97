"""The engine: data-oriented Taichi kernels, no I/O, no lab tests."""
from .state import (CLUMP_MEMBER, CYLINDER, FACET, FIXED, INACTIVE, NO_ROTATION, OUT_OF_DOMAIN,
                    PLANE, VELOCITY)
from .world import Material, SimulationError, World

__all__ = ["World", "Material", "SimulationError", "FIXED", "VELOCITY", "NO_ROTATION",
           "OUT_OF_DOMAIN", "INACTIVE", "CLUMP_MEMBER", "PLANE", "FACET", "CYLINDER"]
