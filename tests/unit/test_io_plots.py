"""Plots via matplotlib's Agg canvas: history lines and the lab-test curves."""

import numpy as np
import pytest
from PIL import Image

from tidem.io import plots
from tidem.io.plots import plot_xy

pytest.importorskip("matplotlib")  # optional dependency; importing it dominates the run time


def test_plot_writes_png_with_the_line_colour(tmp_path):
    eps1 = np.linspace(0, 0.1, 50)
    path = plot_xy(tmp_path / "q.png", eps1, {"q": 100 * np.sqrt(eps1), "p": 50 + eps1},
                   xlabel="axial strain", ylabel="stress [kPa]", title="triaxial", figsize=(4, 3), dpi=50)
    image = Image.open(path).convert("RGB")
    assert image.size == (200, 150)
    colours = {tuple(c) for c in np.asarray(image).reshape(-1, 3)}
    assert (31, 119, 180) in colours  # matplotlib's first line colour


def test_log_axis_and_length_check(tmp_path):
    sigma = np.logspace(1, 3, 20)
    plot_xy(tmp_path / "e.png", sigma, {"e": 0.8 - 0.05 * np.log10(sigma)}, logx=True, figsize=(3, 3), dpi=40)
    assert (tmp_path / "e.png").stat().st_size > 0
    with pytest.raises(ValueError, match="shape"):
        plot_xy(tmp_path / "bad.png", sigma, {"e": sigma[:-1]})
    assert not (tmp_path / "bad.png").exists()


# -- lab-curve plots -----------------------------------------------------------------
KPA = 1e3


def _image(path):
    """RGB pixels of a written PNG, after checking the file is a decodable, non-empty image."""
    assert path.stat().st_size > 2000
    return np.asarray(Image.open(path).convert("RGB"))


def _has_colour(pixels, rgb, tol=6):
    return bool(np.any(np.all(np.abs(pixels.astype(int) - rgb) <= tol, axis=-1)))


def _inked_fraction(pixels):
    return float(np.mean(np.any(pixels < 200, axis=-1)))


def _triaxial_curves():
    eps1 = np.linspace(0, 0.15, 120)
    curves = {}
    for sigma3 in (400, 600, 1200):
        q = 3 * sigma3 * KPA * eps1 / (0.01 + eps1) * np.exp(-2 * eps1)
        curves[f"sigma3 = {sigma3} kPa"] = {"eps1": eps1, "q": q, "eps_v": 0.3 * eps1 - 4e3 / sigma3 * eps1 ** 2}
    return curves


def test_triaxial_two_panels_one_colour_per_curve(tmp_path):
    path = plots.plot_triaxial(tmp_path / "tri.png", _triaxial_curves(), title="triaxial", figsize=(8, 3), dpi=60)
    pixels = _image(path)
    assert pixels.shape == (180, 480, 3)
    for rgb in ((31, 119, 180), (255, 127, 14), (44, 160, 44)):  # C0, C1, C2
        assert _has_colour(pixels[:, :240], rgb) and _has_colour(pixels[:, 240:], rgb)
    with pytest.raises(ValueError, match="lacks eps_v"):
        plots.plot_triaxial(tmp_path / "bad.png", {"a": {"eps1": [0, 1], "q": [0, 1]}})
    assert not (tmp_path / "bad.png").exists()


def test_stress_ratio_and_length_check(tmp_path):
    eps1 = np.linspace(0, 0.1, 50)
    path = plots.plot_stress_ratio(tmp_path / "ratio.png", {"dense": {"eps1": eps1, "ratio": 1.6 - np.exp(-60 * eps1)}},
                                   dpi=50)
    assert _has_colour(_image(path), (31, 119, 180))
    with pytest.raises(ValueError, match="one shape"):
        plots.plot_stress_ratio(tmp_path / "bad.png", {"a": {"eps1": eps1, "ratio": eps1[:-1]}})


def test_oedometer_branches_and_es_annotation(tmp_path):
    sigma = np.concatenate([np.geomspace(50, 1600, 40), np.geomspace(1600, 200, 20)[1:],
                            np.geomspace(200, 3200, 30)[1:]]) * KPA
    e = 0.7 - 0.1 * np.log10(sigma / 50e3)
    branches = [("loading", 0, 40), ("unloading", 39, 59), ("reloading", 58, 88)]
    path = plots.plot_oedometer(tmp_path / "oed.png", sigma, e, branches=branches, es=120e6,
                                es_range=(500e3, 1000e3), dpi=60)
    pixels = _image(path)
    for rgb in ((31, 119, 180), (255, 127, 14), (44, 160, 44)):
        assert _has_colour(pixels, rgb)
    assert _has_colour(pixels, (217, 217, 217), tol=2)  # the shaded Es span (0.85 grey)
    with pytest.raises(ValueError, match="outside"):
        plots.plot_oedometer(tmp_path / "bad.png", sigma, e, branches=[("loading", 0, 500)])


def test_hysteresis_loops_coloured_by_cycle(tmp_path):
    t = np.linspace(0, 10 * 2 * np.pi, 1000)
    cycle = (t // (2 * np.pi)).astype(int) + 1
    eps1 = 0.002 * (1 - np.cos(t)) + 0.0005 * t / (2 * np.pi) + 0.0004 * np.sin(t)
    q = 400 * KPA * (1 - np.cos(t))
    path = plots.plot_hysteresis(tmp_path / "loops.png", eps1, q, cycle, dpi=60)
    pixels = _image(path)
    assert _has_colour(pixels, (68, 1, 84), tol=12)  # viridis(0): first cycle
    assert _has_colour(pixels, (253, 231, 37), tol=12)  # viridis(1): last cycle
    with pytest.raises(ValueError, match="cycle number > 0"):
        plots.plot_hysteresis(tmp_path / "bad.png", eps1, q, np.zeros_like(cycle))


def test_plastic_strain_with_fit_line(tmp_path):
    n = np.arange(1, 51)
    eps = 0.03583 * n ** 0.42066 / (1 + 1.41605 * n ** 0.42066)
    dense = np.linspace(1, 50, 200)
    fit = (dense, 0.03583 * dense ** 0.42066 / (1 + 1.41605 * dense ** 0.42066))
    path = plots.plot_plastic_strain(tmp_path / "ep.png", n, eps, fit=fit, dpi=60)
    pixels = _image(path)
    assert _has_colour(pixels, (31, 119, 180)) and _has_colour(pixels, (214, 39, 40))  # data C0, fit C3


def test_mohr_circles_with_envelope(tmp_path):
    sigma3 = np.array([100, 200, 400]) * KPA
    kp = (1 + np.sin(np.radians(35))) / (1 - np.sin(np.radians(35)))
    path = plots.plot_mohr_circles(tmp_path / "mohr.png", sigma3 * kp, sigma3, cohesion=0.0, phi_deg=35.0,
                                   labels=["100", "200", "400"], dpi=60)
    pixels = _image(path)
    assert _has_colour(pixels, (44, 160, 44)) and _inked_fraction(pixels) > 0.01
    with pytest.raises(ValueError, match="both cohesion and phi_deg"):
        plots.plot_mohr_circles(tmp_path / "bad.png", sigma3 * kp, sigma3, cohesion=0.0)
