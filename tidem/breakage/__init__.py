"""Crushable particles.

* :mod:`.frm`: Weibull fragment replacement (seed 003 §2.2): particle stress and
  octahedral shear stress (eq. 3-4), strengths with size effect (eq. 5-6),
  replacement by the Apollonian fragments of :mod:`.apollonian`;
* :mod:`.metrics`: size distribution by mass, Marsal's B_m (seed 003 eq. 11) and
  B_g, Hardin's B_r, Einav's B_r*;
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
            "templates_from_spec": "clusters", "bond_law_from_spec": "clusters",
            "broken_state": "clusters", "ClusterWatch": "clusters",
            "random_box_cluster_sample": "clusters",
            "MarsalLaw": "marsal", "calibrate": "marsal", "crush_clusters": "marsal",
            "fit_marsal": "marsal", "size_exponent_for": "marsal", "CrushingBatch": "marsal",
            "crushing_batch": "marsal", "write_material": "marsal", "read_material": "marsal",
            "FragmentReplacement": "frm", "ParticleStress": "frm", "WeibullStrength": "frm",
            "crushing_force": "frm", "octahedral_shear_stress": "frm",
            "apollonian_2d": "apollonian", "apollonian_3d": "apollonian",
            "fragment_set": "apollonian", "psd_by_mass": "metrics", "retained": "metrics",
            "sieve_sizes": "metrics", "marsal_breakage": "metrics", "marsal_bg": "metrics",
            "hardin_breakage": "metrics", "einav_breakage": "metrics",
            "breakage_counts": "metrics"}


def __getattr__(name):
    # the crushing test imports Taichi only when run; keep the import light
    if name in _EXPORTS:
        from importlib import import_module

        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'tidem.breakage' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
