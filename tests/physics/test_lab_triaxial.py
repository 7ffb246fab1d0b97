"""Triaxial compression of dense sphere packings (tidem.lab.triaxial).

One cylinder sample (500 spheres, r = 0.8-1.2 mm, densified frictionless and
consolidated to 100 kPa, then mu = 0.5: tidem.generate.prep, dense recipe) is
saved once and restored for each test; one cube sample (seed 002's six walls)
for the cube test.  The contacts are linear, kn = ks = 1e5 N/m, without
dashpots (PFC's linear model with local damping 0.7), so the stiffness number
kn / (sigma3 d) is 500 at 100 kPa and 250 at 200 kPa.  Shearing runs at the axial
strain rate of an inertial number I = 6e-4 at sigma3 (seed 003: I < 1e-3).
Specimens this small scatter: nominally equal runs differ by up to ~10 % in
q_peak (measured: the same sample sheared in the rigid and the soft cell), and
the tolerances on peak values below allow for it.

Expected values and their sources:

* Strength: a cohesionless Mohr-Coulomb material (seed 001 eq. 3, c = 0) has
  q_peak = sigma3 (N - 1), N = (1 + sin phi) / (1 - sin phi): doubling sigma3
  doubles q_peak if phi_peak does not depend on the pressure.  With linear
  contacts it does a little (the stiffness number halves), so q_peak(200) /
  q_peak(100) = 2 within 20 % (scatter included), the peak friction angles
  within 3 degrees.
* Dilatancy of a dense packing (Reynolds; Rowe's stress-dilatancy): eps_v first
  contracts, turns dilative (d eps_v / d eps1 < 0) before the peak of q, and the
  dilatancy angle (tidem.calibrate.fits, Vermeer & de Borst) is positive.
* Servo (seed 001 eq. 9-14): a proportional servo lags by
  d sigma = u kn_w Nc dt / (alpha A) while its wall moves at u; at this rate the
  lag stays below 0.5 % of sigma3 at every check of the shear (seed 003 §2.3:
  confining pressure held within 0.5 %).
* Love-Weber: in static equilibrium the average stress of the particles (the
  wall contacts included) equals the stress the walls apply, so both agree
  within 2 % whenever I < 1e-3 (the dynamic part is of order I^2).
* Membrane (seed 003: lateral wall stiffness 5 % of the particles'): the
  membrane contact stiffness is checked against 5 % of the rigid wall's.  The
  servo holds sigma3, so the mean membrane overlap sigma3 A / (kn_w Nc) stays
  constant while shearing: the membrane's compliance adds nothing to the
  measured strains, and the soft cell gives the same initial modulus (within
  10 %) and the same peak (within 15 %, scatter included) as the rigid one; what changes is the
  servo lag, proportional to kn_w (eq. 14: G ~ 1 / kn_w), hence smaller.
  (A real membrane can also bulge; a cylinder wall of one radius cannot.)
* Unloading (seed 001 §4.3): unloading to q = 0 leaves a positive residual
  (plastic) axial strain; reloading goes back past the unloading point.

Run with -s to see the measured values.
"""
import math

import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

N_SPHERES = 500
R_MEAN = 1.0e-3
KN = 1.0e5
RHO = 2650.0
MU = 0.5
I_SHEAR = 6e-4
SIGMA_LOW, SIGMA_HIGH = 100e3, 200e3
MEMBRANE = 0.05
MATERIAL = {"name": "grain", "density": RHO, "kn": KN, "ks": KN, "friction": MU}
POROSITY_PLACED = 0.36      # densification target; consolidation relaxes it (wall effect)


def shear_rate(sigma3: float) -> float:
    """Axial strain rate of inertial number I_SHEAR at p = sigma3 (seed 003 §2.3)."""
    return I_SHEAR * math.sqrt(sigma3 / RHO) / (2.0 * R_MEAN)


def _psd():
    from tidem.generate import Uniform

    return Uniform(0.8 * R_MEAN, 1.2 * R_MEAN)


def _solid_volume_wanted():
    return N_SPHERES * _psd().mean_volume(3) / (1.0 - POROSITY_PLACED)


def _triaxial(sample, sigma3, **options):
    from tidem.lab import Triaxial

    options.setdefault("max_strain", 0.04)
    options.setdefault("post_peak_strain", 0.008)
    return Triaxial(sample, sigma3=sigma3, strain_rate=shear_rate(sigma3), ramp_steps=500,
                    history_every=400, check_every=50, **options)


