"""The response-surface calibration of seed 000 and its pieces (designs, surfaces,
objective), on the paper's own Tables 2-5 and on a closed-form stand-in simulator."""

import numpy as np
import pytest

from tidem.calibrate import seed000
from tidem.calibrate.calibration import Method, Parameter, calibrate_curves, surface_objective
from tidem.calibrate.data import Curve
from tidem.calibrate.design import box_behnken, central_composite, one_factor
from tidem.calibrate.objective import LoadSteps, rms
from tidem.calibrate.optimise import minimise
from tidem.calibrate.surface import QuadraticSurface
from tidem.calibrate.synthetic import ClosedFormBiaxial

TRUTH = {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}
START = [Parameter("kn", 3.5e7, 1e7, 2e8), Parameter("ks_kn", 0.65, 0.1, 1.0),
         Parameter("mu", 0.35, 0.05, 1.5)]     # 30 % off each


def measured(sim, values=TRUTH):
    return [Curve(c["sigma3"], np.array(c["eps1"]), np.array(c["q"]), np.array(c["eps_v"]))
            for c in sim(values)["curves"]]


# -- seed 000 Tables 2-4 evaluated at Table 5 ------------------------------------
# Expected: the surfaces of Tables 2, 3, 4 (eq. 3) at x_bar = Table 5 / Table 1 (eq. 5);
# the 400 kPa row rises from 443 kPa to 2089 kPa at step 9 and falls to 1910 kPa,
# the 1200 kPa peak is 4555 kPa (DESIGN.md verification targets, computed by hand).
EXPECTED_KPA = {
    400.0: [443, 835, 1138, 1399, 1584, 1816, 1975, 2069, 2089, 1910],
    600.0: [649, 1184, 1611, 1959, 2261, 2431, 2647, 2614, 2569, 2518],
    1200.0: [766, 1493, 2176, 2962, 3366, 3786, 4168, 4263, 4555, 4540],
}


@pytest.mark.parametrize("pressure", seed000.PRESSURES_KPA)
def test_tables_2_to_4_at_table_5_give_the_paper_curves(pressure):
    q = seed000.table_deviators(pressure)
    np.testing.assert_allclose(q, EXPECTED_KPA[pressure], atol=0.6)


def test_table_2_row_1_by_hand():
    # eq. 3, step 1 at 400 kPa: x = (86.504/80, 83.224/80, 0.9175/0.9)
    x = np.array([86.504 / 80, 83.224 / 80, 0.9175 / 0.9])
    a, b, c = -26.0, np.array([-1505.0, 870.0, 1230.0]), np.array([850.0, -400.0, -600.0])
    assert seed000.table_deviators(400.0)[0] == pytest.approx(a + b @ x + c @ x ** 2, rel=1e-12)


def test_bfgs_on_table_3_from_table_1_finds_table_5():
    # eq. 13 minimised by BFGS from x = 1 (Table 1) with the Table 5 curve as the measurement:
    # the optimum must reproduce the curve (J ~ 0) and land on Table 5 within 1 %
    surface = seed000.surface(600.0)
    target = seed000.table_deviators(600.0)
    best = minimise(lambda x: rms(surface(x) - target), np.ones(3))
    assert rms(surface(best.x) - target) < 1.0    # kPa
    ident = np.asarray(seed000.IDENTIFIED[600.0]) / np.asarray(seed000.INITIAL[600.0])
    np.testing.assert_allclose(best.x, ident, rtol=0.01)


# -- designs and surfaces ---------------------------------------------------------
def test_one_factor_is_seed000_eq_6_to_12():
    d = one_factor(3)
    assert d.shape == (7, 3)
    np.testing.assert_array_equal(d[0], [1, 1, 1])
    np.testing.assert_allclose(d[1:], 1 + 0.1 * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0],
                                                          [0, 0, 1], [0, 0, -1]]))


def test_central_composite_and_box_behnken_sizes():
    assert central_composite(3).shape == (15, 3)          # 1 + 8 + 6
    assert box_behnken(3).shape == (13, 3)                # 1 + 12
    assert np.max(np.abs(central_composite(3) - 1)) == pytest.approx(0.1)


def test_seven_point_fit_recovers_a_surface_without_cross_terms():
    true = seed000.surface(400.0)
    x = one_factor(3)
    fitted = QuadraticSurface.fit(x, true(x))
    np.testing.assert_allclose(fitted.table(), np.asarray(seed000.SURFACES[400.0]), rtol=1e-9, atol=1e-6)


def test_cross_terms_need_a_design_with_corners():
    with pytest.raises(ValueError, match="at least 10"):
        QuadraticSurface.fit(one_factor(3), np.ones((7, 2)), cross=True)
    x = central_composite(3)
    y = 2 + x[:, 0] * x[:, 1] - 3 * x[:, 2] ** 2
    s = QuadraticSurface.fit(x, y, cross=True)
    assert s(np.array([1.3, 0.7, 0.9]))[0] == pytest.approx(2 + 1.3 * 0.7 - 3 * 0.81, rel=1e-9)
    g = s.jacobian(np.array([1.3, 0.7, 0.9]))[0]
    np.testing.assert_allclose(g, [0.7, 1.3, -5.4], atol=1e-9)


def test_surface_objective_gradient_matches_finite_differences():
    sim = ClosedFormBiaxial()
    steps = LoadSteps(measured(sim), 10, ("q", "eps_v"))
    x = central_composite(3, 0.2)
    centre = np.array([p.initial for p in START])
    y = np.array([steps.response(sim(dict(zip(TRUTH, centre * xi)))) for xi in x])
    fun = surface_objective(steps, QuadraticSurface.fit(x, y, cross=True))
    x0 = np.array([1.05, 0.95, 1.1])
    value, grad = fun(x0)
    h = 1e-6
    fd = [(fun(x0 + h * e)[0] - fun(x0 - h * e)[0]) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5)


