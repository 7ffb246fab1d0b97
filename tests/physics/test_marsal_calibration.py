"""Marsal calibration of bonded crushable clusters (seed 004 §2).

Expected values: Marsal's crushing law P = eta d^lambda (seed 004 eq. 1) at his three
stone sizes, 2.5, 5 and 10 cm; after calibration the crushing loads must fit it with
lambda within 0.1 and eta within 15 % of the target (issue 4, "Marsal check"), for
lambda = 1.3 and 1.7 (Marsal: 1.2 to 1.8).  Similar clusters crush at
P = k sigma_c(d) d^2 (disks as slabs as thick as the stone, tidem.breakage.marsal),
so the calibrated strength exponent beta must come out near lambda - 2.

One World holds a 12-disk cluster at each size between its own platens; every
round of every calibration restores it (one compilation for the module).
"""

import numpy as np
import pytest

from tidem.breakage import clusters as C
from tidem.breakage import marsal as M

SIZES = [0.025, 0.05, 0.1]                       # Marsal's stone sizes [m]
MATERIAL = {"name": "rock", "density": 2650.0, "kn": 1e9, "friction": 0.5}
FIRST_GUESS = C.BondLaw(modulus=1e9, tensile_strength=1.3e6, d_ref=0.05, gap=0.28)


@pytest.fixture(scope="module")
def batch(arch):
    tpl = C.template("polygon", 2, n=12, rng=np.random.default_rng(3), jitter=0.1)
    b = M.crushing_batch(tpl, SIZES, FIRST_GUESS, MATERIAL, dim=2, thickness="size",
                         speed_ratio=2e-4, arch=arch)
    yield b
    b.destroy()


@pytest.mark.parametrize("eta, exponent", [(5.0e5, 1.3), (1.6e6, 1.7)])   # P(5 cm) = 10 kN
@pytest.mark.slow   # two Marsal calibrations of three cluster sizes: over a minute
def test_calibrated_clusters_crush_on_marsal_law(batch, eta, exponent):
    target = M.MarsalLaw(eta, exponent)
    res = M.calibrate(target, None, SIZES, FIRST_GUESS, MATERIAL, dim=2, thickness="size",
                      batch=batch, max_rounds=5)
    fit = M.fit_marsal(res["sizes"], res["loads"])
    print(f"[verify] Marsal lambda = {exponent}: fit lambda = {fit.exponent:.3f}, eta = {fit.eta:.4g} "
          f"(target {eta:.4g}), beta = {res['law'].size_exponent:.3f}, rounds = {len(res['rounds'])}")
    assert res["crushed"].all() and res["converged"]
    assert abs(fit.exponent - exponent) <= 0.1
    assert abs(fit.eta / eta - 1.0) <= 0.15
    # similarity: sigma_c ~ d^(lambda - 2) within the same 0.1
    assert abs(res["law"].size_exponent - (exponent - 2.0)) <= 0.1
    # the bond strength that does it is of the order the first guess's loads say
    assert 1e6 < res["law"].tensile_strength < 5e7
    # every cluster has lost bonds by the time its load dropped
    assert np.array_equal(res["rounds"][-1]["loads"], res["loads"])
    assert (C.breakage(batch.world, batch.clusters)["broken_bonds"] > 0).all()


@pytest.mark.slow
def test_three_stones_carry_the_load_of_one_each(batch, arch):
    # Marsal's test: three like stones between one pair of platens share the load, so
    # the load per stone at the first major drop is that of one stone alone (within
    # 20 %: the three are turned alike but sit at other places under the platens)
    single = M.crush_clusters(batch, FIRST_GUESS)["loads"][1]          # the 5 cm stone
    tpl = C.template("polygon", 2, n=12, rng=np.random.default_rng(3), jitter=0.1)
    three = M.crushing_batch(tpl, [0.05], FIRST_GUESS, MATERIAL, dim=2, thickness="size",
                             speed_ratio=2e-4, arch=arch, three_stones=True)
    try:
        res = M.crush_clusters(three)
        print(f"[verify] three stones: {res['loads'][0]:.4g} N per stone, one stone {single:.4g} N")
        assert res["sizes"] == pytest.approx([0.05]) and res["crushed"].all()
        assert res["loads"][0] == pytest.approx(single, rel=0.2)
        assert len(three.clusters.members) == 3
    finally:
        three.destroy()
