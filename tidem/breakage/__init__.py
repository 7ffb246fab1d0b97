"""Crushable particles.

* :mod:`.clusters`: aggregates of disks / spheres held by parallel bonds (seed 004
  §2.2), their templates, placement in samples, and breakage bookkeeping (broken
  bonds, fragments, B_g);
* :mod:`.marsal`: calibration of the clusters' bond strength on Marsal's crushing
  law P = eta d^lambda (seed 004 eq. 1).
"""

_EXPORTS = {"ClusterTemplate": "clusters", "compact": "clusters", "aggregate": "clusters",
            "template": "clusters", "BondLaw": "clusters", "ClusterSet": "clusters",
            "add_clusters": "clusters", "fragments": "clusters", "breakage": "clusters",
            "fragment_sizes": "clusters", "cluster_packing": "clusters",
            "contract_clusters": "clusters", "set_strength": "clusters", "rotation": "clusters",
            "MarsalLaw": "marsal", "calibrate": "marsal", "crush_clusters": "marsal",
            "fit_marsal": "marsal", "size_exponent_for": "marsal", "CrushingBatch": "marsal",
            "crushing_batch": "marsal", "write_material": "marsal", "read_material": "marsal"}


def __getattr__(name):
    # the crushing test imports Taichi only when run; keep the import light
    if name in _EXPORTS:
        from importlib import import_module

        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'tidem.breakage' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
