"""Contact laws, chosen by name (``contact: {model: linear}`` in a case).

Each law is a data-oriented class with ``hist_size``, ``force(...)``,
``swap_history(h)`` and ``strain_energy(...)`` ``ti.func``s and a per-material-pair
parameter table (``pair_table``); the engine compiles the chosen one in with
``ti.static``.  ``force`` returns the force and the moment on particle i; laws
whose ``has_moment`` is False (linear) have the moment compiled out.
"""
from .linear import (LinearLaw, damping_ratio_from_restitution, max_normal_stiffness, pair_table,
                     restitution_from_damping_ratio)
from .rolling import RollingLaw

LAWS = {"linear": LinearLaw, "rolling": RollingLaw}


def law_class(name: str):
    if name not in LAWS:
        raise ValueError(f"contact model {name!r} is not one of {', '.join(LAWS)}")
    return LAWS[name]


def make_law(name: str, dim: int, dtype, materials: list[dict], track_energy: bool = False):
    cls = law_class(name)
    return cls(dim, dtype, cls.pair_table(materials), track_energy)


__all__ = ["LAWS", "law_class", "make_law", "LinearLaw", "RollingLaw", "pair_table",
           "max_normal_stiffness", "damping_ratio_from_restitution",
           "restitution_from_damping_ratio"]
