"""Base signals and Newmark's sliding block: closed forms."""

import math

import numpy as np
import pytest

from tidem.seismic.newmark import newmark_estimate, pulse_displacement, sliding_block
from tidem.seismic.signals import G, HarmonicSignal, RecordSignal, read_record


@pytest.mark.parametrize("f, expected_cm", [(3.0, 0.552), (1.0, 4.97), (0.3, 55.2)])
def test_harmonic_displacement_amplitude_is_a_over_omega_squared(f, expected_cm):
    # seed 004 §4 / DESIGN.md: PGA 0.2 g gives A / (2 pi f)^2 = 0.55 cm, 5 cm, 55 cm
    s = HarmonicSignal(frequency=f, cycles=5, pga_g=0.2)
    t = np.linspace(0.0, s.duration, 20001)
    u = s.displacement(t)
    half_range = 0.5 * (u.max() - u.min())
    closed = 0.2 * G / (2 * math.pi * f) ** 2
    assert half_range == pytest.approx(closed, rel=0.01)
    assert 100 * closed == pytest.approx(expected_cm, rel=0.01)
    # its acceleration peaks at the PGA, and the base ends at rest where it started
    assert np.max(np.abs(s.acceleration(t))) == pytest.approx(0.2 * G, rel=1e-3)
    assert abs(u[-1]) < 1e-9 and abs(float(s.velocity(s.duration))) < 1e-9


def test_harmonic_derivatives_are_consistent_with_taper():
    s = HarmonicSignal(frequency=2.0, cycles=4, pga=1.5, taper_cycles=1.0)
    t = np.linspace(0.0, s.duration, 40001)
    u, v, a = s.displacement(t), s.velocity(t), s.acceleration(t)
    assert np.max(np.abs(np.gradient(u, t) - v)) < 1e-3 * np.max(np.abs(v))
    assert np.max(np.abs(np.gradient(v, t)[5:-5] - a[5:-5])) < 1e-3 * np.max(np.abs(a))
    # tapered: acceleration starts and ends at zero
    assert abs(a[0]) < 1e-9 and abs(a[-1]) < 1e-9


def test_harmonic_rejects_bad_input():
    with pytest.raises(ValueError, match="pga"):
        HarmonicSignal(frequency=1.0, cycles=1)
    with pytest.raises(ValueError, match="taper_cycles"):
        HarmonicSignal(frequency=1.0, cycles=2, pga=1.0, taper_cycles=1.5)


def test_record_baseline_correction_ends_at_rest(tmp_path):
    t = np.linspace(0.0, 4.0, 801)
    a = 0.1 * np.sin(2 * math.pi * 1.3 * t) + 0.02     # an offset that would drift
    path = tmp_path / "rec.csv"
    path.write_text("time,acc\n" + "".join(f"{x},{y}\n" for x, y in zip(t, a)))
    rec = read_record(path, units="g")
    assert abs(float(rec.velocity(rec.duration))) < 1e-9
    # the trapezoid's own error (the record is integrated exactly between samples)
    assert abs(float(rec.displacement(rec.duration))) < 1e-5
    raw = RecordSignal(t, a * G, correct=False)
    assert abs(float(raw.velocity(raw.duration))) > 0.5     # uncorrected, it drifts
    with pytest.raises(ValueError, match="time_step"):
        (tmp_path / "one.csv").write_text("0.1\n0.2\n0.3\n")
        read_record(tmp_path / "one.csv")


def test_newmark_rectangular_pulse_closed_form():
    # d = A (A - a_y) T^2 / (2 a_y) (Newmark 1965) for a pulse of A over T
    A, T, ay = 3.0, 0.4, 1.0
    t = np.linspace(0.0, 2.0, 4001)
    a = np.where(t < T, A, 0.0)
    out = sliding_block(t, a, ay)
    assert out["permanent"] == pytest.approx(pulse_displacement(A, T, ay), rel=0.01)
    assert pulse_displacement(0.5, T, ay) == 0.0


def test_newmark_harmonic_below_yield_does_not_slide():
    s = HarmonicSignal(frequency=1.0, cycles=3, pga_g=0.1)
    assert newmark_estimate(s, a_yield=0.2 * G)["permanent"] == 0.0
    assert newmark_estimate(s, a_yield=0.05 * G)["permanent"] > 0.0


@pytest.mark.parametrize("f", [3.0, 0.3])
def test_chunk_acceleration_of_the_base_motion_peaks_at_the_pga(f):
    # the monitors' estimator on the exact base motion recorded every 1/100 period:
    # a second difference of u = (A / w^2)(1 - cos w t) gives A cos(w t) times
    # sin^2(w h / 2) / (w h / 2)^2, a loss of (w h)^2 / 12 = 3.3e-4 at h = T / 100
    from tidem.seismic.shaking import chunk_acceleration

    s = HarmonicSignal(frequency=f, cycles=5, pga_g=0.2)
    t = np.linspace(0.0, s.duration, 501)
    a = chunk_acceleration(t, s.displacement(t))
    wh = 2 * math.pi * f * (t[1] - t[0])
    assert np.max(np.abs(a)) == pytest.approx(0.2 * G * (math.sin(wh / 2) / (wh / 2)) ** 2, rel=1e-6)
    assert np.max(np.abs(a[1:-1] - s.acceleration(t[1:-1]))) < 4e-4 * 0.2 * G
    # columns (layers) are differenced alike, one by one
    both = chunk_acceleration(t, np.column_stack([s.displacement(t), 2 * s.displacement(t)]))
    assert np.allclose(both[:, 1], 2 * both[:, 0]) and np.allclose(both[:, 0], a)


def test_pseudo_static_trials_are_long_enough_to_be_judged_stable(monkeypatch):
    # the judge's momentum variation needs a history spanning the window, and its history
    # starts at the first evaluation: a trial of window_steps could never be stable (every
    # search then stopped at its first trial: k_y = step / 2)
    from types import SimpleNamespace

    from tidem.seismic import shaking
    from tidem.stability import criteria as C

    seen = []

    def judge(fill, th, max_steps, check_every, min_steps):
        seen.append(max_steps)
        span = max_steps - check_every        # first to last evaluation
        k = fill.world.gravity[0] / 9.81
        ok = span >= th.window_steps and k < 0.22
        return SimpleNamespace(verdict="stable" if ok else "unstable")

    monkeypatch.setattr(shaking, "judge", judge)
    world = SimpleNamespace(gravity=np.array([0.0, -9.81]), positions=np.zeros((1, 2)))
    fill = SimpleNamespace(world=world, save=lambda: None, restore=lambda s: None, x_ref=None)
    th = C.Thresholds(window_steps=10_000)
    py = shaking.pseudo_static_yield(fill, th, step=0.05, trial_steps=10_000, check_every=1000)
    assert min(seen) >= th.window_steps + 1000
    assert py["bracket"] == pytest.approx([0.2, 0.25]) and py["k_y"] == pytest.approx(0.225)
