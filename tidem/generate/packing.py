"""Initial particle placement (pure numpy / scipy).

Random packings use random sequential insertion (RSA) of non-overlapping
particles, largest first. RSA jams near a solid fraction of 0.38 (3D) or 0.55
(2D), so denser targets use the radius expansion method (PFC; seed 003 §2.3:
generate small, then grow to the target porosity): the particles are placed
with radii shrunk to a loose ``max_insertion_fraction`` and the returned
``Packing.radius_expansion`` is the factor by which the DEM run must grow
every radius to reach the target porosity.

Porosity n is the void fraction of the container: n = 1 - V_solid / V.
"""

from __future__ import annotations

import gzip
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .psd import PSD, as_rng, check_dim, solid_volume

# Default solid fraction for direct insertion: safely below RSA jamming.
DEFAULT_INSERTION_FRACTION = {2: 0.40, 3: 0.25}
DEFAULT_MAX_ATTEMPTS = 5000


class InsertionError(RuntimeError):
    """Random insertion could not place every particle (the packing jammed)."""


@dataclass
class Packing:
    """Result of a placement.

    positions: (N, dim) particle centres [m].
    radii: (N,) radii as placed; particles do not overlap.
    radius_expansion: multiply ``radii`` by this factor in the DEM run (radius
        expansion method) to reach the target porosity; 1.0 if already there.
    container_volume: volume (3D) or area (2D) of the container, if any.

    Unpacks as ``positions, radii = packing``.
    """

    positions: np.ndarray
    radii: np.ndarray
    radius_expansion: float = 1.0
    container_volume: float | None = None

    def __iter__(self):
        return iter((self.positions, self.radii))

    def __len__(self) -> int:
        return len(self.radii)

    @property
    def dim(self) -> int:
        return self.positions.shape[1]

    @property
    def target_radii(self) -> np.ndarray:
        """Radii after expansion (what the DEM run should grow to)."""
        return self.radii * self.radius_expansion

    @property
    def porosity(self) -> float:
        """Porosity of the container with the radii as placed."""
        return _container_porosity(self.radii, self.container_volume, self.dim)

    @property
    def target_porosity(self) -> float:
        """Porosity of the container once radii are expanded."""
        return _container_porosity(self.target_radii, self.container_volume, self.dim)


def _container_porosity(radii, volume, dim) -> float:
    if volume is None:
        raise ValueError("this packing has no container volume")
    return 1.0 - solid_volume(radii, dim) / volume


# --------------------------------------------------------------------------
# containers
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class _Box:
    lo: np.ndarray
    hi: np.ndarray

    @property
    def dim(self) -> int:
        return len(self.lo)

    @property
    def volume(self) -> float:
        return float(np.prod(self.hi - self.lo))

    def max_radius(self) -> float:
        return 0.5 * float(np.min(self.hi - self.lo))

    def random_centres(self, radii, rng) -> np.ndarray:
        """Uniform centres keeping each particle fully inside the box."""
        r = radii[:, None]
        return self.lo + r + rng.random((len(radii), self.dim)) * (self.hi - self.lo - 2 * r)


@dataclass(frozen=True)
class _Cylinder:
    base_center: np.ndarray  # centre of the bottom face
    radius: float
    height: float
    dim = 3

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.height

    def max_radius(self) -> float:
        return min(self.radius, 0.5 * self.height)

    def random_centres(self, radii, rng) -> np.ndarray:
        """Uniform centres keeping each sphere fully inside the cylinder."""
        u = rng.random((len(radii), 3))
        rho = (self.radius - radii) * np.sqrt(u[:, 0])  # uniform over the disk
        theta = 2 * math.pi * u[:, 1]
        z = radii + u[:, 2] * (self.height - 2 * radii)
        return self.base_center + np.column_stack((rho * np.cos(theta), rho * np.sin(theta), z))


