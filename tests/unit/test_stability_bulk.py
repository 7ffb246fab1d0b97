"""The table phi(mu) of the bulk strength reduction: interpolation, its inverse,
the conversions between contact and bulk factors, reading and writing."""

import math

import pytest

from tidem.stability.bulk import PhiTable, fill_stress


def _rows(pairs, kind="peak"):
    return [{"friction": m, f"phi_{kind}_deg": p} for m, p in pairs]


def test_interpolation_and_inverse():
    t = PhiTable(_rows([(0.0, 10.0), (0.25, 20.0), (0.5, 28.0)]))
    assert t.phi_deg(0.25) == pytest.approx(20.0)
    # tan(phi) is linear between the points
    mid = 0.5 * (math.tan(math.radians(20)) + math.tan(math.radians(28)))
    assert t.tan_phi(0.375) == pytest.approx(mid)
    assert t.friction_for_tan(mid) == pytest.approx(0.375)
    # tan(phi(mu_F)) = tan(phi(mu)) / F, and back
    mu_f = t.friction_for_factor(0.5, 1.4)
    assert t.tan_phi(mu_f) == pytest.approx(math.tan(math.radians(28)) / 1.4)
    assert t.bulk_factor(0.5, mu_f) == pytest.approx(1.4)
    assert t.max_factor(0.5) == pytest.approx(math.tan(math.radians(28)) / math.tan(math.radians(10)))
    with pytest.raises(ValueError, match="outside the measured"):
        t.friction_for_factor(0.5, 4.0)        # below phi(0): disks interlock at mu = 0
    with pytest.raises(ValueError, match="outside the measured range"):
        t.tan_phi(0.6)


def test_scatter_is_made_monotone_and_kinds():
    rows = [{"friction": m, "phi_peak_deg": p, "phi_critical_deg": c}
            for m, p, c in ((0.0, 12.0, 6.0), (0.5, 29.0, 19.0), (0.8, 28.5, 20.0))]
    t = PhiTable(rows)
    assert t.tan_phi(0.8) == pytest.approx(math.tan(math.radians(29.0)))
    assert t.friction_for_tan(math.tan(math.radians(29.0))) == pytest.approx(0.5)
    assert t.with_kind("critical").phi_deg(0.8) == pytest.approx(20.0)
    with pytest.raises(ValueError, match="kind"):
        PhiTable(rows, kind="residual")
    with pytest.raises(ValueError, match="two frictions"):
        PhiTable(rows[:1])


def test_write_read(tmp_path):
    t = PhiTable(_rows([(0.0, 10.0), (0.5, 28.0)]), {"sigma3": 4e3})
    p = t.write(tmp_path / "t.json")
    back = PhiTable.read(p)
    assert back.phi.tolist() == [10.0, 28.0] and back.conditions["sigma3"] == 4e3
    with pytest.raises(ValueError, match="no such file") as exc:
        PhiTable.read(tmp_path / "none.json")
    assert "\n" not in str(exc.value)
    (tmp_path / "bad.json").write_text("{\"rows\": 3}")
    with pytest.raises(ValueError, match="not a table"):
        PhiTable.read(tmp_path / "bad.json")


def test_fill_stress():
    # (1 - n) rho g H / 2
    assert fill_stress(0.4, 2650.0, 0.18) == pytest.approx(0.82 * 2650 * 9.81 * 0.2)
