"""Seed 004 §3.2-3.3 criteria on hand-made states (no World)."""

import math

import numpy as np
import pytest

from tidem.stability import criteria as C

G = np.array([0.0, -9.81])


def _column(n=5, r=0.01, m=1.0):
    x = np.column_stack([np.zeros(n), r + 2 * r * np.arange(n)])
    return x, np.full(n, r), np.full(n, m)


def test_force_criterion_eq2_threshold():
    x, r, m = _column(3)
    f = np.tile(-m[:, None] * G, (1, 1))        # contact forces balance gravity
    f[1, 0] += 0.02 * 9.81                      # 2 % unbalance: above eq. 2's 1.5 %
    f[2, 0] += 0.01 * 9.81                      # 1 %: balanced
    loc = C.local_criteria(f, np.zeros((3, 2)), m, r, G)
    assert loc["force"] == pytest.approx([0.0, 0.02, 0.01], abs=1e-12)
    assert loc["unbalanced"].tolist() == [False, True, False]


def test_momentum_criterion_eq3_reference():
    x, r, m = _column(2)
    d_ref = 0.1 * 2 * r[0]
    v_ref = math.sqrt(2 * 9.81 * d_ref)          # eq. 3: sqrt(2 g d_ref)
    v = np.array([[0.0004 * v_ref, 0.0], [0.0006 * v_ref, 0.0]])
    loc = C.local_criteria(np.tile(-G, (2, 1)), v, m, r, G)
    assert loc["momentum"] == pytest.approx([0.0004, 0.0006], rel=1e-9)
    assert loc["moving"].tolist() == [False, True]
    g = C.global_criteria(loc, m, np.ones(2, bool), v, loc["d_ref"], G)
    assert g["momentum_ratio"] == pytest.approx(0.0005, rel=1e-9)


def test_shallow_layer_and_verdicts():
    gx, gy = np.meshgrid(0.01 + 0.02 * np.arange(50), 0.01 + 0.02 * np.arange(50))
    x = np.column_stack([gx.ravel(), gy.ravel()])          # a square of 0.02 m disks, top 1 m
    r = np.full(len(x), 0.01)
    sh = C.shallow_layer(x, r, layers=5.0)      # within 5 x 0.02 m of the top envelope
    assert sh[x[:, 1] > 0.91].all() and not sh[x[:, 1] < 0.89].any()
    th = C.Thresholds()
    ok = {"shallow_ratio": 0.01, "momentum_ratio": 1e-4}
    assert C.verdict(ok, 1e-5, 0.0, th)["verdict"] == "stable"
    assert C.verdict(ok, 1e-3, 0.0, th)["verdict"] == "unstable"       # not converged
    assert C.verdict({**ok, "shallow_ratio": 0.05}, 1e-5, 0.0, th)["verdict"] == "unstable"
    assert C.verdict(ok, 1e-5, 0.2, th)["verdict"] == "failed"


def test_momentum_variation_over_window():
    steps = np.arange(0, 60001, 1000)
    ratio = 1e-3 * np.exp(-steps / 10000.0)
    var = C.momentum_variation(steps, ratio, 50000)
    assert var == pytest.approx(abs(ratio[-1] - ratio[10]), rel=1e-9)
    assert C.momentum_variation(steps[:10], ratio[:10], 50000) == math.inf


def test_thresholds_reject_unknown_and_non_positive():
    with pytest.raises(ValueError, match="unknown thresholds"):
        C.Thresholds.from_dict({"force_rato": 0.01})
    with pytest.raises(ValueError, match="force_ratio"):
        C.Thresholds.from_dict({"force_ratio": 0.0})
    assert C.Thresholds.from_dict({"window_steps": 100}).window_steps == 100


def test_porosity_of_a_carved_dyke_counts_its_inside_only():
    # a square lattice of touching disks has porosity 1 - pi / 4 = 0.2146 (closed form);
    # cut to a 50 deg dyke, the inside keeps it, the bounding box (air outside the faces) does not
    from types import SimpleNamespace

    from tidem.stability.slope import Fill, dyke_profile

    r = 0.05
    gx, gy = np.meshgrid(r + 2 * r * np.arange(100), r + 2 * r * np.arange(26))
    x = np.column_stack([gx.ravel(), gy.ravel()])
    prof = dyke_profile(10.0, 2.5, 50.0)
    keep = x[:, 1] + r < np.interp(x[:, 0], prof[:, 0], prof[:, 1])
    x = x[keep]
    world = SimpleNamespace(positions=x, radii=np.full(len(x), r), flags=np.zeros(len(x), int))
    fill = Fill(world=world, spec=SimpleNamespace(width=10.0), fill_ids=np.arange(len(x)),
                base_ids=np.zeros(0, int), walls={}, material="fill", friction=0.5)
    assert fill.porosity(prof) == pytest.approx(1 - math.pi / 4, abs=0.01)
    assert fill.porosity() > 0.3      # the box below the crest holds the air beside the faces
