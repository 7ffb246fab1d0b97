"""Line plots of run histories (q-eps1, ev-eps1, e-log sigma_v, energies).

matplotlib is imported only when a plot is made, and through its
object-oriented Agg canvas rather than pyplot, so plotting never changes the
caller's matplotlib backend or needs a display.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .atomic import atomic_open

__all__ = ["plot_xy"]


def plot_xy(path: str | os.PathLike, x, ys: Mapping[str, object], xlabel: str = "", ylabel: str = "",
            title: str = "", logx: bool = False, logy: bool = False,
            figsize: tuple[float, float] = (6.4, 4.8), dpi: int = 100) -> Path:
    """One PNG with a line per ``ys`` entry (label -> y array, same length as ``x``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x = np.asarray(x, dtype=np.float64)
    figure = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    for label, y in ys.items():
        y = np.asarray(y, dtype=np.float64)
        if y.shape != x.shape:
            raise ValueError(f"series {label!r} has shape {y.shape}, x has {x.shape}")
        axes.plot(x, y, label=label)
    if logx:
        axes.set_xscale("log")
    if logy:
        axes.set_yscale("log")
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    if title:
        axes.set_title(title)
    axes.grid(True, alpha=0.3)
    if len(ys) > 1:
        axes.legend()
    figure.tight_layout()
    with atomic_open(path, "wb") as handle:
        figure.savefig(handle, format="png")
    return Path(path)
