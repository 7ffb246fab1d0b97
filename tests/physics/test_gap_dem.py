"""The DEM withheld-effect suite: DEM-made curves with a planted effect, diagnosed by DEM.

Data: tidem/data/gap/dem/ (scripts/make_withheld_data.py --simulator dem; the planted
effect only in truth.json).  Diagnosis: the gap_biaxial_2d_dem case (the cheap screen,
tidem.gap.screen; noise floor from two repeat samples).  Expected (issue 7, 'Done when'):
the true effect ranked first with the held-out RMS at least halved; 'none needed' on the
dataset without an effect; 'unexplained remainder' on the uncatalogued one.  About 25
minutes for the shared points and the first dataset, 3-6 minutes for each further one
(niced, shared 2-core machine).
"""

import pytest

from tidem.gap.withheld import dem_suite_files, diagnose_dem_suite

FILES, TRUTH = dem_suite_files()

# Measured (docs/gap.md, "The DEM withheld-effect suite"): these miss the outcome.
MISSED = {
    "withheld_b": "mu_r 0.08: ranked first, but the held-out RMS falls by 46 %, not 50 %",
    "withheld_e": "breakage 0.1: the dose interpolation fits 0.15, ranked last",
    "withheld_d": "breakage 0.05: barely acts at the held-out 200 kPa (gap below the noise floor: none needed)",
    "withheld_f": "size factor 1.25: the dose interpolation fits 1.38, ranked last",
    "withheld_g": "size factor 1.5: the dose interpolation fits 1.28, which worsens the held-out curve",
    "withheld_h": "uncatalogued kn ~ sigma3^(1/3) equals the base's at the held-out 200 kPa: none needed",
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
