"""The DEM withheld-effect suite: DEM-made curves with a planted effect, diagnosed by DEM.

Data: tidem/data/gap/dem/ (scripts/make_withheld_data.py --simulator dem; the planted
effect only in truth.json; a 650-disk biaxial).  Diagnosis: the gap_biaxial_2d_dem case
(200 and 400 kPa calibrated, 100 kPa held out; the cheap screen with the dose searched on
the DEM, tidem.gap.screen; noise floor from three repeat samples,
tidem.gap.diagnosis.null_gap).  Expected (issue 7, 'Done when'): the true effect ranked
first with the held-out RMS at least halved; 'none needed' on the dataset without an
effect; 'unexplained remainder' on the uncatalogued one.  About 50 minutes of CPU for the
whole suite from an empty cache (the shared points and the first dataset about 17, each
further one 3-6; niced, shared 2-core machine).
"""

import pytest

from tidem.gap.withheld import dem_suite_files, diagnose_dem_suite

FILES, TRUTH = dem_suite_files()

# Measured (docs/gap.md, "The DEM withheld-effect suite"): these miss the outcome.
MISSED = {
    "withheld_d": "breakage 0.08 acts at the calibration pressures; ranked first, but at the held-out 100 kPa "
                  "the refitted base meets the data (0.130 within 0.168): none needed",
    "withheld_e": "breakage 0.12: at the held-out 100 kPa rolling resistance meets the weakened curve (0.077) "
                  "and breakage takes off 3 % (0.265 -> 0.257): explained by the wrong effect",
    "withheld_f": "size factor 2: beyond a kn refit up-scaling is a finite-size effect below the coarse sample's "
                  "scatter (docs/gap.md); the kept packing (1.5) misses 100 kPa worse than the base (0.53 vs 0.39)",
    "withheld_g": "size factor 3: as f; the kept packing (2.5) misses 100 kPa worse than the base (0.50 vs 0.28)",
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
