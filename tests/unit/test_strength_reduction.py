"""The strength-reduction search (stepping, then bisection) on a stand-in slope
whose trials are stable below F = 2.3 (contact mode), or whose slope stands while
the bulk angle is above beta (bulk mode, a linear table phi(mu))."""

import math

import pytest

from tidem.stability import strength
from tidem.stability.bulk import PhiTable


class _World:
    def __init__(self):
        self.materials = [{"name": "rock", "friction": 0.6}, {"name": "wall", "friction": 0.0}]

    def set_material(self, name, friction):
        next(m for m in self.materials if m["name"] == name)["friction"] = friction


class _Fill:
    walls_material = "wall"

    def __init__(self):
        self.world, self.restored = _World(), []

    def save(self):
        return {"friction": self.world.materials[0]["friction"]}

    def restore(self, saved):
        self.restored.append(saved)


def test_search_brackets_and_bisects(monkeypatch):
    def trial(fill, factor, base, th, steps, check_every, min_steps, table=None, **_ramp):
        strength.reduce_strength(fill, factor, base, table)
        return "stable" if factor < 2.3 else "unstable"

    monkeypatch.setattr(strength, "_trial", trial)
    fill = _Fill()
    out = strength.strength_reduction(fill, step=0.5, max_factor=4.0, refine=2)
    assert [f for f, _ in out["trials"]] == [1.5, 2.0, 2.5, 2.25, 2.375]
    assert out["bracket"] == [2.25, 2.375] and out["fos"] == pytest.approx(2.3125)
    assert out["friction_at_failure"]["rock"] == pytest.approx(0.6 / 2.375)
    assert "wall" not in out["friction"]
    assert fill.world.materials[0]["friction"] == 0.6       # restored


def test_stands_at_the_largest_factor(monkeypatch):
    monkeypatch.setattr(strength, "_trial", lambda *a, **_ramp: "stable")
    out = strength.strength_reduction(_Fill(), step=1.0, max_factor=3.0)
    assert out["fos"] is None and out["bracket"] == [3.0, None]
    with pytest.raises(ValueError, match="step"):
        strength.strength_reduction(_Fill(), step=0.0)


def _linear_table(t0=0.2, k=0.8):
    """tan(phi) = t0 + k mu, measured at 0, 0.2, ..., 1."""
    rows = [{"friction": m, "phi_peak_deg": math.degrees(math.atan(t0 + k * m))}
            for m in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)]
    return PhiTable(rows, {})


def test_bulk_mode_reduces_tan_phi(monkeypatch):
    # a slope at beta stands while tan(phi(mu_F)) > tan(beta): the bulk FoS found is
    # tan(phi(mu)) / tan(beta) (closed form for the linear table)
    table = _linear_table()
    tan_beta = math.tan(math.radians(20.0))
    seen = []

    def trial(fill, factor, base, th, steps, check_every, min_steps, table=None, **_ramp):
        strength.reduce_strength(fill, factor, base, table)
        mu = fill.world.materials[0]["friction"]
        seen.append(mu)
        return "stable" if table.tan_phi(mu) > tan_beta else "failed"

    monkeypatch.setattr(strength, "_trial", trial)
    fill = _Fill()
    out = strength.strength_reduction(fill, step=0.1, max_factor=3.0, refine=3, mode="bulk",
                                      table=table)
    expected = (0.2 + 0.8 * 0.6) / tan_beta
    lo, hi = out["bracket"]
    assert lo < expected <= hi and hi - lo == pytest.approx(0.1 / 8)
    assert out["bulk"]["fos"] == pytest.approx(out["fos"])
    assert out["bulk"]["phi_at_failure_deg"] <= 20.0 + 1e-9
    # the first trial F = 1.1: mu_F = ((t0 + k mu) / F - t0) / k
    assert seen[0] == pytest.approx(((0.2 + 0.8 * 0.6) / 1.1 - 0.2) / 0.8)
    # in contact terms the same failure is a larger factor (interlocking: t0 > 0)
    assert out["contact"]["fos"] > out["fos"]
    assert fill.world.materials[0]["friction"] == 0.6


