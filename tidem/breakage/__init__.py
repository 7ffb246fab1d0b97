"""Crushable particles: fragment replacement (Weibull strength, Apollonian
fragments; seed 003 §2.2) and breakage measures (size distribution, Marsal's and
Hardin's and Einav's indices)."""

from .apollonian import apollonian_2d, apollonian_3d, fragment_set
from .frm import (FragmentReplacement, ParticleStress, WeibullStrength, crushing_force,
                  octahedral_shear_stress)
from .metrics import (breakage_counts, einav_breakage, hardin_breakage, marsal_bg,
                      marsal_breakage, psd_by_mass, retained, sieve_sizes)

__all__ = ["FragmentReplacement", "ParticleStress", "WeibullStrength", "crushing_force",
           "octahedral_shear_stress", "apollonian_2d", "apollonian_3d", "fragment_set",
           "psd_by_mass", "retained", "sieve_sizes", "marsal_breakage", "marsal_bg",
           "hardin_breakage", "einav_breakage", "breakage_counts"]
