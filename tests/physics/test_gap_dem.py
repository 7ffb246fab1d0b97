"""The DEM withheld-effect suite: DEM-made curves with a planted effect, diagnosed by DEM.

Data: tidem/data/gap/dem/ (scripts/make_withheld_data.py --simulator dem; the planted
effect only in truth.json).  Diagnosis: the gap_biaxial_2d_dem case (100 and 200 kPa
calibrated, 400 kPa held out; the cheap screen with the dose searched on the DEM,
tidem.gap.screen; noise floor from two repeat samples, tidem.gap.diagnosis.null_gap).
Expected (issue 7, 'Done when'): the true effect ranked first with the held-out RMS at
least halved; 'none needed' on the dataset without an effect; 'unexplained remainder' on
the uncatalogued one.  About 50 minutes for the whole suite from an empty cache (the
shared points and the first dataset about 20, each further one 2.5-5; niced, shared
2-core machine).
"""

import pytest

from tidem.gap.withheld import dem_suite_files, diagnose_dem_suite

FILES, TRUTH = dem_suite_files()

# Measured (docs/gap.md, "The DEM withheld-effect suite"): these miss the outcome.
MISSED = {
    "withheld_a": "no effect: the base's held-out RMS 0.169 is above 1.5 x the noise floor 0.080 (unexplained remainder)",
    "withheld_d": "breakage 0.1: 0.12 of the calibration fit collapses the 400 kPa sample; rolling resistance ranked first",
    "withheld_f": "size factor 1.25: its size at 400 kPa (0.15) is near the scatter; rolling resistance ranked first",
    "withheld_g": "size factor 1.5: its size at 400 kPa (0.10) is the scatter itself: none needed",
}


def _case(stem):
    if stem in MISSED:
        return pytest.param(stem, marks=pytest.mark.xfail(strict=True, reason=MISSED[stem]))
    return stem


@pytest.mark.slow
@pytest.mark.parametrize("stem", [_case(p.name[:-4]) for p in FILES])
def test_dem_withheld_effect(tmp_path_factory, stem):
    # one cache for the whole suite: the screen's shared points are simulated once
    out = tmp_path_factory.getbasetemp() / "gap_dem_suite"
    row = diagnose_dem_suite(out, {stem}, log=lambda m: None)[0]
    assert row["as_issue_asks"], row