def _make_box(lo, hi, dim) -> _Box:
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo.shape != hi.shape or lo.ndim != 1:
        raise ValueError("lo and hi must be 1-D and of equal length")
    if dim is not None and check_dim(dim) != len(lo):
        raise ValueError(f"dim={dim} but lo has {len(lo)} components")
    check_dim(len(lo))
    if np.any(hi <= lo):
        raise ValueError("hi must exceed lo on every axis")
    return _Box(lo, hi)


# --------------------------------------------------------------------------
# random sequential insertion
# --------------------------------------------------------------------------
def _overlaps_placed(tree, placed_radii, centres, radii) -> np.ndarray:
    """True for each candidate that overlaps an already placed particle."""
    hit = np.zeros(len(centres), dtype=bool)
    if tree is None:
        return hit
    neighbours = tree.query_ball_point(centres, radii + placed_radii.max(), return_sorted=False)
    counts = np.fromiter(map(len, neighbours), dtype=int, count=len(neighbours))
    if counts.sum() == 0:
        return hit
    j = np.fromiter(itertools.chain.from_iterable(neighbours), dtype=int, count=counts.sum())
    i = np.repeat(np.arange(len(centres)), counts)
    gap2 = np.sum((centres[i] - tree.data[j]) ** 2, axis=1) - (radii[i] + placed_radii[j]) ** 2
    hit[i[gap2 < 0]] = True
    return hit


def _mutually_compatible(centres, radii) -> np.ndarray:
    """Greedy choice, in order, of candidates that do not overlap each other."""
    keep = np.ones(len(centres), dtype=bool)
    if len(centres) < 2:
        return keep
    pairs = cKDTree(centres).query_pairs(2 * radii.max(), output_type="ndarray")
    if len(pairs) == 0:
        return keep
    a, b = pairs.min(axis=1), pairs.max(axis=1)
    overlap = np.sum((centres[a] - centres[b]) ** 2, axis=1) < (radii[a] + radii[b]) ** 2
    a, b = a[overlap], b[overlap]
    for first, second in sorted(zip(a.tolist(), b.tolist())):
        if keep[first]:  # final: only pairs with a smaller first index can drop it
            keep[second] = False
    return keep


def _random_sequential_insertion(region, radii, rng, max_attempts) -> np.ndarray:
    """Place particles (given in priority order) without overlap; return centres.

    Works in rounds: each pending particle proposes a doubling number of
    random centres (1, 1, 2, 4, ...), the first one free of placed particles
    is kept, conflicts inside the round go to the earlier (larger) particle,
    and the kd-tree of placed particles is rebuilt once per round.
    """
    n = len(radii)
    centres = np.empty((n, region.dim))
    attempts = np.zeros(n, dtype=int)
    pending = np.arange(n)
    placed = np.empty(0, dtype=int)
    tree = None
    while pending.size:
        batch = pending[: max(64, placed.size)]
        tries = np.minimum(np.maximum(attempts[batch], 1), max_attempts - attempts[batch])
        attempts[batch] += tries
        owner = np.repeat(batch, tries)
        candidates = region.random_centres(radii[owner], rng)
        free = ~_overlaps_placed(tree, radii[placed], candidates, radii[owner])
        owners, first_free = np.unique(owner[free], return_index=True)
        chosen = candidates[free][first_free]
        keep = _mutually_compatible(chosen, radii[owners])
        accepted = owners[keep]
        centres[accepted] = chosen[keep]
        placed = np.concatenate((placed, accepted))
        pending = pending[~np.isin(pending, accepted)]
        if pending.size and attempts[pending].max() >= max_attempts:
            reached = 1.0 - solid_volume(radii[placed], region.dim) / region.volume
            target = 1.0 - solid_volume(radii, region.dim) / region.volume
            raise InsertionError(
                f"random insertion jammed at porosity {reached:.4f} "
                f"({placed.size} of {n} particles placed, target porosity {target:.4f}); "
                f"RSA jams near solid fraction 0.38 (3D) / 0.55 (2D): lower max_insertion_fraction "
                f"to use radius expansion, or enlarge the container"
            )
        if accepted.size:
            tree = cKDTree(centres[placed])
    return centres