@pytest.fixture(scope="module")
def cylinder_runs(tmp_path_factory):
    from tidem.generate import prep
    from tidem.lab import use_membrane

    radius = (_solid_volume_wanted() / (4.0 * math.pi)) ** (1.0 / 3.0)   # H = 2 D
    sample = prep.random_cylinder_sample(_psd(), (0.0, 0.0, 0.0), radius, 4.0 * radius,
                                         POROSITY_PLACED, np.random.default_rng(3), MATERIAL)
    use_membrane(sample, 1.0)      # the membrane material exists before the first compile
    prepared = prep.prepare(sample, SIGMA_LOW)
    saved = sample.save()
    runs = {"prep": prepared}
    for key, sigma3, membrane in (("low", SIGMA_LOW, 1.0), ("high", SIGMA_HIGH, 1.0),
                                  ("soft", SIGMA_LOW, MEMBRANE)):
        sample.restore(saved)
        test = _triaxial(sample, sigma3, membrane_stiffness=membrane)
        out = tmp_path_factory.mktemp(f"triaxial_{key}")
        history = test.run(out)
        runs[key] = {"test": test, "history": history, "summary": test.summary(), "out": out}
        if key == "soft":
            runs["k_ratio"] = _wall_stiffness(sample, "lateral") / _wall_stiffness(sample, "top")
    with pytest.raises(ValueError, match="unload_at"):
        _triaxial(sample, SIGMA_LOW, unload_at=0.05)
    sample.world.destroy()
    return runs


def _wall_stiffness(sample, wall: str) -> float:
    """Normal stiffness of a sphere of the mean radius on a specimen wall, as the
    step kernel computes it (tidem.core.contact.linear)."""
    from tidem.core.contact.linear import contact_stiffness_np, pair_table

    w = sample.world
    k = sample.specimen.walls[wall]
    kn, _ = contact_stiffness_np(pair_table(w.materials), np.array([w.material_id("grain")]),
                                 np.array([w.wall_specs[k]["material"]]), np.array([R_MEAN]),
                                 np.zeros(1))
    return float(kn[0])


@pytest.fixture(scope="module")
def cube_run(tmp_path_factory):
    from tidem.generate import prep

    side = _solid_volume_wanted() ** (1.0 / 3.0)
    sample = prep.random_box_sample(_psd(), (0.0, 0.0, 0.0), (side, side, side), POROSITY_PLACED,
                                    np.random.default_rng(4), MATERIAL)
    prepared = prep.prepare(sample, SIGMA_LOW)
    test = _triaxial(sample, SIGMA_LOW, max_strain=0.025, post_peak_strain=None, unload_at=0.01,
                     consolidate=False)
    out = tmp_path_factory.mktemp("triaxial_cube")
    history = test.run(out)
    run = {"prep": prepared, "test": test, "history": history, "summary": test.summary(), "out": out}
    sample.world.destroy()
    return run


# ---------------------------------------------------------------------- cylinder
def test_peak_q_grows_with_sigma3(cylinder_runs):
    lo, hi = cylinder_runs["low"]["summary"], cylinder_runs["high"]["summary"]
    ratio = hi["q_peak"] / lo["q_peak"]
    report("triaxial peak q", q_peak_100=lo["q_peak"], q_peak_200=hi["q_peak"], ratio=ratio,
           phi_100=lo["phi_peak_deg"], phi_200=hi["phi_peak_deg"],
           eps1_peak_100=lo["eps1_at_q_peak"], eps1_peak_200=hi["eps1_at_q_peak"],
           porosity=cylinder_runs["prep"]["porosity"])
    assert abs(ratio / 2.0 - 1.0) < 0.20               # Mohr-Coulomb, c = 0
    assert abs(hi["phi_peak_deg"] - lo["phi_peak_deg"]) < 3.0


@pytest.mark.parametrize("key", ["low", "high"])
def test_dense_sample_dilates(cylinder_runs, key):
    s = cylinder_runs[key]["summary"]
    report(f"triaxial dilatancy {key}", eps_v_max=s["eps_v_max_contraction"],
           eps1_turn=s["eps1_at_max_contraction"], eps1_q_peak=s["eps1_at_q_peak"],
           eps_v_end=s["eps_v_end"], psi_deg=s["psi_deg"])
    assert s["eps_v_max_contraction"] > 0.0                      # contracts first
    assert 0.0 < s["eps1_at_max_contraction"] < s["eps1_at_q_peak"]   # turns before the peak
    assert s["eps_v_end"] < s["eps_v_max_contraction"] - 1e-3   # then dilates
    assert s["psi_deg"] > 0.0


@pytest.mark.parametrize("key", ["low", "high", "soft"])
def test_servo_holds_sigma3_while_shearing(cylinder_runs, key):
    s = cylinder_runs[key]["summary"]
    report(f"triaxial servo {key}", sigma3_mean=s["sigma3_mean"], dev_mean=s["sigma3_deviation_mean"],
           dev_max=s["sigma3_deviation_max"], checks=s["checks"])
    assert s["sigma3_deviation_max"] < 0.005


