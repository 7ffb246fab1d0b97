"""Plots of lab-test curves as engineers read them, written as PNG files.

q-eps1 and eps_v-eps1, stress ratio, e-log sigma_v with its branches, hysteresis
loops by cycle, plastic strain against the number of cycles, Mohr circles, and
plain line plots of any history.

matplotlib is imported only when a plot is made, and through its
object-oriented Agg canvas rather than pyplot, so plotting never changes the
caller's matplotlib backend or needs a display. Files are replaced atomically.

Inputs are plain arrays in SI units with the geotechnical signs: stresses in Pa
(compression positive, shown in ``stress_unit``), strains as fractions (shown in
percent, compression and contraction positive).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .atomic import atomic_open

__all__ = ["plot_xy", "plot_triaxial", "plot_calibration_fit", "plot_stress_ratio", "plot_oedometer",
           "plot_hysteresis", "plot_plastic_strain", "plot_mohr_circles", "plot_force_displacement",
           "plot_marsal", "plot_survival"]

_STRESS_UNITS = {"Pa": 1.0, "kPa": 1e-3, "MPa": 1e-6}
_BRANCH_COLOURS = {"loading": "C0", "unloading": "C1", "reloading": "C2"}


def _figure(figsize, dpi, ncols: int = 1):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(figure)
    axes = [figure.add_subplot(1, ncols, k + 1) for k in range(ncols)]
    return figure, axes


def _save(figure, path) -> Path:
    figure.tight_layout()
    with atomic_open(path, "wb") as handle:
        figure.savefig(handle, format="png")
    return Path(path)


def _scale(where: str, stress_unit: str) -> float:
    if stress_unit not in _STRESS_UNITS:
        raise ValueError(f"{where}: stress_unit must be one of {sorted(_STRESS_UNITS)}, got {stress_unit!r}")
    return _STRESS_UNITS[stress_unit]


def _columns(where: str, label: str, **named) -> list[np.ndarray]:
    """Named 1-D float arrays of one equal length (checked before anything is drawn)."""
    arrays = [np.asarray(v, dtype=np.float64) for v in named.values()]
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1 or arrays[0].ndim != 1 or arrays[0].size == 0:
        described = ", ".join(f"{name} {a.shape}" for name, a in zip(named, arrays))
        raise ValueError(f"{where}: {label}: arrays must be 1-D, non-empty and of one shape ({described})")
    return arrays


def _curve(where: str, label: str, curve: Mapping, keys: Sequence[str]) -> list[np.ndarray]:
    missing = [k for k in keys if k not in curve]
    if missing:
        raise ValueError(f"{where}: curve {label!r} lacks {', '.join(missing)}")
    return _columns(where, f"curve {label!r}", **{k: curve[k] for k in keys})


def _finish(axes, xlabel: str, ylabel: str, legend: bool) -> None:
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    if legend:
        axes.legend(fontsize="small")


def plot_xy(path: str | os.PathLike, x, ys: Mapping[str, object], xlabel: str = "", ylabel: str = "",
            title: str = "", logx: bool = False, logy: bool = False,
            figsize: tuple[float, float] = (6.4, 4.8), dpi: int = 100) -> Path:
    """One PNG with a line per ``ys`` entry (label -> y array, same length as ``x``)."""
    x = np.asarray(x, dtype=np.float64)
    series = {}
    for label, y in ys.items():
        series[label] = np.asarray(y, dtype=np.float64)
        if series[label].shape != x.shape:
            raise ValueError(f"series {label!r} has shape {series[label].shape}, x has {x.shape}")
    figure, (axes,) = _figure(figsize, dpi)
    for label, y in series.items():
        axes.plot(x, y, label=label)
    if logx:
        axes.set_xscale("log")
    if logy:
        axes.set_yscale("log")
    if title:
        axes.set_title(title)
    _finish(axes, xlabel, ylabel, legend=len(ys) > 1)
    return _save(figure, path)


def plot_triaxial(path: str | os.PathLike, curves: Mapping[str, Mapping[str, object]], *,
                  stress_unit: str = "kPa", title: str = "", figsize: tuple[float, float] = (10.0, 4.2),
                  dpi: int = 100) -> Path:
    """Two panels, q-eps1 and eps_v-eps1, one line per curve, the peak of q marked on both.

    ``curves`` maps a label (e.g. ``"sigma3 = 400 kPa"``) to ``{"eps1", "q", "eps_v"}``
    arrays of one length.
    """
    where = "plot_triaxial"
    scale = _scale(where, stress_unit)
    data = {label: _curve(where, label, curve, ("eps1", "q", "eps_v")) for label, curve in curves.items()}
    figure, (left, right) = _figure(figsize, dpi, ncols=2)
    for k, (label, (eps1, q, eps_v)) in enumerate(data.items()):
        colour, peak = f"C{k % 10}", int(np.argmax(q))
        left.plot(100 * eps1, scale * q, color=colour, label=label)
        left.plot(100 * eps1[peak], scale * q[peak], "o", color=colour, markerfacecolor="none")
        right.plot(100 * eps1, 100 * eps_v, color=colour, label=label)
        right.plot(100 * eps1[peak], 100 * eps_v[peak], "o", color=colour, markerfacecolor="none")
    _finish(left, "axial strain eps1 [%]", f"deviator q [{stress_unit}]", legend=len(data) > 0)
    _finish(right, "axial strain eps1 [%]", "volumetric strain eps_v [%] (contraction +)", legend=False)
    if title:
        figure.suptitle(title)
    return _save(figure, path)


def plot_stress_ratio(path: str | os.PathLike, curves: Mapping[str, Mapping[str, object]], *,
                      ylabel: str = "stress ratio q / p", title: str = "",
                      figsize: tuple[float, float] = (6.4, 4.8), dpi: int = 100) -> Path:
    """Stress ratio against eps1, one line per curve (``{"eps1", "ratio"}``), maximum marked."""
    where = "plot_stress_ratio"
    data = {label: _curve(where, label, curve, ("eps1", "ratio")) for label, curve in curves.items()}
    figure, (axes,) = _figure(figsize, dpi)
    for k, (label, (eps1, ratio)) in enumerate(data.items()):
        colour, peak = f"C{k % 10}", int(np.argmax(ratio))
        axes.plot(100 * eps1, ratio, color=colour, label=label)
        axes.plot(100 * eps1[peak], ratio[peak], "o", color=colour, markerfacecolor="none")
    if title:
        axes.set_title(title)
    _finish(axes, "axial strain eps1 [%]", ylabel, legend=len(data) > 1)
    return _save(figure, path)


def plot_oedometer(path: str | os.PathLike, sigma_v, e, *, branches: Sequence[Sequence] | None = None,
                   es: float | None = None, es_range: tuple[float, float] | None = None,
                   stress_unit: str = "kPa", title: str = "", figsize: tuple[float, float] = (6.4, 4.8),
                   dpi: int = 100) -> Path:
    """Void ratio against log sigma_v, one colour per branch kind, Es annotated.

    ``branches``: ``(kind, start, stop)`` triples (kind ``loading``, ``unloading`` or
    ``reloading``; samples start .. stop-1), e.g. from the calibration branch splitter;
    without them the history is one line. ``es`` (Pa) and ``es_range`` (sigma_a,
    sigma_b in Pa): the constrained modulus, written on the plot with its stress span shaded.
    """
    where = "plot_oedometer"
    scale = _scale(where, stress_unit)
    sigma_v, e = _columns(where, "history", sigma_v=sigma_v, e=e)
    if np.any(sigma_v <= 0.0):
        raise ValueError(f"{where}: sigma_v must be positive for a log axis")
    spans = [("history", 0, sigma_v.size)] if branches is None else [tuple(b) for b in branches]
    for kind, start, stop in spans:
        if not 0 <= start < stop <= sigma_v.size:
            raise ValueError(f"{where}: branch {kind!r} [{start}, {stop}) is outside the {sigma_v.size} samples")
    figure, (axes,) = _figure(figsize, dpi)
    drawn = set()
    for kind, start, stop in spans:
        axes.plot(scale * sigma_v[start:stop], e[start:stop], color=_BRANCH_COLOURS.get(kind, "C0"),
                  label=None if kind in drawn else kind)
        drawn.add(kind)
    axes.set_xscale("log")
    if es is not None:
        text = f"Es = {es * 1e-6:.4g} MPa"
        if es_range is not None:
            lo, hi = es_range
            axes.axvspan(scale * lo, scale * hi, color="0.85", zorder=0)
            text += f"\n({scale * lo:.4g}-{scale * hi:.4g} {stress_unit})"
        axes.text(0.97, 0.97, text, transform=axes.transAxes, ha="right", va="top",
                  bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.8})
    if title:
        axes.set_title(title)
    _finish(axes, f"vertical stress sigma_v [{stress_unit}]", "void ratio e", legend=branches is not None)
    return _save(figure, path)


def plot_hysteresis(path: str | os.PathLike, eps1, q, cycle, *, stress_unit: str = "kPa",
                    cmap: str = "viridis", title: str = "", figsize: tuple[float, float] = (6.4, 4.8),
                    dpi: int = 100) -> Path:
    """q-eps1 loops coloured by cycle number (colour bar); samples with cycle <= 0 in grey.

    ``cycle``: the cycle number of each sample; each loop is drawn up to the next
    cycle's first sample so consecutive loops join.
    """
    import matplotlib

    where = "plot_hysteresis"
    scale = _scale(where, stress_unit)
    eps1, q, cycle = _columns(where, "history", eps1=eps1, q=q, cycle=cycle)
    numbers = np.unique(cycle[cycle > 0])
    if numbers.size == 0:
        raise ValueError(f"{where}: no sample has a cycle number > 0")
    colours = matplotlib.colormaps[cmap]
    norm = matplotlib.colors.Normalize(vmin=numbers.min(), vmax=max(numbers.max(), numbers.min() + 1))
    figure, (axes,) = _figure(figsize, dpi)
    before = np.nonzero(cycle <= 0)[0]
    if before.size:
        stop = min(int(before[-1]) + 2, cycle.size)
        axes.plot(100 * eps1[:stop], scale * q[:stop], color="0.6", lw=1)
    for number in numbers:
        index = np.nonzero(cycle == number)[0]
        stop = min(int(index[-1]) + 2, cycle.size)
        axes.plot(100 * eps1[index[0]:stop], scale * q[index[0]:stop], color=colours(norm(number)), lw=1)
    bar = figure.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=colours), ax=axes)
    bar.set_label("cycle N")
    bar.locator = matplotlib.ticker.MaxNLocator(integer=True)
    bar.update_ticks()
    if title:
        axes.set_title(title)
    _finish(axes, "axial strain eps1 [%]", f"deviator q [{stress_unit}]", legend=False)
    return _save(figure, path)


def plot_plastic_strain(path: str | os.PathLike, n, eps_p, *, fit: tuple[object, object] | None = None,
                        fit_label: str = "eq. 8 fit", ylabel: str = "plastic axial strain [%]",
                        title: str = "", figsize: tuple[float, float] = (6.4, 4.8), dpi: int = 100) -> Path:
    """Accumulated plastic strain against the number of cycles N (markers), with a fitted
    law drawn as a line: ``fit = (n_fit, eps_fit)`` (e.g. seed 003 eq. 8 evaluated densely)."""
    where = "plot_plastic_strain"
    n, eps_p = _columns(where, "data", n=n, eps_p=eps_p)
    figure, (axes,) = _figure(figsize, dpi)
    axes.plot(n, 100 * eps_p, "o", markersize=4, color="C0", label="simulation")
    if fit is not None:
        n_fit, eps_fit = _columns(where, "fit", n_fit=fit[0], eps_fit=fit[1])
        axes.plot(n_fit, 100 * eps_fit, "-", color="C3", label=fit_label)
    if title:
        axes.set_title(title)
    _finish(axes, "number of cycles N", ylabel, legend=fit is not None)
    return _save(figure, path)


def plot_mohr_circles(path: str | os.PathLike, sigma1, sigma3, *, cohesion: float | None = None,
                      phi_deg: float | None = None, labels: Sequence[str] | None = None,
                      stress_unit: str = "kPa", title: str = "", figsize: tuple[float, float] = (7.0, 4.2),
                      dpi: int = 100) -> Path:
    """Mohr circles of failure states (sigma1, sigma3 arrays, Pa) and, with ``cohesion``
    (Pa) and ``phi_deg``, the envelope tau = c + sigma tan(phi) (seed 001 eq. 3)."""
    where = "plot_mohr_circles"
    scale = _scale(where, stress_unit)
    sigma1, sigma3 = _columns(where, "states", sigma1=sigma1, sigma3=sigma3)
    if labels is not None and len(labels) != sigma1.size:
        raise ValueError(f"{where}: {len(labels)} labels for {sigma1.size} circles")
    if (cohesion is None) != (phi_deg is None):
        raise ValueError(f"{where}: give both cohesion and phi_deg for the envelope, or neither")
    figure, (axes,) = _figure(figsize, dpi)
    angle = np.linspace(0.0, np.pi, 181)
    for k, (s1, s3) in enumerate(zip(sigma1, sigma3)):
        centre, radius = 0.5 * (s1 + s3), 0.5 * abs(s1 - s3)
        axes.plot(scale * (centre + radius * np.cos(angle)), scale * radius * np.sin(angle), color=f"C{k % 10}",
                  label=None if labels is None else labels[k])
    if cohesion is not None:
        # stop the line a little above the largest circle so it does not set the scale
        sigma_end = 1.05 * float(np.max(np.maximum(sigma1, sigma3)))
        tan_phi = np.tan(np.radians(phi_deg))
        if tan_phi > 0.0:
            top = 1.2 * 0.5 * float(np.max(np.abs(sigma1 - sigma3)))
            sigma_end = min(sigma_end, max((top - cohesion) / tan_phi, 0.0)) or sigma_end
        sigma = np.linspace(0.0, sigma_end, 50)
        axes.plot(scale * sigma, scale * (cohesion + sigma * tan_phi), "k--",
                  label=f"c = {scale * cohesion:.3g} {stress_unit}, phi = {phi_deg:.3g} deg")
    axes.set_aspect("equal", adjustable="box")
    axes.set_ylim(bottom=0.0)
    if title:
        axes.set_title(title)
    _finish(axes, f"normal stress sigma [{stress_unit}]", f"shear stress tau [{stress_unit}]",
            legend=labels is not None or cohesion is not None)
    return _save(figure, path)


def plot_calibration_fit(path: str | os.PathLike, curves: Sequence[Mapping[str, object]], *,
                         stress_unit: str = "kPa", title: str = "", dpi: int = 110) -> Path:
    """Measured (markers) against calibrated (lines) q-eps1 and, where both have
    it, eps_v-eps1, one colour per curve.  Each entry of ``curves``: ``label``,
    ``measured`` and ``simulated`` mappings of ``eps1``, ``q`` (Pa), ``eps_v``."""
    scale = _scale("plot_calibration_fit", stress_unit)
    figure, (aq, av) = _figure((10.0, 4.2), dpi, ncols=2)
    for k, c in enumerate(curves):
        colour = f"C{k % 10}"
        for kind, style in (("measured", dict(marker="o", ls="none", ms=3.5, mfc="none")),
                            ("simulated", dict(ls="-", lw=1.6))):
            data = c[kind]
            e1, q = _columns("plot_calibration_fit", f"{c['label']} {kind}", eps1=data["eps1"], q=data["q"])
            aq.plot(100.0 * e1, scale * q, color=colour, label=f"{c['label']} {kind}", **style)
            if data.get("eps_v") is not None:
                av.plot(100.0 * e1, 100.0 * np.asarray(data["eps_v"], float), color=colour, **style)
    _finish(aq, "axial strain eps1 [%]", f"deviator q [{stress_unit}]", True)
    _finish(av, "axial strain eps1 [%]", "volumetric strain eps_v [%] (contraction +)", False)
    if title:
        figure.suptitle(title)
    return _save(figure, path)


def plot_force_displacement(path: str | os.PathLike, curves: Mapping[str, Sequence], *,
                            peaks: tuple[object, object] | None = None, force_unit: str = "kN",
                            title: str = "", figsize: tuple[float, float] = (6.4, 4.8),
                            dpi: int = 100) -> Path:
    """Crushing tests: load against platen displacement, one line per specimen.

    ``curves`` maps a label to ``(displacement [m], force [N])``; ``peaks`` (optional)
    gives the crushing points ``(displacements, loads)`` of every specimen, marked
    as circles.  Displacements are shown in mm."""
    where = "plot_force_displacement"
    scale = {"N": 1.0, "kN": 1e-3, "MN": 1e-6}.get(force_unit)
    if scale is None:
        raise ValueError(f"{where}: force_unit must be one of N, kN, MN, got {force_unit!r}")
    data = {label: _columns(where, f"curve {label!r}", u=c[0], f=c[1]) for label, c in curves.items()}
    figure, (axes,) = _figure(figsize, dpi)
    for k, (label, (u, f)) in enumerate(data.items()):
        axes.plot(1e3 * u, scale * f, color=f"C{k % 10}", label=label, lw=1.0)
    if peaks is not None:
        u, f = _columns(where, "peaks", u=peaks[0], f=peaks[1])
        axes.plot(1e3 * u, scale * f, "o", color="k", markerfacecolor="none", label="crushing load")
    if title:
        axes.set_title(title)
    _finish(axes, "platen displacement [mm]", f"load [{force_unit}]", legend=0 < len(data) <= 12)
    return _save(figure, path)


def plot_marsal(path: str | os.PathLike, sizes, loads, laws: Mapping[str, tuple] | None = None, *,
                crushed=None, title: str = "", figsize: tuple[float, float] = (6.4, 4.8),
                dpi: int = 100) -> Path:
    """Crushing load against stone size on log-log axes (Marsal's plot, seed 004
    eq. 1): every specimen as a point (hollow where it did not crush: its largest
    load), and each law of ``laws`` (label -> ``(eta, lambda)``) as the line
    ``P = eta d^lambda`` over the sizes.  Sizes in cm, loads in kN."""
    where = "plot_marsal"
    d, p = _columns(where, "specimens", sizes=sizes, loads=loads)
    if np.any(d <= 0) or np.any(p <= 0):
        raise ValueError(f"{where}: sizes and loads must be > 0 on log axes")
    ok = np.ones(d.shape, bool) if crushed is None else np.asarray(crushed, bool).reshape(d.shape)
    figure, (axes,) = _figure(figsize, dpi)
    axes.loglog(1e2 * d[ok], 1e-3 * p[ok], "o", color="k", label="crushing load")
    if not ok.all():
        axes.loglog(1e2 * d[~ok], 1e-3 * p[~ok], "o", color="k", markerfacecolor="none",
                    label="not crushed (largest load)")
    span = np.geomspace(d.min() / 1.2, d.max() * 1.2, 50)
    for k, (label, (eta, exponent)) in enumerate((laws or {}).items()):
        axes.loglog(1e2 * span, 1e-3 * eta * span**exponent, color=f"C{k % 10}",
                    ls="-" if k == 0 else "--", label=f"{label}: P = {eta:.4g} d^{exponent:.3g}")
    if title:
        axes.set_title(title)
    _finish(axes, "stone size d [cm]", "crushing load P [kN]", legend=True)
    return _save(figure, path)


def plot_survival(path: str | os.PathLike, samples: Mapping[str, object],
                  laws: Mapping[str, Mapping[str, object]] | None = None, *, stress_unit: str = "MPa",
                  title: str = "", figsize: tuple[float, float] = (6.4, 4.8), dpi: int = 100) -> Path:
    """Survival probability against strength (Weibull statistics, seed 003 eq. 6):
    each sample of ``samples`` (label -> strengths [Pa]) as points at the median
    ranks P_s = 1 - (i - 0.3) / (n + 0.4), and ``laws[label]`` (label -> a curve
    name -> a function of the strength giving P_s) as lines in the sample's colour,
    the first solid, the others dotted."""
    where = "plot_survival"
    scale = _scale(where, stress_unit)
    figure, (axes,) = _figure(figsize, dpi)
    top = max(float(np.max(np.asarray(v, float))) for v in samples.values())
    span = np.linspace(0.0, 1.05 * top, 200)
    for k, (label, values) in enumerate(samples.items()):
        (q,) = _columns(where, f"sample {label!r}", strengths=np.sort(np.asarray(values, float)))
        n = q.size
        ps = 1.0 - (np.arange(1, n + 1) - 0.3) / (n + 0.4)
        colour = f"C{k % 10}"
        axes.plot(scale * q, ps, "o", ms=3, color=colour, markerfacecolor="none", label=label)
        for j, (name, law) in enumerate(((laws or {}).get(label) or {}).items()):
            axes.plot(scale * span, law(span), "-" if j == 0 else ":", color=colour, label=name)
    if title:
        axes.set_title(title)
    _finish(axes, f"strength [{stress_unit}]", "survival probability P_s", legend=True)
    return _save(figure, path)