def _draw_radii(psd: PSD, volume, dim, rng, count, porosity) -> np.ndarray:
    if (count is None) == (porosity is None):
        raise ValueError("give exactly one of count or porosity")
    if count is not None:
        return psd.sample(count, rng, dim)
    if not 0.0 <= porosity < 1.0:
        raise ValueError(f"porosity must be in [0, 1), got {porosity}")
    return psd.sample_volume((1.0 - porosity) * volume, rng, dim)


def _fill(region, psd, rng, count, porosity, max_insertion_fraction, max_attempts,
          bounding: float = 1.0) -> Packing:
    """Draw radii for the target, shrink them if too dense for RSA, insert.

    ``bounding``: the inserted spheres have ``bounding`` times the drawn radii (a
    clump's bounding sphere around its equivalent sphere, :func:`random_box_clumps`);
    the returned radii are the inserted ones."""
    rng = as_rng(rng)
    dim = region.dim
    radii = bounding * _draw_radii(psd, region.volume, dim, rng, count, porosity)
    radii = radii[np.argsort(-radii, kind="stable")]  # largest first
    if radii.size and radii[0] > region.max_radius():
        raise ValueError(f"largest radius {radii[0]:.4g} does not fit in the container")
    if max_insertion_fraction is None:
        max_insertion_fraction = DEFAULT_INSERTION_FRACTION[dim]
    solid_fraction = solid_volume(radii, dim) / region.volume
    expansion = 1.0
    if solid_fraction > max_insertion_fraction:
        # radius expansion method: r_placed = r / expansion (volume ~ r**dim)
        expansion = (solid_fraction / max_insertion_fraction) ** (1.0 / dim)
        radii = radii / expansion
    centres = _random_sequential_insertion(region, radii, rng, max_attempts)
    return Packing(centres, radii, expansion, region.volume)


def random_box(lo, hi, psd: PSD, rng, count=None, porosity=None, dim=None, *,
               max_insertion_fraction=None, max_attempts=DEFAULT_MAX_ATTEMPTS) -> Packing:
    """Random non-overlapping particles inside the box [lo, hi] (2D or 3D).

    Give either ``count`` (number of particles) or ``porosity`` (target void
    fraction of the box; radii are drawn until the solid volume is
    (1 - porosity) * box volume). If the target solid fraction exceeds
    ``max_insertion_fraction`` (default 0.25 in 3D, 0.40 in 2D) radii are
    shrunk and ``Packing.radius_expansion`` > 1 is returned. Pass
    ``max_insertion_fraction=1`` to insert at the target density directly;
    ``InsertionError`` (stating the porosity reached) is raised if it jams.
    ``dim`` defaults to ``len(lo)``.
    """
    return _fill(_make_box(lo, hi, dim), psd, rng, count, porosity, max_insertion_fraction, max_attempts)


@dataclass
class ClumpPacking:
    """Clumps of one template placed without overlap (:func:`random_box_clumps`).

    positions: (N, dim) centres of mass [m]; scales: (N,) length factor of each
    clump (``World.add_clumps(scale=...)``); template: the
    :class:`tidem.generate.clumps.ClumpTemplate`; radius_expansion: as
    :class:`Packing` (1.0: placed at full size); container_volume: as :class:`Packing`.
    Orientations are free: each clump lies inside its bounding sphere whatever
    its orientation (``World.add_clumps`` draws them)."""

    positions: np.ndarray
    scales: np.ndarray
    template: object
    radius_expansion: float = 1.0
    container_volume: float | None = None

    def __len__(self) -> int:
        return len(self.scales)

    @property
    def dim(self) -> int:
        return self.positions.shape[1]

    @property
    def equivalent_radii(self) -> np.ndarray:
        """Radii of the spheres (disks) of the clumps' volumes (areas)."""
        return self.scales * self.template.equivalent_radius()

    @property
    def bounding_radii(self) -> np.ndarray:
        return self.scales * self.template.bounding_radius

    @property
    def pebble_radius_max(self) -> float:
        return float(np.max(self.scales) * np.max(self.template.radii)) if len(self) else 0.0

    @property
    def porosity(self) -> float:
        """Porosity of the container (clump volumes: their unions of pebbles)."""
        return _container_porosity(self.equivalent_radii, self.container_volume, self.dim)