def test_bulk_mode_stops_at_the_end_of_the_table(monkeypatch):
    monkeypatch.setattr(strength, "_trial", lambda *a, **_ramp: "stable")
    table = _linear_table()
    out = strength.strength_reduction(_Fill(), step=0.5, max_factor=10.0, mode="bulk", table=table)
    assert out["max_factor"] == pytest.approx((0.2 + 0.8 * 0.6) / 0.2)
    assert out["fos"] is None
    with pytest.raises(ValueError, match="needs a table"):
        strength.strength_reduction(_Fill(), mode="bulk")
    with pytest.raises(ValueError, match="mode"):
        strength.strength_reduction(_Fill(), mode="micro")


def test_contact_mode_with_a_table_reports_the_bulk_fos(monkeypatch):
    def trial(fill, factor, base, th, steps, check_every, min_steps, table=None, **_ramp):
        assert table is None            # contact mode divides mu
        strength.reduce_strength(fill, factor, base, table)
        return "stable" if factor < 2.3 else "failed"

    monkeypatch.setattr(strength, "_trial", trial)
    table = _linear_table()
    out = strength.strength_reduction(_Fill(), step=0.5, max_factor=4.0, refine=0,
                                      mode="contact", table=table)
    assert out["bracket"] == [2.0, 2.5] and out["contact"]["bracket"] == pytest.approx([2.0, 2.5])
    bulk = [(0.2 + 0.8 * 0.6) / (0.2 + 0.8 * 0.6 / f) for f in (2.0, 2.5)]
    assert out["bulk"]["bracket"] == pytest.approx(bulk)


def test_restart_starts_every_trial_from_the_released_slope(monkeypatch):
    monkeypatch.setattr(strength, "_trial", lambda *a, **_ramp: "stable" if a[1] < 2.3 else "unstable")
    fill = _Fill()
    out = strength.strength_reduction(fill, step=0.5, max_factor=4.0, refine=1, restart=True)
    assert [f for f, _ in out["trials"]] == [1.5, 2.0, 2.5, 2.25]
    released = fill.restored[0]
    # three stepping trials, then (last stable state, released) before the bisection
    assert fill.restored[:3] == [released] * 3 and fill.restored[4] is released
    assert out["bracket"] == [2.25, 2.5]


def test_a_trial_ramps_the_friction_and_judges_after_settling(monkeypatch):
    # the friction goes down in equal steps of F from the trial's start to its own
    # (0.6 / 1.5 = 0.4 reached at the ramp's end), is then held for the settling
    # window, and the displacements are measured from the state after it
    import numpy as np

    fill = _Fill()
    w = fill.world
    w.positions, w.log = np.zeros((1, 2)), []

    def run(steps):
        w.log.append((steps, w.materials[0]["friction"]))
        w.positions = w.positions + steps

    w.run = run

    def judge(f, th, **kw):
        w.log.append(("judge", float(f.x_ref[0, 0])))
        return type("R", (), {"verdict": "stable"})()

    monkeypatch.setattr(strength, "judge", judge)
    word = strength._trial(fill, 1.5, {"rock": 0.6}, None, 100, 500, 100, start=1.0,
                           ramp_steps=2000, settle_steps=300)
    assert word == "stable"
    frictions = [mu for _, mu in w.log[:4]]
    assert frictions == pytest.approx([0.6 / f for f in (1.125, 1.25, 1.375, 1.5)])
    assert [n for n, _ in w.log[:5]] == [500] * 4 + [300]
    assert w.log[5] == ("judge", 2300.0)
    with pytest.raises(ValueError, match="ramp_steps"):
        strength.strength_reduction(_Fill(), ramp_steps=-1)