# -- calibration on the closed-form stand-in --------------------------------------
@pytest.mark.parametrize("kind", ["seed000", "improved"])
def test_recovery_from_30_percent_off(kind):
    """Curves made at known kn, ks/kn, mu are recovered from a start 30 % off; the
    issue's bar: within 5 % and RMS below 3 % of peak q."""
    sim = ClosedFormBiaxial()
    steps = LoadSteps(measured(sim), 10, ("q", "eps_v"))
    cal = calibrate_curves(steps, ClosedFormBiaxial(), START, Method(type=kind), progress=False)
    for name, value in zip(cal.names, cal.values):
        assert value == pytest.approx(TRUTH[name], rel=1e-3), name
    assert max(r["rms_q_over_peak"] for r in cal.per_curve) < 1e-3
    assert np.all(np.isfinite(cal.std))
    assert cal.simulations < (40 if kind == "seed000" else 70)


def test_recovery_with_scatter_stays_within_5_percent():
    # 1 % scatter on the curves (the DEM's packing noise): the improved method still
    # lands within 5 % of every parameter and reports a non-zero standard error
    sim = ClosedFormBiaxial(noise=0.01)
    steps = LoadSteps(measured(ClosedFormBiaxial()), 10, ("q", "eps_v"))
    cal = calibrate_curves(steps, sim, START, Method(type="improved"), progress=False)
    for name, value, std in zip(cal.names, cal.values, cal.std):
        assert value == pytest.approx(TRUTH[name], rel=0.05), name
        assert 0 < std < 0.1 * value
    assert max(r["rms_q_over_peak"] for r in cal.per_curve) < 0.03


def test_table_5_regression_within_2_percent_of_the_paper():
    # seed 000 eq. 14-16 fitted by log-space least squares to Table 5 (Pa = 100 kPa);
    # the paper prints kn 51.1 (sigma3/Pa)^0.437, ks 50.5^0.423, f 0.763^0.120 (MN/m)
    from tidem.calibrate import fits

    p = np.array(seed000.PRESSURES_KPA) * 1e3
    table = {name: [seed000.IDENTIFIED[s][i] for s in seed000.PRESSURES_KPA]
             for i, name in enumerate(("kn", "ks", "f"))}
    result = fits.fit_pressure_dependence(p, table, pa=fits.PA_SEED000)
    paper = {"kn": (51.1e6, 0.437), "ks": (50.5e6, 0.423), "f": (0.763, 0.120)}
    for name, (coefficient, exponent) in paper.items():
        assert result[name]["coefficient"] == pytest.approx(coefficient, rel=0.02), name
        assert result[name]["exponent"] == pytest.approx(exponent, rel=0.02), name


def test_refinement_jacobian_fitted_to_nearby_points_averages_the_scatter():
    # The refinement's Jacobian (calibration._local_linear) is a least-squares fit to
    # every point near the step.  On an exactly linear response it is exact; with 1 %
    # scatter on the curves (ClosedFormBiaxial(noise=0.01)), fitted to the step's 4
    # forward-difference points and a 15-point design nearby it is closer to the
    # scatter-free Jacobian (central differences of the clean simulator, h = 1e-4)
    # than the two-point forward differences are (measured: relative error 0.11
    # against 0.44).
    from types import SimpleNamespace

    from tidem.calibrate.calibration import _local_linear
    from tidem.calibrate.optimise import finite_difference_points

    steps = LoadSteps(measured(ClosedFormBiaxial()), 10, ("q", "eps_v"))
    x0 = np.array([4.6e7, 0.55, 0.47])
    names = list(TRUTH)
    h = 0.1
    U = np.vstack([finite_difference_points(np.ones(3), h), central_composite(3, 0.1)[1:]])
    res = lambda sim, x: steps.residuals(steps.response(sim(dict(zip(names, x)))))

    G_true = np.random.default_rng(0).normal(size=(steps.measured.size, 3))
    linear = SimpleNamespace(seen={tuple(x0 * u): 0.1 + G_true @ (u - 1.0) for u in U})
    identity = SimpleNamespace(residuals=lambda r: r, response=lambda r: r)
    c, G, used = _local_linear(linear, identity, x0, 1.5 * h)
    # 15 distinct points: the design's +0.1 axial points are the forward-difference ones
    assert used == 15 and np.allclose(G, G_true) and np.allclose(c, 0.1)

    clean = ClosedFormBiaxial()
    e = 1e-4 * np.eye(3)
    G_ref = np.column_stack([(res(clean, x0 * (1 + e[i])) - res(clean, x0 * (1 - e[i]))) / 2e-4 for i in range(3)])
    noisy = ClosedFormBiaxial(noise=0.01)
    runner = SimpleNamespace(seen={tuple(x0 * u): noisy(dict(zip(names, x0 * u))) for u in U})
    _, G_fit, used = _local_linear(runner, steps, x0, 1.5 * h)
    r0 = res(noisy, x0)
    G_fd = np.column_stack([(res(noisy, x0 * (1 + h * np.eye(3)[i])) - r0) / h for i in range(3)])
    err = lambda G: np.linalg.norm(G - G_ref) / np.linalg.norm(G_ref)
    assert used == 15
    assert err(G_fit) < err(G_fd), (err(G_fit), err(G_fd))
