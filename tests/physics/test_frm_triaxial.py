"""Crushable triaxial (slow): the built-in case triaxial_frm_3d at its smoke size
(about 400 spheres), sheared to 4 % at 100 and 300 kPa, crushable and unbreakable
(the same packing and seed: the only difference is the breakage).

Expected (the trend of seed 003 §3.2, Fig. 10: breakage grows with the confining
pressure, B_m = 1.06 % at 0.5 MPa to 2.38 % at 2 MPa; seed 004 §2.1, Marsal:
breakage lowers the friction angle of rockfill):

* more breakage events and a larger B_m (seed 003 eq. 11) at 300 than at 100 kPa;
* at both pressures a lower peak friction angle than the same sample unbreakable;
* the breakages do not loosen the sample nor upset the confinement (seed 003
  §2.3: sigma3 held by the servo through the compression): the lateral servo
  keeps sigma3 within 5 % of its target through every breakage of the shear,
  and the sample enters the shear as dense as the unbreakable one (porosity
  within 0.01; fragments grown to their mass whatever they overlap, the
  ``growth: full`` reading of seed 003, took it from 0.310 to 0.384 at 300 kPa
  and sigma3 to 3.6 times its target).

Measured (the same four runs by scripts/frm_triaxial.py --smoke with these overrides,
docs/breakage/frm.md; this test takes 2 to 15 min on two shared cores, as loaded): 7 and 30 breakages, B_m 0.079 and 0.319, peak angles
22.1 and 17.9 deg crushable against 23.6 and 30.2 deg unbreakable, sigma3 within 0.03 % and
2.7 %, porosity at the start of the shear 0.392 / 0.390 and 0.314 / 0.309.
"""
import pytest

pytestmark = pytest.mark.slow

OVERRIDES = ["test.sigma3=[100e3,300e3]", "test.max_strain=0.04", "output.history_every=100",
             "output.snapshots=false", "output.plots=false"]


def _porosity_at_shear(out, run):
    import numpy as np

    from tidem.io import read_history

    h = read_history(out / run["folder"] / "history.csv")
    shear = np.flatnonzero(np.asarray(h["phase"]) >= 1)
    return float(np.asarray(h["porosity"], float)[shear[0]])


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
    for crushable, unbreakable in zip(on["results"], off["results"]):
        assert crushable["phi_peak_deg"] < unbreakable["phi_peak_deg"]
    for run_on, run_off in zip(on["runs"], off["runs"]):
        s = run_on["summary"]
        print(run_on["label"], "sigma3 deviation max", s["sigma3_deviation_max"],
              "fragment volume filled", s["breakage"]["fragment_volume_filled"],
              "porosity at shear", _porosity_at_shear(tmp_path / "frm", run_on),
              _porosity_at_shear(tmp_path / "none", run_off))
        assert s["sigma3_deviation_max"] < 0.05
        assert abs(_porosity_at_shear(tmp_path / "frm", run_on)
                   - _porosity_at_shear(tmp_path / "none", run_off)) < 0.01
