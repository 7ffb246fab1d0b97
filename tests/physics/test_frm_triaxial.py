"""Crushable triaxial (slow): the built-in case triaxial_frm_3d at its smoke size
(about 400 spheres), sheared to 4 % at 100 and 300 kPa, crushable and unbreakable.

Expected (the trend of seed 003 §3.2, Fig. 10: breakage grows with the confining
pressure, B_m = 1.06 % at 0.5 MPa to 2.38 % at 2 MPa; seed 004 §2.1, Marsal:
breakage lowers the friction angle of rockfill):

* more breakage events and a larger B_m (seed 003 eq. 11) at 300 than at 100 kPa;
* the peak friction angle of the crushable sample at 300 kPa below that of the
  same sample unbreakable (the same packing and seed: the only difference is the
  breakage);
"""
import pytest

pytestmark = pytest.mark.slow

OVERRIDES = ["test.sigma3=[100e3,300e3]", "test.max_strain=0.04", "output.history_every=100",
             "output.snapshots=false", "output.plots=false"]


def test_breakage_grows_with_pressure_and_lowers_friction(tmp_path):
    from tidem.cases import run_case

    on = run_case("triaxial_frm_3d", tmp_path / "frm", smoke=True,
                  overrides=[*OVERRIDES, "breakage.model=frm"])
    off = run_case("triaxial_frm_3d", tmp_path / "none", smoke=True,
                   overrides=[*OVERRIDES, "breakage.model=none"])
    lo, hi = on["results"]
    print({k: (lo.get(k), hi.get(k)) for k in ("B_m", "B_r", "breakages", "phi_peak_deg")},
          [r.get("phi_peak_deg") for r in off["results"]])
    assert hi["breakages"] > lo["breakages"] and hi["breakages"] >= 5
    assert hi["B_m"] > lo["B_m"] > 0.0 or (lo["B_m"] == 0.0 and hi["B_m"] > 0.0)
    assert hi["phi_peak_deg"] < off["results"][1]["phi_peak_deg"]
