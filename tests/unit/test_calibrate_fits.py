"""Post-processing fits on synthetic curves whose answers are known in closed form."""

import math

import numpy as np
import pytest

from tidem.calibrate import fits

KPA = 1e3


# -- strength -------------------------------------------------------------------
def _sigma1_for(phi_deg, sigma3, c=0.0):
    """Mohr-Coulomb failure: sigma1 = sigma3 Kp + 2 c sqrt(Kp), Kp = (1 + sin phi)/(1 - sin phi)."""
    s = np.sin(np.radians(phi_deg))
    kp = (1 + s) / (1 - s)
    return sigma3 * kp + 2 * c * np.sqrt(kp)


def test_peak_and_residual_friction_angle():
    eps1 = np.linspace(0, 0.2, 401)
    # mobilised angle rises to 40 deg at eps1 = 0.04, softens to 32 deg from eps1 = 0.12 on
    phi = np.interp(eps1, [0, 0.04, 0.12, 0.2], [5, 40, 32, 32])
    sigma3 = np.full_like(eps1, 200 * KPA)
    fit = fits.friction_angles(_sigma1_for(phi, sigma3), sigma3, residual_fraction=0.3)
    assert fit["phi_peak_deg"] == pytest.approx(40, abs=1e-9)
    assert eps1[int(fit["peak_index"])] == pytest.approx(0.04)
    assert fit["phi_residual_deg"] == pytest.approx(32, abs=1e-9)
    # by strain: the last half of the eps1 range still holds part of the softening branch
    by_strain = fits.friction_angles(_sigma1_for(phi, sigma3), sigma3, residual_fraction=0.5, eps1=eps1)
    assert 32 < by_strain["phi_residual_deg"] < 33.5
    with pytest.raises(ValueError, match="must not decrease"):
        fits.friction_angles(_sigma1_for(phi, sigma3), sigma3, eps1=eps1[::-1])


def test_mohr_coulomb_envelope_recovers_c_and_phi():
    sigma3 = np.array([100, 200, 400, 800]) * KPA
    fit = fits.mohr_coulomb_envelope(_sigma1_for(35.0, sigma3, c=20 * KPA), sigma3)
    assert fit["phi_deg"] == pytest.approx(35.0, abs=1e-9)
    assert fit["c"] == pytest.approx(20 * KPA, rel=1e-9)
    assert fit.r2 == pytest.approx(1.0)
    assert fit.predict(0.0) == pytest.approx(20 * KPA)
    through_origin = fits.mohr_coulomb_envelope(_sigma1_for(30.0, sigma3), sigma3, cohesion=False)
    assert through_origin["phi_deg"] == pytest.approx(30.0, abs=1e-9) and through_origin["c"] == 0.0
    with pytest.raises(ValueError, match="at least 2 points"):
        fits.mohr_coulomb_envelope([300 * KPA], [100 * KPA])


# -- dilatancy -------------------------------------------------------------------
def test_dilatancy_angle_triaxial_and_biaxial():
    psi = 15.0
    s = math.sin(math.radians(psi))
    rate = 2 * s / (1 - s)  # from sin psi = rate / (2 + rate), rate = -d eps_v / d eps1
    eps1 = np.linspace(0, 0.1, 501)
    # contraction at slope 0.3 up to eps1 = 0.02, then a dilation at `rate` from eps1 = 0.03
    eps_v = np.interp(eps1, [0, 0.02, 0.03, 0.1], [0, 0.006, 0.006 - 0.004 * rate, 0.006 - 0.074 * rate])
    fit = fits.dilatancy_angle(eps1, eps_v, window=0.2)
    assert fit["psi_deg"] == pytest.approx(psi, abs=1e-9)
    assert fit["rate"] == pytest.approx(rate)
    assert fit["eps1_start"] >= 0.03 - 1e-12 and fit.r2 == pytest.approx(1.0)
    # the same strains given as a lateral strain: eps3 = (eps_v - eps1)/2 (3D), eps2 = eps_v - eps1 (2D)
    tri = fits.dilatancy_angle(eps1, eps_lateral=(eps_v - eps1) / 2, dim=3, window=0.2)
    bi = fits.dilatancy_angle(eps1, eps_lateral=eps_v - eps1, dim=2, window=0.2)
    assert tri["psi_deg"] == pytest.approx(psi) and bi["psi_deg"] == pytest.approx(psi)
    contraction = fits.dilatancy_angle(eps1, eps_v, strain_range=(0.0, 0.02))
    assert contraction["psi_deg"] == pytest.approx(math.degrees(math.asin(-0.3 / 1.7)))
    with pytest.raises(ValueError, match="must not decrease"):
        fits.dilatancy_angle(np.r_[eps1[:10], eps1[8], eps1[10:]], np.r_[eps_v[:10], 0, eps_v[10:]])
    with pytest.raises(ValueError, match="exactly one"):
        fits.dilatancy_angle(eps1)


