"""Slope and dyke case formats, and the material file written by tidem calibrate."""

import pytest

from tidem.cases import load_case
from tidem.io import CaseError, material_kwargs
from tidem.stability.cases import material_of
from tidem.io.stability_schema import stability_kind

SLOPE = {"name": "s", "material": {"density": 2650, "kn": 1e6, "friction": 0.5},
         "fill": {"width": 1.0, "height": 0.5,
                  "psd": {"type": "uniform", "rmin": 0.01, "rmax": 0.015}},
         "slope": {"height": 0.4, "angle": 30}}


def test_kind_and_defaults():
    assert stability_kind(SLOPE) == "slope"
    assert stability_kind({**SLOPE, "shaking": {}}) == "dyke"
    assert stability_kind({"test": {}}) is None
    case = load_case(SLOPE)
    # seed 004 §3.2-3.3 thresholds by default
    assert case["criteria"]["force_ratio"] == 0.015 and case["criteria"]["momentum_ratio"] == 0.0005
    assert case["criteria"]["shallow_mass_ratio"] == 0.03
    assert case["criteria"]["momentum_variation"] == 4e-4
    assert case["criteria"]["window_steps"] == 50_000
    assert case["material_file"] is None and case["material"]["name"] == "fill"
    assert material_kwargs(case["material"])["friction"] == 0.5


@pytest.mark.parametrize("change, where", [
    ({"slope": {"height": 0.4}}, "slope.angle"),
    ({"judge": {"release": "gradual"}}, "judge.release_speed"),
    ({"material_file": "m.yaml"}, "material"),
    ({"fill": {**SLOPE["fill"], "base": "sand"}}, "fill.base"),
    ({"strength_reduction": {"mode": "micro"}}, "strength_reduction.mode"),
    ({"strength_reduction": {"phi_kind": "residual"}}, "strength_reduction.phi_kind"),
])
def test_errors_name_the_key(change, where):
    with pytest.raises(CaseError) as exc:
        load_case({**SLOPE, **change})
    assert where in str(exc.value) and "\n" not in str(exc.value)


def test_material_file_of_tidem_calibrate(tmp_path):
    # the file tidem calibrate writes (tidem.calibrate.material): a materials entry
    # under material:, beside what it was calibrated on
    p = tmp_path / "material.yaml"
    p.write_text("material:\n  name: sand\n  density: 2600\n  kn: 2.0e6\n  ks: 1.0e6\n"
                 "  friction: 0.4\n  damping_ratio: 0.1\n  contact: rolling\n"
                 "  rolling_friction: 0.2\nconditions: {case: biaxial fit}\n")
    material, record = material_of({"material_file": str(p), "material": None})
    assert material["kn"] == 2.0e6 and material["ks"] == 1.0e6 and material["friction"] == 0.4
    assert material["rolling_friction"] == 0.2 and material["name"] == "sand"
    assert record["path"] == str(p) and record["source"] == "biaxial fit"
    assert record["material"]["contact"] == "rolling"
    p.write_text("material:\n  name: sand\n  density: 2600\n  kn: 2.0e6\n  friction: -1\n")
    with pytest.raises(CaseError, match="material_file") as exc:
        material_of({"material_file": str(p), "material": None})
    assert "material.friction" in str(exc.value) and "\n" not in str(exc.value)
    p.write_text("kn: 2.0e6\n")
    with pytest.raises(CaseError, match="no 'material:' mapping"):
        material_of({"material_file": str(p), "material": None})


def test_relative_material_file_and_record(tmp_path):
    (tmp_path / "m.yaml").write_text("x: 1\n")
    (tmp_path / "rec.csv").write_text("0,0\n")
    import yaml

    case = {**SLOPE, "material": None, "material_file": "m.yaml", "dyke": {"length": 1.0,
            "height": 0.3, "angle": 40}, "shaking": {"signal": {"type": "record", "path": "rec.csv"}}}
    case.pop("slope")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(case))
    resolved = load_case(tmp_path / "c.yaml")
    assert resolved["material_file"] == str(tmp_path / "m.yaml")
    assert resolved["shaking"]["signal"]["path"] == str(tmp_path / "rec.csv")
    assert resolved["shaking"]["frequencies"] == [3.0, 1.0, 0.3]


def test_strength_reduction_defaults_and_table_errors(tmp_path):
    from tidem.stability.cases import phi_table

    case = load_case(SLOPE)
    sr = case["strength_reduction"]
    assert sr["mode"] == "bulk" and sr["phi_table"] == "measure" and sr["phi_kind"] == "peak"
    case = load_case({**SLOPE, "strength_reduction": {"phi_table": str(tmp_path / "none.json")}})
    with pytest.raises(CaseError, match="strength_reduction.phi_table") as exc:
        phi_table(case, None, tmp_path)
    assert "no such file" in str(exc.value) and "\n" not in str(exc.value)
    # a table named relative to the case file
    (tmp_path / "t.json").write_text('{"rows": [{"friction": 0, "phi_peak_deg": 10},'
                                     ' {"friction": 0.5, "phi_peak_deg": 28}]}')
    (tmp_path / "s.yaml").write_text("name: s\nmaterial: {density: 2650, kn: 1.0e6}\n"
                                     "fill: {width: 1.0, height: 0.5, psd: {type: uniform, "
                                     "rmin: 0.01, rmax: 0.015}}\nslope: {height: 0.4, angle: 30}\n"
                                     "strength_reduction: {phi_table: t.json}\n")
    case = load_case(tmp_path / "s.yaml")
    assert phi_table(case, None, tmp_path).phi_deg(0.5) == pytest.approx(28.0)
