"""Slope stability: fills and slopes (slope.py), the local and global criteria
of seed 004 §3 with a verdict (criteria.py), the factor of safety by strength
reduction (strength.py) in bulk or contact terms, the bulk friction angle
against the contact friction measured by biaxial tests (bulk.py) and the slope
case (cases.py)."""

from .bulk import PhiTable, measure_phi_table
from .criteria import VERDICTS, Thresholds
from .slope import Fill, FillSpec, build_fill, dyke_profile, judge, slope_profile
from .strength import infinite_slope_fos, strength_reduction

__all__ = ["Thresholds", "VERDICTS", "Fill", "FillSpec", "build_fill", "slope_profile",
           "dyke_profile", "judge", "strength_reduction", "infinite_slope_fos", "PhiTable",
           "measure_phi_table"]
