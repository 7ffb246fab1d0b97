"""Loading programmes of the oedometer and cyclic tests: the parts that need no World."""
import math

import numpy as np
import pytest

from tidem.calibrate.fits import Branch
from tidem.lab.cyclic import cycle_stresses
from tidem.lab.oedometer import Oedometer


def test_cycle_stresses_follow_seed_003():
    # q_max = S_L q_peak, q_min = (1 - U_a) q_max
    assert cycle_stresses(300e3, 0.7, 0.5) == pytest.approx((105e3, 210e3))
    assert cycle_stresses(300e3, 0.25, 1.0) == pytest.approx((0.0, 75e3))


@pytest.mark.parametrize("args, what", [((0.0, 0.5, 0.5), "q_peak"), ((1e5, 0.0, 0.5), "S_L"),
                                        ((1e5, 1.2, 0.5), "S_L"), ((1e5, 0.5, 0.0), "U_a"),
                                        ((1e5, 0.5, 1.5), "U_a")])
def test_cycle_stresses_reject_bad_input(args, what):
    with pytest.raises(ValueError, match=what):
        cycle_stresses(*args)


def test_branch_modulus_is_the_secant_on_the_branch():
    # stage ends 100 200 400 800 | 400 100 | 400 1600 kPa of a linear material, Es = 50 MPa
    # on loading, 100 MPa on unloading and reloading up to 800 kPa
    sv = np.array([100, 200, 400, 800, 400, 100, 400, 1600]) * 1e3
    ev = np.empty(sv.size)
    ev[:4] = sv[:4] / 50e6
    ev[4:6] = ev[3] - (800e3 - sv[4:6]) / 100e6
    ev[6] = ev[5] + (sv[6] - sv[5]) / 100e6
    ev[7] = ev[6] + (sv[7] - sv[6]) / 50e6
    loading, unloading, reloading = Branch("loading", 0, 4), Branch("unloading", 3, 6), \
        Branch("reloading", 5, 8)
    assert Oedometer._branch_modulus(sv, ev, loading, 400e3, 800e3) == pytest.approx(50e6)
    assert Oedometer._branch_modulus(sv, ev, unloading, 400e3, 800e3) == pytest.approx(100e6)
    # the reloading branch counts up to the previous maximum (800 kPa) only
    assert Oedometer._branch_modulus(sv, ev, reloading, 100e3, 400e3, reloading=True) == \
        pytest.approx(100e6)
    assert math.isnan(Oedometer._branch_modulus(sv, ev, reloading, 400e3, 800e3, reloading=True))
    # a stress within 1 % of a branch end snaps to it; one beyond is not on the branch
    assert Oedometer._branch_modulus(sv, ev, loading, 400e3, 805e3) == pytest.approx(50e6)
    assert math.isnan(Oedometer._branch_modulus(sv, ev, loading, 400e3, 900e3))
    assert math.isnan(Oedometer._branch_modulus(sv, ev, None, 400e3, 800e3))