# -- moduli ------------------------------------------------------------------------
def test_e50_and_initial_tangent_on_linear_then_saturating_curve():
    E, q_f = 50e6, 600 * KPA
    eps1 = np.linspace(0, 0.1, 2001)
    e_y = 0.5 * q_f / E  # linear up to half the strength, then exponential approach (same slope)
    q = np.where(eps1 <= e_y, E * eps1, q_f - 0.5 * q_f * np.exp(-(eps1 - e_y) * E / (0.5 * q_f)))
    e50 = fits.secant_modulus_e50(eps1, q)
    assert e50["E50"] == pytest.approx(E, rel=1e-6)  # half the peak lies on the straight part
    assert e50["q_peak"] == pytest.approx(q_f, rel=1e-6)
    tangent = fits.initial_tangent_modulus(eps1, q, q_fraction=0.3)
    assert tangent["E_i"] == pytest.approx(E, rel=1e-9) and tangent.r2 == pytest.approx(1.0)
    with pytest.raises(ValueError, match="rising branch"):
        fits.secant_modulus_e50(eps1[:5], q[::-1][:5])


def test_hyperbolic_fit_recovers_duncan_chang_parameters():
    E_i, q_ult = 80e6, 1.2e6
    eps1 = np.linspace(0, 0.05, 300)
    q = eps1 / (1 / E_i + eps1 / q_ult)
    fit = fits.hyperbolic_fit(eps1, q)
    assert fit["E_i"] == pytest.approx(E_i, rel=1e-8)
    assert fit["q_ult"] == pytest.approx(q_ult, rel=1e-8)
    assert fit["R_f"] == pytest.approx(q[-1] / q_ult, rel=1e-8)
    assert fit.predict(0.01) == pytest.approx(0.01 / (1 / E_i + 0.01 / q_ult))


# -- seed 003 eq. 8 ------------------------------------------------------------
PAPER_EQ8 = (0.03583, 0.42066, 1.41605)  # seed 003 §3: eps_1^p fit, R^2 = 0.9997


def test_plastic_strain_law_recovers_paper_parameters_from_noisy_data():
    n = np.arange(1, 51)
    clean = fits.plastic_strain_law(n, *PAPER_EQ8)
    # noise of 2.5e-5 strain gives R^2 about 0.9997 on this curve, as the paper reports
    noisy = clean + 2.5e-5 * np.random.default_rng(7).standard_normal(n.size)
    fit = fits.fit_plastic_strain_law(n, noisy)
    assert fit["alpha"] == pytest.approx(PAPER_EQ8[0], rel=0.02)
    assert fit["beta"] == pytest.approx(PAPER_EQ8[1], rel=0.05)
    assert fit["gamma"] == pytest.approx(PAPER_EQ8[2], rel=0.03)
    assert fit.r2 > 0.999
    exact = fits.fit_plastic_strain_law(n, clean)
    np.testing.assert_allclose([exact["alpha"], exact["beta"], exact["gamma"]], PAPER_EQ8, rtol=1e-8)
    assert exact["asymptote"] == pytest.approx(PAPER_EQ8[0] / PAPER_EQ8[2])
    dilative = fits.fit_plastic_strain_law(n, -clean)
    assert dilative["alpha"] == pytest.approx(-PAPER_EQ8[0], rel=1e-8)
    np.testing.assert_allclose(dilative.predict(n), -clean, rtol=1e-8)
    with pytest.raises(ValueError, match="at least 4 points"):
        fits.fit_plastic_strain_law([1, 2, 3], [0.01, 0.015, 0.017])


# -- power laws: seed 000 eq. 14-16, seed 003 eq. 12-14 -----------------------
def test_seed000_table5_pressure_laws():
    # seed 000 Table 5 (identified PFC parameters): kn, ks in MN/m, f, at sigma_c in kPa
    sigma3 = np.array([400, 600, 1200]) * KPA
    table5 = {"kn": [86.504, 128.88, 144.31], "ks": [83.224, 124.45, 137.12], "f": [0.9175, 0.9192, 1.0389]}
    result = fits.fit_pressure_dependence(sigma3, table5, pa=fits.PA_SEED000)
    # log-space regression (Pa = 100 kPa): kn 51.7 x^0.433, ks 50.8 x^0.421, f 0.763 x^0.120
    # (the paper prints 51.1/0.437, 50.5/0.423, 0.763/0.120)
    for name, (coefficient, exponent) in {"kn": (51.7, 0.433), "ks": (50.8, 0.421), "f": (0.763, 0.120)}.items():
        assert result[name]["coefficient"] == pytest.approx(coefficient, abs=0.05 if name != "f" else 5e-4)
        assert result[name]["exponent"] == pytest.approx(exponent, abs=5e-4)
    assert result["kn"].predict(1200 * KPA) == pytest.approx(51.72 * 12 ** 0.4332, rel=1e-3)