def random_box_clumps(lo, hi, template, psd: PSD, rng, count=None, porosity=None, dim=None, *,
                      max_insertion_fraction=None,
                      max_attempts=DEFAULT_MAX_ATTEMPTS) -> ClumpPacking:
    """Random non-overlapping clumps of ``template`` inside the box [lo, hi].

    ``psd`` gives the clumps' equivalent radii (of the sphere, in 2D the disk, of
    the clump's volume); ``count`` or ``porosity`` as :func:`random_box` (the
    porosity counts each clump's union of pebbles once).  The clumps' bounding
    spheres are placed by the random sequential insertion of :func:`random_box`,
    so no two clumps overlap at any orientation; too dense a target for that
    returns ``radius_expansion`` > 1 (the clumps are then placed shrunk)."""
    if template.dim != len(np.atleast_1d(lo)):
        raise ValueError(f"template is {template.dim}D, the box {len(np.atleast_1d(lo))}D")
    bounding = template.bounding_radius / template.equivalent_radius()
    pk = _fill(_make_box(lo, hi, dim), psd, rng, count, porosity, max_insertion_fraction,
               max_attempts, bounding=bounding)
    return ClumpPacking(pk.positions, pk.radii / template.bounding_radius, template,
                        pk.radius_expansion, pk.container_volume)


def random_cylinder(center, radius, height, psd: PSD, rng, count=None, porosity=None, *,
                    max_insertion_fraction=None, max_attempts=DEFAULT_MAX_ATTEMPTS) -> Packing:
    """Random non-overlapping spheres inside a vertical cylinder (axis z).

    ``center`` is the centre (x, y, z) of the bottom face; the cylinder spans
    z in [center_z, center_z + height]. Other arguments as ``random_box``.
    """
    center = np.asarray(center, dtype=float)
    if center.shape != (3,):
        raise ValueError("center must be (x, y, z) of the bottom face")
    region = _Cylinder(center, float(radius), float(height))
    return _fill(region, psd, rng, count, porosity, max_insertion_fraction, max_attempts)


# --------------------------------------------------------------------------
# regular arrangements
# --------------------------------------------------------------------------
def lattice(lo, hi, spacing, radius, jitter=0.0, rng=None, dim=None) -> Packing:
    """Simple cubic (3D) / square (2D) lattice filling the box [lo, hi].

    Sites sit at lo + spacing/2 + i*spacing, floor((hi-lo)/spacing) per axis.
    Each centre moves by a uniform random offset in [-jitter, jitter] per
    axis. ``radius`` is a float or a PSD (radii then drawn from it). Requires
    spacing >= 2*(rmax + jitter) so particles never overlap nor leave the box.
    """
    box = _make_box(lo, hi, dim)
    rng = as_rng(rng)
    rmax = radius.d_range[1] / 2 if isinstance(radius, PSD) else float(radius)
    if spacing < 2 * (rmax + jitter):
        raise ValueError(f"spacing {spacing} < 2*(radius + jitter) = {2 * (rmax + jitter)}: particles could overlap")
    per_axis = np.floor((box.hi - box.lo) / spacing + 1e-9).astype(int)
    axes = [box.lo[k] + spacing * (0.5 + np.arange(per_axis[k])) for k in range(box.dim)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, box.dim)
    if jitter > 0:
        centres = centres + rng.uniform(-jitter, jitter, centres.shape)
    if isinstance(radius, PSD):
        radii = radius.sample(len(centres), rng, box.dim)
    else:
        radii = np.full(len(centres), float(radius))
    return Packing(centres, radii, 1.0, box.volume)


