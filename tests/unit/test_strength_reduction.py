"""The strength-reduction search (stepping, then bisection) on a stand-in slope
whose trials are stable below F = 2.3."""

import pytest

from tidem.stability import strength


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
    def trial(fill, factor, base, th, steps, check_every, min_steps):
        strength.reduce_strength(fill, factor, base)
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
    monkeypatch.setattr(strength, "_trial", lambda *a: "stable")
    out = strength.strength_reduction(_Fill(), step=1.0, max_factor=3.0)
    assert out["fos"] is None and out["bracket"] == [3.0, None]
    with pytest.raises(ValueError, match="step"):
        strength.strength_reduction(_Fill(), step=0.0)