def test_power_law_nonlinear_and_janbu():
    pressure = np.array([0.5, 1.0, 1.5, 2.0]) * 1e6
    K, n = 650.0, 0.48
    modulus = K * fits.PA_SEED003 * (pressure / fits.PA_SEED003) ** n
    for method in ("log", "nonlinear"):
        fit = fits.fit_janbu(pressure, modulus, method=method)
        assert fit["K"] == pytest.approx(K, rel=1e-8) and fit["n"] == pytest.approx(n, rel=1e-8)
        assert fit.r2 == pytest.approx(1.0)
    np.testing.assert_allclose(fit.predict(pressure), modulus, rtol=1e-8)
    # on scattered data each method minimises its own residual: linear-space SSE for 'nonlinear'
    noisy = modulus * np.array([1.05, 0.97, 1.02, 0.99])
    sse = {method: float(np.sum((fits.fit_janbu(pressure, noisy, method=method).predict(pressure) - noisy) ** 2))
           for method in ("log", "nonlinear")}
    assert sse["nonlinear"] < sse["log"]
    with pytest.raises(ValueError, match="positive"):
        fits.fit_power_law([1.0, -2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="method"):
        fits.fit_janbu(pressure, modulus, method="cubic")


def test_resilient_modulus_law_seed003_eq14():
    alphas = (968.08, 0.22344, -0.38318, -0.40809)  # seed 003 eq. 14 parameters
    grid = np.array(np.meshgrid([0.5e6, 1e6, 1.5e6, 2e6], [0.5, 0.7, 0.9], [0.25, 0.5, 1.0])).reshape(3, -1)
    p, s_l, u_a = grid
    law = fits.PA_SEED003 * alphas[0] * (p / fits.PA_SEED003) ** alphas[1] * s_l ** alphas[2] * u_a ** alphas[3]
    noisy = law * np.exp(0.01 * np.random.default_rng(3).standard_normal(law.size))
    for method in ("log", "nonlinear"):
        fit = fits.fit_resilient_modulus(p, s_l, u_a, noisy, method=method)
        assert fit["alpha1"] == pytest.approx(alphas[0], rel=0.05)
        np.testing.assert_allclose([fit["alpha2"], fit["alpha3"], fit["alpha4"]], alphas[1:], atol=0.02)
        assert fit.r2 > 0.99
    np.testing.assert_allclose(fit.predict(p, s_l, u_a), law, rtol=0.05)
    with pytest.raises(ValueError, match="vary independently"):
        fits.fit_resilient_modulus(p, np.full_like(p, 0.7), u_a, law)


# -- oedometer ---------------------------------------------------------------------
E0, CC, CS, S0 = 0.70, 0.12, 0.02, 50 * KPA


def _oedometer_history():
    """Load 50 -> 1600 kPa on Cc, unload to 200 kPa on Cs, reload to 1600 kPa on Cs."""
    load = np.geomspace(S0, 1600 * KPA, 201)
    unload = np.geomspace(1600 * KPA, 200 * KPA, 101)[1:]
    reload = np.geomspace(200 * KPA, 1600 * KPA, 101)[1:]
    e_top = E0 - CC * np.log10(1600 * KPA / S0)
    e = np.concatenate([E0 - CC * np.log10(load / S0), e_top + CS * np.log10(1600 * KPA / unload),
                        e_top + CS * np.log10(1600 * KPA / reload)])
    return np.concatenate([load, unload, reload]), e


def test_branches_constrained_modulus_and_indices():
    sigma, e = _oedometer_history()
    jitter = 1 + 2e-4 * np.sin(np.arange(sigma.size) * 2.1)  # servo noise must not split branches
    kinds = [b.kind for b in fits.split_branches(sigma * jitter)]
    assert kinds == ["loading", "unloading", "reloading"]
    eps_v = (E0 - e) / (1 + E0)
    # exact secant, eps_v(s) = Cc lg(s / s0) / (1 + e0), up to linear interpolation between samples
    expected = 500 * KPA * (1 + E0) / (CC * math.log10(2.0))
    secant = fits.constrained_modulus(sigma, eps_v, 500 * KPA, 1000 * KPA)
    assert secant["Es"] == pytest.approx(expected, rel=1e-4)
    regression = fits.constrained_modulus(sigma, eps_v, 500 * KPA, 1000 * KPA, method="regression")
    assert regression["Es"] == pytest.approx(expected, rel=0.05)
    indices = fits.oedometer_indices(sigma, e)
    assert indices["Cc"]["index"] == pytest.approx(CC, rel=1e-9)
    assert indices["Cs"]["index"] == pytest.approx(CS, rel=1e-9)
    with pytest.raises(ValueError, match="first loading branch spans"):
        fits.constrained_modulus(sigma, eps_v, 500 * KPA, 2000 * KPA)


# -- cyclic --------------------------------------------------------------------------
def _cyclic_history(cycles=20, q_max=800 * KPA, e_r=200e6, points=40):
    """Linear loops between q = 0 and q_max: unloading at the resilient modulus e_r, loading
    softer by the plastic increment of seed 003 eq. 8. Returns eps1, q, markers."""
    plastic = fits.plastic_strain_law(np.arange(0, cycles + 1), *PAPER_EQ8)
    eps, q, marks, start = [], [], [], 0.004  # strain already reached when cycling starts
    up = np.linspace(0, 1, points, endpoint=False)
    for k in range(1, cycles + 1):
        peak = start + plastic[k] - plastic[k - 1] + q_max / e_r
        eps += list(start + up * (peak - start)) + list(peak - up * q_max / e_r)
        q += list(up * q_max) + list(q_max * (1 - up))
        marks += [k] * (2 * points)
        start = peak - q_max / e_r
    return np.array(eps + [start]), np.array(q + [0.0]), np.array(marks + [cycles])


def test_cyclic_measures_from_markers_and_from_reversals():
    eps1, q, marks = _cyclic_history()
    q_max, e_r = 800 * KPA, 200e6
    plastic = fits.plastic_strain_law(np.arange(1, 21), *PAPER_EQ8)
    for measures in (fits.cyclic_measures(eps1, q, marks), fits.cyclic_measures(eps1, q)):
        np.testing.assert_array_equal(measures.n, np.arange(1, 21))
        np.testing.assert_allclose(measures.plastic_accumulated, plastic, rtol=1e-9)
        np.testing.assert_allclose(measures.resilient, q_max / e_r, rtol=1e-9)
        np.testing.assert_allclose(measures.resilient_modulus, e_r, rtol=1e-9)
        # triangle A-C-D: base = plastic increment at q = 0, height q_max
        np.testing.assert_allclose(measures.loop_area, 0.5 * q_max * measures.plastic, rtol=1e-9)
        np.testing.assert_allclose(measures.work, 0.5 * q_max * measures.plastic, rtol=1e-9)
    fit = fits.fit_plastic_strain_law(measures.n, measures.plastic_accumulated)
    assert fit["beta"] == pytest.approx(PAPER_EQ8[1], rel=1e-6)


def test_loop_area_of_a_closed_ellipse():
    t = np.linspace(-np.pi / 2, 1.5 * np.pi, 2001)
    a, b = 1e-3, 300 * KPA
    measures = fits.cyclic_measures(0.01 + a * np.cos(t), 400 * KPA + b * np.sin(t), np.ones(t.size, int))
    assert measures.loop_area[0] == pytest.approx(math.pi * a * b, rel=1e-5)
    assert measures.plastic[0] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError, match="no complete"):
        fits.cyclic_measures(np.linspace(0, 1, 10), np.linspace(0, 1, 10))
    with pytest.raises(ValueError, match="must not decrease"):
        fits.cyclic_measures(np.zeros(4), np.array([0, 1, 0, 1.0]), np.array([2, 1, 1, 1]))


def test_bad_input_messages():
    with pytest.raises(ValueError, match="differ in length"):
        fits.secant_modulus_e50(np.arange(5.0), np.arange(4.0))
    with pytest.raises(ValueError, match="non-finite"):
        fits.mobilised_friction_angle([1.0, np.nan], [1.0, 1.0])


def test_strain_window_peak_is_the_largest_window_mean_not_the_largest_sample():
    # 100 samples over 1 % strain, windows of 0.25 %: 25 samples each, the value is
    # the window's index; one sample of 20 in the first window lifts its mean to
    # 0.8 only, so the peak is the last window's 3, at its middle eps1 = 0.875 %
    eps1 = np.arange(100) * 1e-4
    values = np.floor(eps1 / 0.0025)          # the window index, as the function bins
    values[10] = 20.0
    peak, at = fits.strain_window_peak(eps1, values, 0.0025)
    assert peak == pytest.approx(3.0)
    assert at == pytest.approx(0.00875)
    with pytest.raises(ValueError, match="window must be > 0"):
        fits.strain_window_peak(eps1, values, 0.0)
