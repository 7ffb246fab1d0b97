"""tidem: a Taichi discrete element method code for granular geomaterials, 2D and 3D."""
__version__ = "0.1.0"

from .backend import init, set_seed  # noqa: E402


def __getattr__(name):
    # the engine imports Taichi; keep `import tidem` light for the pure-numpy parts
    if name in ("World", "Material", "SimulationError"):
        from . import core

        return getattr(core, name)
    if name in ("load_case", "run_case"):
        from . import cases

        return getattr(cases, name)
    raise AttributeError(f"module 'tidem' has no attribute {name!r}")


__all__ = ["World", "Material", "SimulationError", "init", "set_seed", "load_case", "run_case",
           "__version__"]
