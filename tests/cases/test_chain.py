"""The README's main command: the whole chain (biaxial test, calibration, slope
verdict, dyke shake), at its smoke size through the CLI."""

import json

import pytest
from PIL import Image

from tidem.cli import main


@pytest.mark.slow   # about five minutes on two cores: a calibration and three DEM cases
def test_chain_smoke_runs_every_stage_from_the_calibrated_material(tmp_path, capsys, monkeypatch):
    # a relative --out, as README writes it: every stage must find the files of the one before
    monkeypatch.chdir(tmp_path)
    assert main(["chain", "--smoke", "--out", "chain"]) == 0
    out = tmp_path / "chain"
    text = capsys.readouterr().out
    s = json.loads((out / "chain.json").read_text())
    st = s["stages"]
    assert "calibrated" in text and "slope" in text
    # stage 1's curves are stage 2's data; stage 2's material file builds stages 3 and 4
    assert (out / "biaxial" / "curves.csv").is_file()
    assert st["calibration"]["material"] == str(out / "calibration" / "material.yaml")
    assert set(st["calibration"]["parameters"]) == {"kn", "ks_kn", "mu"}
    for stage in ("slope", "dyke"):
        summary = json.loads((out / stage / "summary.json").read_text())
        assert summary["material"]["file"]["path"] == st["calibration"]["material"]
        assert summary["verdict"] in ("stable", "unstable", "failed")
    assert [r["frequency"] for r in st["dyke"]["runs"]] == [3.0]
    for png in ("biaxial/q_eps1.png", "calibration/fit.png", "slope/fill_unbalanced.png",
                "dyke/max_acceleration.png"):
        assert Image.open(out / png).size[0] > 100
    assert (out / "chain.md").read_text().startswith("# tidem")
