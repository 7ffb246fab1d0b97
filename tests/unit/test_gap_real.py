"""The shipped real-data CSVs of the gap diagnosis (tidem/data/gap/, SOURCE.md there) load
through the gap case machinery with the pressures, strain range and units their SOURCE.md
entries give.  Reads only the shipped files; no diagnosis is run.  Under a second."""

from pathlib import Path

import numpy as np
import pytest

import tidem
from tidem.gap.case import _curves, load_gap_case

DATA = Path(tidem.__file__).parent / "data" / "gap"

# file, confining pressures [kPa], last axial strain, peak q range per pressure [kPa], eps_v
SHIPPED = [
    ("karlsruhe_fine_sand_dense.csv", (50, 100, 200, 300, 400), 0.10, None, True),
    # q = (sr - 1) sigma3 at the source's peak ratios 3.407 (TMD4) and 3.347 (TMD1)
    ("toyoura_sand_medium_dense.csv", (100, 500), 0.20, {100: (235, 245), 500: (1160, 1180)}, True),
    # seed000.table_deviators at Table 5: peaks 2089, 2647, 4555 kPa; load step k at k x 1.5 %
    ("seed000_rockfill.csv", (400, 600, 1200), 0.15, {400: (2088, 2090), 600: (2646, 2648), 1200: (4554, 4556)},
     False),
]


@pytest.mark.parametrize("name, pressures, top, peaks, with_ev", SHIPPED, ids=[s[0] for s in SHIPPED])
def test_shipped_real_curves_load_with_their_pressures_range_and_units(name, pressures, top, peaks, with_ev):
    case = load_gap_case({"name": name, "data": {"file": str(DATA / name)}})
    curves, source = _curves(case)
    assert sorted(c.sigma3 for c in curves) == pytest.approx([1e3 * p for p in pressures])    # kPa -> Pa
    for c in curves:
        assert c.eps1[0] == 0.0 and c.eps1[-1] == pytest.approx(top)                            # percent -> 1
        assert np.all(np.diff(c.eps1) > 0)
        assert c.q_peak > 0.0 and abs(c.q[0]) < 0.01 * c.q_peak     # from rest (KFS 400 kPa: 0.44 kPa)
        assert 1.5 * c.sigma3 < c.q_peak < 6.0 * c.sigma3                                        # drained, in Pa
        if peaks:
            low, high = peaks[round(c.sigma3 / 1e3)]
            assert 1e3 * low < c.q_peak < 1e3 * high
        assert (c.eps_v is not None) == with_ev
        if with_ev:
            assert abs(c.eps_v[0]) < 1e-5 and np.max(np.abs(c.eps_v)) < 0.2


def test_seed000_csv_is_the_table_deviators_at_the_assumed_load_steps():
    from tidem.calibrate.seed000 import PRESSURES_KPA, table_deviators

    case = load_gap_case({"data": {"file": str(DATA / "seed000_rockfill.csv")}})
    by_p = {round(c.sigma3 / 1e3): c for c in _curves(case)[0]}
    for p in PRESSURES_KPA:
        c = by_p[round(p)]
        assert c.eps1 == pytest.approx(0.015 * np.arange(11))
        assert c.q[1:] == pytest.approx(1e3 * table_deviators(p), rel=1e-8)


def test_every_shipped_csv_has_a_source_entry():
    source = (DATA / "SOURCE.md").read_text()
    for name in sorted(p.name for p in DATA.glob("*.csv")):
        assert f"`{name}`" in source
