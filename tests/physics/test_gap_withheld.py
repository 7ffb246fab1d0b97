"""The withheld-effect suite: each catalogued effect at two strengths, none, and one not catalogued.

Data: tidem.gap.withheld (the closed-form effect model, 1 % seeded scatter, 50-400 kPa;
400 kPa held out).  Expected (issue 7, 'Done when'): the true effect ranked first and the
held-out RMS gap at least 50 % smaller once it is added; no effect -> 'none needed'; a
pressure-dependent contact stiffness (not catalogued) -> 'unexplained remainder'.
"""

import pytest

from tidem.calibrate.calibration import Parameter
from tidem.gap import EffectModel, Options, catalogue, diagnose
from tidem.gap.withheld import suite, withheld_curves

START = [Parameter("kn", 3.5e7, 1e7, 2e8), Parameter("ks_kn", 0.65, 0.05, 1.0), Parameter("mu", 0.35, 0.05, 1.5)]


def _diagnose(data):
    return diagnose(withheld_curves(data), lambda p: EffectModel(tuple(p), max_strain=0.05 * 1.001, points=101),
                    START, catalogue(["rolling_resistance", "breakage", "upscaling"]), [400e3], Options())


@pytest.mark.slow
@pytest.mark.parametrize("data", suite(), ids=lambda d: d.label)
def test_withheld_effect_is_found(data):
    d = _diagnose(data)
    if data.effect is None:
        assert d["verdict"] == "none needed"
    elif data.effect == "uncatalogued":
        assert d["verdict"] == "unexplained remainder" and d["effect"] is None
    else:
        assert d["ranking"][0]["effect"] == data.effect
        assert d["ranking"][0]["held_out_rms"] <= 0.5 * d["base"]["held_out"]["rms"]
        assert d["verdict"] == "explained"
