"""History line plots via matplotlib's Agg canvas."""

import numpy as np
import pytest
from PIL import Image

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
