"""Particle size distributions (PSD) for DEM sample generation.

Conventions
-----------
* ``d`` is a particle *diameter* in metres; ``sample`` returns *radii*.
* Grading curves are by mass: ``mass_passing(d)`` is the fraction of solid
  volume held by particles of diameter <= d (in 2D "mass" is disk area).
  Sampling draws particles by number with the number density that reproduces
  that mass curve: number pdf ~ (dM/dd) / d**dim.
* ``upscale`` is the up-scaling factor "usc" of seed 002: every diameter of the
  physical curve is multiplied by usc (a horizontal shift of the curve in
  log d), so a given solid volume needs usc**-dim times as many particles.

All classes are immutable dataclasses; ``psd_from_spec`` builds one from a
plain dict (e.g. read from a case file).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, fields

import numpy as np

# Number-density table resolution for mass-defined curves (bins per decade of d).
_BINS_PER_DECADE = 2000
_MIN_BINS = 2000

# Volume of a particle of radius r is _VOLUME_COEFF[dim] * r**dim.
_VOLUME_COEFF = {2: math.pi, 3: 4.0 * math.pi / 3.0}


# --------------------------------------------------------------------------
# small helpers shared with packing.py
# --------------------------------------------------------------------------
def as_rng(rng) -> np.random.Generator:
    """Return a numpy Generator from a Generator, an integer seed or None."""
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


def check_dim(dim: int) -> int:
    if dim not in _VOLUME_COEFF:
        raise ValueError(f"dim must be 2 (disks) or 3 (spheres), got {dim!r}")
    return int(dim)


def particle_volume(radii, dim: int = 3) -> np.ndarray:
    """Sphere volume (dim=3) or disk area (dim=2) of each radius."""
    return _VOLUME_COEFF[check_dim(dim)] * np.asarray(radii, dtype=float) ** dim


def solid_volume(radii, dim: int = 3) -> float:
    """Total solid volume (3D) or area (2D) of a set of particles."""
    return float(particle_volume(radii, dim).sum())


def _positive(name: str, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


# --------------------------------------------------------------------------
# base class
# --------------------------------------------------------------------------
class PSD(ABC):
    """A particle size distribution.

    Subclasses define the *physical* (un-scaled) curve; this base applies the
    ``upscale`` factor uniformly to every public method.
    """

    upscale: float

    # -- physical definition, implemented by subclasses ---------------------
    @abstractmethod
    def _physical_d_range(self) -> tuple[float, float]: ...

    @abstractmethod
    def _physical_mass_passing(self, d: np.ndarray, dim: int) -> np.ndarray: ...

    @abstractmethod
    def _physical_number_quantile(self, u: np.ndarray, dim: int) -> np.ndarray:
        """Inverse of the number CDF of diameters, u in [0, 1)."""

    @abstractmethod
    def _physical_mean_volume(self, dim: int) -> float: ...

    # -- public, up-scaled API ----------------------------------------------
    @property
    def d_range(self) -> tuple[float, float]:
        """(smallest, largest) diameter after up-scaling [m]."""
        dmin, dmax = self._physical_d_range()
        return dmin * self.upscale, dmax * self.upscale

    def mass_passing(self, d, dim: int = 3) -> np.ndarray:
        """Mass fraction of particles with diameter <= d (after up-scaling).

        ``dim`` only matters for number-defined PSDs (Mono, Uniform), whose
        mass curve depends on whether particles are spheres or disks.
        """
        d = np.asarray(d, dtype=float)
        return self._physical_mass_passing(d / self.upscale, check_dim(dim))

    def sample(self, n: int, rng, dim: int = 3, stratified: bool = True) -> np.ndarray:
        """Draw ``n`` radii [m] by inverse-CDF sampling of the number density.

        ``stratified`` (default): one uniform variate in each 1/n quantile of
        the number CDF, returned in random order, so even a few thousand
        particles follow the grading curve closely (as PFC's ``ball
        distribute`` matches bin fractions). ``stratified=False``: i.i.d. draws.
        """
        n = int(n)
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        rng = as_rng(rng)
        u = rng.random(n)
        if stratified:
            u = rng.permutation((np.arange(n) + u) / max(n, 1))
        return 0.5 * self.upscale * self._physical_number_quantile(u, check_dim(dim))

    def mean_volume(self, dim: int = 3) -> float:
        """Expected volume (3D) or area (2D) of one particle drawn by number."""
        return self.upscale**dim * self._physical_mean_volume(check_dim(dim))

    def sample_volume(self, total_volume: float, rng, dim: int = 3) -> np.ndarray:
        """Draw radii until their solid volume (3D) or area (2D) reaches the target.

        Particles are drawn by number from the PSD and the sequence is cut
        where the cumulative volume is closest to ``total_volume``, so the
        mass-passing curve of the result follows ``mass_passing``.
        """
        rng = as_rng(rng)
        total_volume = float(total_volume)
        if total_volume <= 0:
            return np.empty(0)
        mean = self.mean_volume(dim)
        chunks, drawn = [], 0.0
        while drawn < total_volume:
            n_more = int(math.ceil((total_volume - drawn) / mean))
            chunk = self.sample(n_more, rng, dim)
            chunks.append(chunk)
            drawn += solid_volume(chunk, dim)
        radii = np.concatenate(chunks)
        return radii[: _closest_cut(np.cumsum(particle_volume(radii, dim)), total_volume)]

    def to_spec(self) -> dict:
        """Inverse of ``psd_from_spec``."""
        spec = {"type": type(self).__name__.lower()}
        spec.update({k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()})
        return spec


def _closest_cut(cumulative: np.ndarray, target: float) -> int:
    """Number of leading items whose cumulative sum is closest to target."""
    k = int(np.searchsorted(cumulative, target))  # first index reaching target
    if k >= len(cumulative):
        return len(cumulative)
    below = cumulative[k - 1] if k > 0 else 0.0
    return k + 1 if cumulative[k] - target <= target - below else k


# --------------------------------------------------------------------------
# number-defined PSDs
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Mono(PSD):
    """All particles have the same radius [m]."""

    radius: float
    upscale: float = 1.0

    def __post_init__(self):
        _positive("radius", self.radius)
        _positive("upscale", self.upscale)

    def _physical_d_range(self):
        return 2.0 * self.radius, 2.0 * self.radius

    def _physical_mass_passing(self, d, dim):
        return (d >= 2.0 * self.radius).astype(float)

    def _physical_number_quantile(self, u, dim):
        return np.full(u.shape, 2.0 * self.radius)

    def _physical_mean_volume(self, dim):
        return _VOLUME_COEFF[dim] * self.radius**dim


@dataclass(frozen=True)
class Uniform(PSD):
    """Radius uniform *by number* on [rmin, rmax] (PFC ``ball distribute`` default)."""

    rmin: float
    rmax: float
    upscale: float = 1.0

    def __post_init__(self):
        _positive("rmin", self.rmin)
        _positive("rmax", self.rmax)
        _positive("upscale", self.upscale)
        if self.rmax < self.rmin:
            raise ValueError(f"rmax ({self.rmax}) must be >= rmin ({self.rmin})")

    def _physical_d_range(self):
        return 2.0 * self.rmin, 2.0 * self.rmax

    def _physical_mass_passing(self, d, dim):
        # M(r < x) ~ integral of r**dim dr over a uniform number density.
        if self.rmax == self.rmin:
            return (d >= 2.0 * self.rmin).astype(float)
        k = dim + 1
        r = np.clip(0.5 * d, self.rmin, self.rmax)
        return (r**k - self.rmin**k) / (self.rmax**k - self.rmin**k)

    def _physical_number_quantile(self, u, dim):
        return 2.0 * (self.rmin + u * (self.rmax - self.rmin))

    def _physical_mean_volume(self, dim):
        # E[r**dim] for r ~ U(rmin, rmax)
        if self.rmax == self.rmin:
            mean_r_pow = self.rmin**dim
        else:
            k = dim + 1
            mean_r_pow = (self.rmax**k - self.rmin**k) / (k * (self.rmax - self.rmin))
        return _VOLUME_COEFF[dim] * mean_r_pow


# --------------------------------------------------------------------------
# mass-defined PSDs (grading curves)
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class _NumberTable:
    """Number CDF of a mass curve on a fine log-d grid (physical diameters)."""

    edges: np.ndarray  # bin edges in d, geometric spacing
    cdf: np.ndarray  # number CDF at the edges, cdf[0] = 0, cdf[-1] = 1
    mean_volume: float

    def quantile(self, u: np.ndarray) -> np.ndarray:
        # Inverse CDF, log-linear inside a bin. With side="right" a
        # zero-weight bin (flat part of the grading curve) is never picked.
        i = np.clip(np.searchsorted(self.cdf, u, side="right") - 1, 0, len(self.edges) - 2)
        width = self.cdf[i + 1] - self.cdf[i]
        frac = np.divide(u - self.cdf[i], width, out=np.zeros_like(u), where=width > 0)
        return self.edges[i] * (self.edges[i + 1] / self.edges[i]) ** frac


def _number_table(mass_passing, dmin: float, dmax: float, dim: int) -> _NumberTable:
    """Tabulate the number density implied by a mass-passing curve.

    number pdf ~ (dM/dd) / d**dim, so a bin holding mass dM holds
    ~ dM / v(d) particles, v being the particle volume (3D) or area (2D).
    """
    if dmax == dmin:
        edges = np.array([dmin, dmax])
        return _NumberTable(edges, np.array([0.0, 1.0]), float(_VOLUME_COEFF[dim] * (dmin / 2) ** dim))
    n_bins = max(_MIN_BINS, int(_BINS_PER_DECADE * math.log10(dmax / dmin)))
    edges = np.geomspace(dmin, dmax, n_bins + 1)
    mass_in_bin = np.clip(np.diff(mass_passing(edges)), 0.0, None)
    volume_at_centre = particle_volume(0.5 * np.sqrt(edges[:-1] * edges[1:]), dim)
    number_in_bin = mass_in_bin / volume_at_centre
    cdf = np.concatenate(([0.0], np.cumsum(number_in_bin)))
    # mean particle volume = total mass / total number
    return _NumberTable(edges, cdf / cdf[-1], float(mass_in_bin.sum() / cdf[-1]))


class _MassCurvePSD(PSD):
    """PSD defined by a mass-passing curve; sampling via its number density."""

    def _table(self, dim: int) -> _NumberTable:
        cache = self.__dict__.setdefault("_tables", {})
        if dim not in cache:
            dmin, dmax = self._physical_d_range()
            cache[dim] = _number_table(lambda d: self._physical_mass_passing(d, dim), dmin, dmax, dim)
        return cache[dim]

    def _physical_number_quantile(self, u, dim):
        return self._table(dim).quantile(u)

    def _physical_mean_volume(self, dim):
        return self._table(dim).mean_volume


@dataclass(frozen=True)
class Fractal(_MassCurvePSD):
    """Fractal grading of seed 003, eq. 7 (Einav 2007).

    M(d < x) / M_T = (x**(3-D) - dmin**(3-D)) / (dmax**(3-D) - dmin**(3-D)),
    diameters dmin..dmax in metres, fractal dimension D (D = 3 is the
    log-uniform limit).
    """

    dmin: float
    dmax: float
    D: float
    upscale: float = 1.0

    def __post_init__(self):
        _positive("dmin", self.dmin)
        _positive("dmax", self.dmax)
        _positive("upscale", self.upscale)
        if not self.dmax > self.dmin:
            raise ValueError(f"dmax ({self.dmax}) must be > dmin ({self.dmin})")
        if not math.isfinite(self.D):
            raise ValueError(f"D must be finite, got {self.D!r}")

    def _physical_d_range(self):
        return self.dmin, self.dmax

    def _physical_mass_passing(self, d, dim):
        x = np.clip(d, self.dmin, self.dmax)
        k = 3.0 - self.D
        if abs(k) < 1e-12:  # limit of eq. 7 for D -> 3
            return np.log(x / self.dmin) / math.log(self.dmax / self.dmin)
        return (x**k - self.dmin**k) / (self.dmax**k - self.dmin**k)


@dataclass(frozen=True)
class Sieve(_MassCurvePSD):
    """Grading curve from sieve analysis.

    ``sizes``: sieve apertures (diameters) in metres, strictly increasing;
    ``passing``: mass fraction passing each sieve (0..1, non-decreasing), first
    value 0 (smallest particle) and last value 1 (largest particle).
    Piecewise linear in log(d) between sieves.
    """

    sizes: tuple
    passing: tuple
    upscale: float = 1.0

    def __post_init__(self):
        sizes = tuple(float(s) for s in self.sizes)
        passing = tuple(float(p) for p in self.passing)
        object.__setattr__(self, "sizes", sizes)
        object.__setattr__(self, "passing", passing)
        _positive("upscale", self.upscale)
        if len(sizes) != len(passing) or len(sizes) < 2:
            raise ValueError("sizes and passing need the same length, at least 2")
        if min(sizes) <= 0 or np.any(np.diff(sizes) <= 0):
            raise ValueError("sieve sizes must be positive and strictly increasing")
        if np.any(np.diff(passing) < 0) or min(passing) < 0 or max(passing) > 1:
            raise ValueError("passing must be non-decreasing fractions in [0, 1] (not percent)")
        if passing[0] != 0.0 or passing[-1] != 1.0:
            raise ValueError(
                "passing must start at 0 and end at 1: add the smallest and largest "
                f"particle diameters as sieves (got {passing[0]} .. {passing[-1]})"
            )

    def _physical_d_range(self):
        # outermost sieves that bound mass (skip flat 0 or 1 plateaus at the ends)
        p = np.asarray(self.passing)
        first = int(np.nonzero(p > 0)[0][0]) - 1
        last = int(np.nonzero(p >= 1)[0][0])
        return self.sizes[first], self.sizes[last]

    def _physical_mass_passing(self, d, dim):
        d = np.clip(d, self.sizes[0], self.sizes[-1])  # outside the sieves: 0 or 1
        return np.interp(np.log(d), np.log(self.sizes), self.passing)


# --------------------------------------------------------------------------
# construction and checking
# --------------------------------------------------------------------------
_PSD_TYPES = {cls.__name__.lower(): cls for cls in (Mono, Uniform, Sieve, Fractal)}


def psd_from_spec(spec: dict) -> PSD:
    """Build a PSD from a dict, e.g.

    ``{"type": "fractal", "dmin": 0.008, "dmax": 0.06, "D": 2.6, "upscale": 1}``,
    ``{"type": "uniform", "rmin": ..., "rmax": ...}``, ``{"type": "mono", "radius": ...}``,
    ``{"type": "sieve", "sizes": [...], "passing": [...]}``. ``upscale`` is optional.
    """
    spec = dict(spec)
    kind = str(spec.pop("type", "")).lower()
    if kind not in _PSD_TYPES:
        raise ValueError(f"unknown PSD type {kind!r}; expected one of {sorted(_PSD_TYPES)}")
    cls = _PSD_TYPES[kind]
    allowed = {f.name for f in fields(cls)}
    unknown = set(spec) - allowed
    if unknown:
        raise ValueError(f"unknown keys {sorted(unknown)} for PSD type {kind!r}; allowed: {sorted(allowed)}")
    return cls(**spec)


def grading_curve(radii, dim: int, sizes) -> np.ndarray:
    """Mass fraction of ``radii`` with diameter <= each of ``sizes`` [m]."""
    radii = np.sort(np.asarray(radii, dtype=float))
    if radii.size == 0:
        raise ValueError("grading_curve needs at least one particle")
    cumulative = np.cumsum(particle_volume(radii, dim))
    n_passing = np.searchsorted(2.0 * radii, np.asarray(sizes, dtype=float), side="right")
    passed = np.where(n_passing > 0, cumulative[np.maximum(n_passing - 1, 0)], 0.0)
    return passed / cumulative[-1]


def expected_count(psd: PSD, container_volume: float, porosity: float, dim: int = 3) -> float:
    """Expected number of particles filling a container at a given porosity.

    N = (1 - porosity) * V / mean particle volume (drawn by number).
    """
    return (1.0 - porosity) * container_volume / psd.mean_volume(dim)
