"""Calibration of micro-parameters against lab curves.

``fits``: post-processing fits of lab curves (strength, dilatancy, moduli, the cyclic
laws of seed 003 eq. 8 and 12-14, the pressure dependence of seed 000 eq. 14-16,
oedometer indices). Pure numpy / scipy.

The calibration itself (``tidem calibrate``, docs/calibration.md):

* ``data``: the measured-curve CSV layout and its checks;
* ``design``, ``surface``, ``objective``, ``optimise``: seed 000's designs (eq. 6-12),
  quadratic response surfaces (eq. 3), the RMS objective (eq. 13), BFGS and
  Levenberg-Marquardt, parameter standard errors;
* ``simulator``: one design point, a lab case run at a parameter set;
  ``synthetic``: a closed-form stand-in of the same layout;
* ``executors``, ``cache``: local pool, Dask, Ray; results on disk by parameter hash;
* ``calibration``: the two methods and the case driver; ``material``, ``report``:
  the material file and the Markdown report; ``seed000``: the paper's Tables 1-5.
"""

from .fits import (
    PA_SEED000, PA_SEED003, Branch, CycleMeasures, Fit,
    compression_index, constrained_modulus, cycle_markers, cyclic_measures, dilatancy_angle,
    fit_janbu, fit_plastic_strain_law, fit_power_law, fit_pressure_dependence, fit_resilient_modulus,
    friction_angles, hyperbolic_fit, initial_tangent_modulus, mobilised_friction_angle,
    mohr_coulomb_envelope, oedometer_indices, plastic_strain_law, power_law, secant_modulus_e50,
    split_branches,
)

__all__ = [
    "Fit", "Branch", "CycleMeasures", "PA_SEED000", "PA_SEED003",
    "mobilised_friction_angle", "friction_angles", "mohr_coulomb_envelope",
    "dilatancy_angle", "secant_modulus_e50", "initial_tangent_modulus", "hyperbolic_fit",
    "plastic_strain_law", "fit_plastic_strain_law",
    "power_law", "fit_power_law", "fit_pressure_dependence", "fit_janbu", "fit_resilient_modulus",
    "split_branches", "constrained_modulus", "compression_index", "oedometer_indices",
    "cycle_markers", "cyclic_measures",
]