def hex_lattice_2d(nx: int, ny: int, radius: float) -> Packing:
    """Hexagonal packing of equal touching disks: ny rows of nx disks.

    Row j is at y = r + j*sqrt(3)*r and odd rows are shifted by r in x, so
    every interior disk touches 6 neighbours at distance 2r. The first disk
    is at (r, r). ``container_volume`` is the bounding rectangle area.
    """
    r = float(radius)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    x = r + 2 * r * i + r * (j % 2)
    y = r + math.sqrt(3) * r * j
    centres = np.column_stack((x.ravel(), y.ravel())).astype(float)
    width = 2 * r * nx + (r if ny > 1 else 0.0)
    height = 2 * r + math.sqrt(3) * r * (ny - 1)
    return Packing(centres, np.full(len(centres), r), 1.0, width * height)


# --------------------------------------------------------------------------
# porosity helpers
# --------------------------------------------------------------------------
def porosity_box(radii, lo, hi, dim=None) -> float:
    """Porosity of particles counted whole inside the box [lo, hi]."""
    box = _make_box(lo, hi, dim)
    return _container_porosity(radii, box.volume, box.dim)


def porosity_cylinder(radii, radius, height) -> float:
    """Porosity of spheres counted whole inside a cylinder."""
    return _container_porosity(radii, math.pi * radius**2 * height, 3)


def void_ratio(porosity: float) -> float:
    """e = n / (1 - n)."""
    return porosity / (1.0 - porosity)


def porosity(void_ratio: float) -> float:
    """n = e / (1 + e)."""
    return void_ratio / (1.0 + void_ratio)


# --------------------------------------------------------------------------
# x y z r files
# --------------------------------------------------------------------------
def _open_text(path, mode):
    path = Path(path)
    if path.suffix == ".gz":
        return gzip.open(path, mode + "t", encoding="utf-8")
    return open(path, mode, encoding="utf-8")


def _parse_value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _parse_header_line(line: str) -> dict:
    """``# N=50000 Lx=0.11`` -> {"N": 50000, "Lx": 0.11}; other words ignored."""
    tokens = (t.split("=", 1) for t in line.lstrip("#").split() if "=" in t)
    return {key: _parse_value(value) for key, value in tokens if key}


def read_xyzr(path):
    """Read ``x y z r`` (3D) or ``x y r`` (2D) per line; gzip if path ends in .gz.

    Lines starting with '#' are comments; their ``key=value`` tokens go into
    the header dict (ints and floats converted). Returns (positions, radii, header).
    """
    header, rows = {}, []
    with _open_text(path, "r") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            if line.startswith("#"):
                header.update(_parse_header_line(line))
            else:
                rows.append(line.split())
    if not rows:
        return np.empty((0, 3)), np.empty(0), header
    widths = {len(r) for r in rows}
    if len(widths) != 1 or widths.pop() not in (3, 4):
        raise ValueError("each data line must have 3 (x y r) or 4 (x y z r) columns")
    data = np.array(rows, dtype=float)
    return data[:, :-1], data[:, -1], header


def write_xyzr(path, positions, radii, header: dict | None = None, fmt: str = "%.17g") -> None:
    """Write ``x y [z] r`` lines, header dict as a ``# key=value ...`` line.

    The default format round-trips floats exactly; gzip if path ends in .gz.
    """
    positions = np.asarray(positions, dtype=float)
    radii = np.asarray(radii, dtype=float)
    if positions.ndim != 2 or positions.shape[1] not in (2, 3) or len(positions) != len(radii):
        raise ValueError("positions must be (N, 2) or (N, 3) and match radii (N,)")
    for key, value in (header or {}).items():
        if any(c.isspace() or c == "=" for c in f"{key}") or any(c.isspace() for c in f"{value}"):
            raise ValueError(f"header entry {key!r}={value!r} must not contain spaces or '=' in the key")
    data = np.column_stack((positions, radii))
    with _open_text(path, "w") as f:
        if header:
            f.write("# " + " ".join(f"{k}={v}" for k, v in header.items()) + "\n")
        np.savetxt(f, data, fmt=fmt)