@pytest.mark.parametrize("key", ["low", "high"])
def test_love_weber_matches_wall_stresses(cylinder_runs, key):
    h = cylinder_runs[key]["history"]
    s = cylinder_runs[key]["summary"]
    shear = h["phase"] == cylinder_runs[key]["test"].state["shear_phase"]
    quasi_static = shear & (h["I"] < 1e-3)
    err1 = np.abs(h["lw_sigma1"] / h["sigma1"] - 1)[quasi_static]
    err3 = np.abs(h["lw_sigma3"] / h["sigma3"] - 1)[quasi_static]
    report(f"triaxial Love-Weber {key}", max_err_sigma1=err1.max(), max_err_sigma3=err3.max(),
           rows=int(quasi_static.sum()), I_max=float(h["I"][shear].max()))
    assert quasi_static.sum() >= 10
    assert err1.max() < 0.02 and err3.max() < 0.02
    assert s["love_weber_error_max"] < 0.02


def test_soft_membrane_same_stiffness_and_peak(cylinder_runs):
    rigid, soft = cylinder_runs["low"]["summary"], cylinder_runs["soft"]["summary"]
    k_ratio = cylinder_runs["k_ratio"]
    report("triaxial membrane", k_ratio=k_ratio, E_i_rigid=rigid["E_i"], E_i_soft=soft["E_i"],
           E50_rigid=rigid["E50"], E50_soft=soft["E50"], q_peak_rigid=rigid["q_peak"],
           q_peak_soft=soft["q_peak"], lag_rigid=rigid["sigma3_deviation_mean"],
           lag_soft=soft["sigma3_deviation_mean"], lw_err_soft=soft["love_weber_error_max"])
    assert k_ratio == pytest.approx(MEMBRANE, rel=1e-9)
    assert abs(soft["E_i"] / rigid["E_i"] - 1.0) < 0.10
    assert abs(soft["q_peak"] / rigid["q_peak"] - 1.0) < 0.15
    assert soft["sigma3_deviation_mean"] < 0.5 * rigid["sigma3_deviation_mean"]


def test_outputs(cylinder_runs):
    import json

    from tidem.io import read_history

    out = cylinder_runs["low"]["out"]
    h = read_history(out / "history.csv")
    for col in ("eps1", "eps_v", "sigma1", "sigma3", "q", "p", "stress_ratio", "eta", "lw_sigma1",
                "lw_sigma3", "CN", "CN_eff", "porosity", "I"):
        assert col in h
    shear = h["phase"] == 1
    assert np.allclose(h["p"], (h["sigma1"] + 2 * h["sigma3"]) / 3)
    assert h["eps1"][shear][0] == 0.0 and h["eps_v"][shear][0] == 0.0
    info = json.loads((out / "summary.json").read_text())
    assert [p["name"] for p in info["phases"]] == ["consolidate", "shear"]
    assert info["q_peak"] == pytest.approx(cylinder_runs["low"]["summary"]["q_peak"])
    for name in ("triaxial.png", "stress_ratio.png"):
        assert (out / name).stat().st_size > 0


# ---------------------------------------------------------------------- cube
def test_cube_triaxial_with_unloading(cube_run):
    s, h, test = cube_run["summary"], cube_run["history"], cube_run["test"]
    phases = [p["name"] for p in test.phase_log]
    shear = np.isin(h["phase"], sorted(test._shearing_phases())) & (h["I"] < 1e-3)
    err = max(np.abs(h["lw_sigma1"] / h["sigma1"] - 1)[shear].max(),
              np.abs(h["lw_sigma3"] / h["sigma3"] - 1)[shear].max())
    report("triaxial cube", q_peak=s["q_peak"], phi_peak=s["phi_peak_deg"],
           dev_max=s["sigma3_deviation_max"], lw_err=err, q_unloaded=s["q_unloaded"],
           plastic_strain=s["plastic_strain"], E_ur=s["E_ur"], E50=s["E50"],
           eps_v_max=s["eps_v_max_contraction"], porosity=cube_run["prep"]["porosity"])
    assert phases == ["shear", "unload", "reload"]
    assert s["sigma3_deviation_max"] < 0.005            # four side walls, each servoed
    assert err < 0.02
    assert abs(s["q_unloaded"]) < 0.05 * SIGMA_LOW     # back to sigma1 = sigma3
    assert 0.0 < s["plastic_strain"] < s["eps1_unload"]  # residual strain (seed 001 §4.3)
    assert h["eps1"][-1] > s["eps1_unload"]             # reloaded past the unloading point
